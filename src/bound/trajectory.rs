//! Reconstruction of the full P_poi trajectory (Phase 1 closed form + Phase 2 optimum) and the
//! P_min of eq. (Pmin) over its window.
//!
//! Phase 2 is sampled exactly: within interval `k` the voltage is `vc_k` and `i2` follows the
//! exact ZOH solution, evaluated at the interval's start, midpoint and end (left limit). At a
//! knot the voltage steps, so each knot appears twice (left and right value) and P_poi may
//! step there too; both values count towards P_min. Times are seconds after the jump.

use super::formulation::{i2_index, vc_index, Phase2Problem};
use crate::dq::{angle, Dq};
use crate::ideal::IdealResponse;
use crate::plant::Plant;
use serde::Serialize;

/// One sample of the trajectory.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time after the jump (s); the pre-jump sample has `t_s = 0` and `phase = 0`.
    pub t_s: f64,
    /// P_poi (pu).
    pub p_poi_pu: f64,
    /// |i2| (pu).
    pub i2_mag_pu: f64,
    /// |vc| (pu).
    pub vc_mag_pu: f64,
    /// Angle of vc in the post-jump frame (rad).
    pub vc_angle_rad: f64,
    /// 0 = pre-jump (0−), 1 = frozen-voltage Phase 1, 2 = optimal Phase 2.
    pub phase: u8,
}

fn sample(plant: &Plant, t_s: f64, vc: Dq, i2: Dq, phase: u8) -> Sample {
    Sample {
        t_s,
        p_poi_pu: plant.p_poi_pu(vc, i2, plant.steady.vg_pu),
        i2_mag_pu: i2.norm(),
        vc_mag_pu: vc.norm(),
        vc_angle_rad: angle(vc),
        phase,
    }
}

/// The pre-jump sample and Phase 1 sampled every `dt_s` up to `t_lim_s` inclusive.
pub fn phase1(ideal: &IdealResponse, p_pre_pu: f64, t_lim_s: f64, dt_s: f64) -> Vec<Sample> {
    let plant = ideal.plant();
    let vc = ideal.vc_0plus_pu;
    let mut out = vec![Sample {
        t_s: 0.0,
        p_poi_pu: p_pre_pu,
        i2_mag_pu: plant.steady.i2_pu.norm(),
        vc_mag_pu: vc.norm(),
        vc_angle_rad: angle(vc),
        phase: 0,
    }];
    let n = (t_lim_s / dt_s).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = t_lim_s * k as f64 / n as f64;
        out.push(sample(plant, t, vc, ideal.i2_at(t), 1));
    }
    out
}

/// Phase-2 samples from the solution `x` of `problem`, offset by `t_lim_s`.
pub fn phase2(plant: &Plant, problem: &Phase2Problem, x: &[f64], t_lim_s: f64) -> Vec<Sample> {
    let at = |j: usize| Dq::new(x[j], x[j + 1]);
    let mut out = Vec::with_capacity(3 * problem.intervals());
    let (mut tau, mut i_k) = (0.0, problem.i2_0_pu);
    for (k, &h) in problem.hs.iter().enumerate() {
        let vc = at(vc_index(k));
        let i_mid = problem.grid.advance(i_k, vc, 0.5 * h);
        let i_end = at(i2_index(k + 1));
        out.push(sample(plant, t_lim_s + tau, vc, i_k, 2));
        out.push(sample(plant, t_lim_s + (tau + 0.5 * h), vc, i_mid, 2));
        tau += h;
        out.push(sample(plant, t_lim_s + tau, vc, i_end, 2));
        i_k = i_end;
    }
    out
}

/// The exact Phase-2 sample at `t_s` after the jump (`t_lim ≤ t_s ≤ t_lim + T`, clamped):
/// the current follows the exact ZOH solution inside its interval, so a window boundary that
/// falls between samples is evaluated where it is, not at the next sample.
pub fn phase2_at(
    plant: &Plant,
    problem: &Phase2Problem,
    x: &[f64],
    t_lim_s: f64,
    t_s: f64,
) -> Sample {
    let at = |j: usize| Dq::new(x[j], x[j + 1]);
    let tau = (t_s - t_lim_s).max(0.0);
    let (mut k, mut start, mut i_k) = (0, 0.0, problem.i2_0_pu);
    while k + 1 < problem.intervals() && tau >= start + problem.hs[k] {
        start += problem.hs[k];
        i_k = at(i2_index(k + 1));
        k += 1;
    }
    let dt = (tau - start).min(problem.hs[k]);
    let vc = at(vc_index(k));
    sample(
        plant,
        t_lim_s + start + dt,
        vc,
        problem.grid.advance(i_k, vc, dt),
        2,
    )
}

/// First time after the jump at which P_poi is back at `p_pre_pu` in the opposing direction
/// `dir` ([`crate::conditions::opposing_sign`]): `dir·(P − P_pre) ≥ 0`, the end of the
/// non-opposing geometric excursion. Phase 1 is searched on its closed form (bisection to
/// 1e-12 s), Phase 2 on its samples (linear interpolation).
pub fn recovery_time(
    ideal: &IdealResponse,
    p_pre_pu: f64,
    t_lim_s: f64,
    phase2: &[Sample],
) -> Option<f64> {
    let dir = ideal.plant().conditions.opposing_sign();
    // In the opposing frame `dir·P` the geometric excursion is always a dip below `dir·P_pre`.
    let p_pre_pu = dir * p_pre_pu;
    let p = |t: f64| dir * ideal.powers_at(t).p_poi_pu;
    if p(0.0) >= p_pre_pu {
        return Some(0.0);
    }
    let n = 2000;
    for k in 1..=n {
        let (a, b) = (
            t_lim_s * (k - 1) as f64 / n as f64,
            t_lim_s * k as f64 / n as f64,
        );
        if p(b) >= p_pre_pu {
            let (mut lo, mut hi) = (a, b);
            while hi - lo > 1e-12 {
                let m = 0.5 * (lo + hi);
                if p(m) >= p_pre_pu {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            return Some(hi);
        }
    }
    phase2.windows(2).find_map(|w| {
        let (a, b) = (dir * w[0].p_poi_pu, dir * w[1].p_poi_pu);
        (b >= p_pre_pu).then(|| {
            let span = b - a;
            if a >= p_pre_pu || span <= 0.0 {
                w[0].t_s
            } else {
                w[0].t_s + (w[1].t_s - w[0].t_s) * (p_pre_pu - a) / span
            }
        })
    })
}

/// The non-opposing extreme of P_poi over samples with `start_s ≤ t ≤ end_s`, `(P, t)`:
/// the minimum for `dir = +1` (a negative jump, the paper's P_min^ph2), the maximum for
/// `dir = −1` (a positive jump).
pub fn window_extreme<'s>(
    samples: impl IntoIterator<Item = &'s Sample>,
    start_s: f64,
    end_s: f64,
    dir: f64,
) -> Option<(f64, f64)> {
    samples
        .into_iter()
        .filter(|s| s.t_s >= start_s - 1e-15 && s.t_s <= end_s + 1e-15)
        .map(|s| (s.p_poi_pu, s.t_s))
        .min_by(|a, b| (dir * a.0).total_cmp(&(dir * b.0)))
}
