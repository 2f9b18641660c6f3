//! The bound at the declared I_max as the measurement sees it: the OCP solved at I_max with
//! I_mono beside it, and its P_poi resampled and passed through the trace's declared filter,
//! so that a filtered trace is compared with an equally filtered optimum.

use super::*;

pub(super) struct BoundPart {
    pub(super) summary: BoundSummary,
    pub(super) dip_bound_pu: f64,
    pub(super) mono: mono::Mono,
    pub(super) trajectory: Vec<bound::trajectory::Sample>,
}

pub(super) fn bound_part(
    plant: &Plant,
    s: &BoundSettings,
    ms: &MonoSettings,
    i_max: f64,
) -> Result<BoundPart> {
    let m = mono::search(plant, s, ms)?;
    let horizon = s.horizon();
    match bound::compute(plant, s, Some(i_max))? {
        BoundOutcome::NoLimitingPhase { .. } => {
            let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
            let start = 0.5 / plant.conditions.f_nom_hz;
            let summary = BoundSummary {
                status: BoundStatus::NoLimitingPhase,
                solver_status: None,
                iterations: None,
                t_lim_s: None,
                p_pre_pu: p_pre,
                p_min_ph2_pu: None,
                window_s: (start, horizon - s.window_tail_s),
                notes: vec!["the current never reaches I_th: no Phase 2, no bound dip".into()],
            };
            Ok(BoundPart {
                summary,
                dip_bound_pu: 0.0,
                mono: m,
                trajectory: Vec::new(),
            })
        }
        BoundOutcome::Limited(b) => {
            let summary = BoundSummary {
                status: BoundStatus::Solved,
                solver_status: Some(b.solver_status),
                iterations: Some(b.iterations),
                t_lim_s: Some(b.t_lim_s),
                p_pre_pu: b.p_pre_pu,
                p_min_ph2_pu: Some(b.p_min_ph2_pu),
                window_s: (b.window_start_s, b.window_end_s),
                notes: b.notes.clone(),
            };
            Ok(BoundPart {
                dip_bound_pu: (b.p_pre_pu - b.p_min_ph2_pu).max(0.0),
                summary,
                mono: m,
                trajectory: b.trajectory.clone(),
            })
        }
    }
}

/// The bound's P_poi as the measurement sees it (s after the jump, pu): the trajectory (with
/// the pre-jump value before t = 0) resampled every 20 µs up to `t_end_s` and passed through
/// the trace's first-order filter; without a filter, the exact trajectory samples.
pub(super) fn bound_p_seen(
    b: &BoundPart,
    filter_ms: Option<f64>,
    t_end_s: f64,
) -> (Vec<f64>, Vec<f64>) {
    let traj: Vec<(f64, f64)> = b
        .trajectory
        .iter()
        .filter(|x| x.phase > 0)
        .map(|x| (x.t_s, x.p_poi_pu))
        .collect();
    let Some(tau_s) = filter_ms.filter(|&m| m > 0.0).map(|m| m * 1e-3) else {
        return traj.into_iter().unzip();
    };
    let p_pre = b.summary.p_pre_pu;
    let (dt, t_start) = (20e-6, -10.0 * tau_s);
    let n = ((t_end_s - t_start) / dt).ceil().max(1.0) as usize + 1;
    let (mut t, mut p) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut j = 0;
    for k in 0..n {
        let tk = t_start + k as f64 * dt;
        while j + 1 < traj.len() && traj[j + 1].0 <= tk {
            j += 1;
        }
        let v = match (traj.get(j), traj.get(j + 1)) {
            _ if tk < 0.0 => p_pre,
            (Some(a), Some(c)) if c.0 > a.0 => {
                a.1 + (c.1 - a.1) * ((tk - a.0) / (c.0 - a.0)).min(1.0)
            }
            (Some(a), _) => a.1,
            (None, _) => p_pre,
        };
        t.push(tk);
        p.push(v);
    }
    low_pass(&t, &mut p, tau_s);
    (t, p)
}

/// The bound's Phase-2 dip as the measurement would see it: `P_pre − min` of
/// [`bound_p_seen`] over the same window. Without a filter, `P_pre − P_min^ph2`.
pub(super) fn filtered_bound_dip(b: &BoundPart, filter_ms: Option<f64>) -> f64 {
    if filter_ms.is_none_or(|m| m <= 0.0) {
        return b.dip_bound_pu;
    }
    let (w0, w1) = b.summary.window_s;
    let (t, p) = bound_p_seen(b, filter_ms, w1);
    let p_min = t
        .iter()
        .zip(&p)
        .filter(|(&x, _)| x >= w0 && x <= w1)
        .map(|(_, &v)| v)
        .fold(f64::INFINITY, f64::min);
    (b.summary.p_pre_pu - p_min).max(0.0)
}
