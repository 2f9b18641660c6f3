//! Synthetic phase-jump traces for fixtures, the demo and end-to-end tests, built from the
//! bound engine itself: the optimal trajectory at a current limit (Phase 1 closed form plus
//! the Phase-2 optimum), or, without a limiting phase, the frozen-voltage response relaxed
//! back to P_pre. Deliberate degradations produce each verdict class. Nothing here is used
//! to judge a trace; it only makes inputs whose right answer is known by construction.

use crate::bound::{self, BoundOutcome, BoundSettings};
use crate::error::Result;
use crate::ideal::IdealResponse;
use crate::plant::Plant;
use crate::trace::{Channel, Trace, TraceMeta};

/// How to spoil the optimal response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Degrade {
    /// The optimum itself.
    None,
    /// Every excursion below P_pre after t_lim scaled by this factor (> 1 deeper, < 1 shallower).
    ScaleDip(f64),
    /// After the bound horizon P drifts away instead of returning (loss of synchronism).
    NoReturn,
}

/// Sampling of a synthetic trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Jump instant in trace time (s).
    pub t0_s: f64,
    /// Sample step (s).
    pub dt_s: f64,
    /// Trace end (s).
    pub t_end_s: f64,
}

impl Default for Sampling {
    fn default() -> Self {
        Self {
            t0_s: 0.2,
            dt_s: 50e-6,
            t_end_s: 0.6,
        }
    }
}

fn interp(ts: &[f64], ys: &[f64], t: f64) -> f64 {
    let k = ts.partition_point(|&x| x <= t);
    match k {
        0 => ys[0],
        k if k >= ts.len() => ys[ts.len() - 1],
        k => {
            let (t0, t1) = (ts[k - 1], ts[k]);
            if t1 > t0 {
                ys[k - 1] + (ys[k] - ys[k - 1]) * (t - t0) / (t1 - t0)
            } else {
                ys[k]
            }
        }
    }
}

/// A trace with channels `P_POI` and `I2` (pu) of the response at `i_max_pu`, degraded.
pub fn trace(
    plant: &Plant,
    s: &BoundSettings,
    i_max_pu: f64,
    deg: Degrade,
    sm: Sampling,
) -> Result<Trace> {
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let i_pre = plant.steady.i2_pu.norm();
    let ideal = IdealResponse::new(plant);
    let relax_s = 3.0 * s.tau_sync_s;
    // Post-jump response as functions of time after the jump.
    let (ts, ps, is, t_lim): (Vec<f64>, Vec<f64>, Vec<f64>, Option<f64>) =
        match bound::compute(plant, s, Some(i_max_pu))? {
            BoundOutcome::Limited(b) => {
                let tr: Vec<_> = b.trajectory.iter().filter(|x| x.phase > 0).collect();
                (
                    tr.iter().map(|x| x.t_s).collect(),
                    tr.iter().map(|x| x.p_poi_pu).collect(),
                    tr.iter().map(|x| x.i2_mag_pu).collect(),
                    Some(b.t_lim_s),
                )
            }
            BoundOutcome::NoLimitingPhase { .. } => {
                let ts: Vec<f64> = (0..=2000)
                    .map(|k| k as f64 * s.horizon() / 2000.0)
                    .collect();
                let w = |t: f64| (-t / relax_s).exp();
                let ps = ts
                    .iter()
                    .map(|&t| p_pre + (ideal.powers_at(t).p_poi_pu - p_pre) * w(t))
                    .collect();
                let is = ts
                    .iter()
                    .map(|&t| i_pre + (ideal.i2_mag_at(t) - i_pre) * w(t))
                    .collect();
                (ts, ps, is, None)
            }
        };
    let t_last = *ts.last().unwrap_or(&0.0);
    let (p_last, i_last) = (*ps.last().unwrap_or(&p_pre), *is.last().unwrap_or(&i_pre));
    let n = ((sm.t_end_s / sm.dt_s).round() as usize) + 1;
    let mut time_s = Vec::with_capacity(n);
    let (mut p, mut i2) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let t = k as f64 * sm.dt_s;
        let tau = t - sm.t0_s;
        let (mut pv, iv) = if tau < -1e-12 {
            (p_pre, i_pre)
        } else if tau <= t_last {
            (interp(&ts, &ps, tau), interp(&ts, &is, tau))
        } else {
            let w = (-(tau - t_last) / (0.25 * relax_s)).exp();
            match deg {
                Degrade::NoReturn => (p_last - 0.3 * (1.0 - w), i_last),
                _ => (p_pre + (p_last - p_pre) * w, i_pre + (i_last - i_pre) * w),
            }
        };
        if let (Degrade::ScaleDip(f), Some(tl)) = (deg, t_lim) {
            if tau >= tl && pv < p_pre {
                pv = p_pre - f * (p_pre - pv);
            }
        }
        time_s.push(t);
        p.push(pv);
        i2.push(iv);
    }
    let channels = vec![
        Channel {
            name: "P_POI".into(),
            unit: "pu".into(),
            values: p,
        },
        Channel {
            name: "I2".into(),
            unit: "pu".into(),
            values: i2,
        },
    ];
    Ok(Trace {
        time_s,
        channels,
        meta: TraceMeta {
            revision: "synthetic".into(),
            ..TraceMeta::default()
        },
    })
}

pub mod campaign;
