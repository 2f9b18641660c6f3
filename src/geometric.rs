//! The Proposition-1 geometric dip on the trace's own samples: the frozen-voltage P_poi (eq.
//! vmeas on the closed form of [`crate::ideal`]) after the declared filter, and when it ends.
//! Physics, never a failure: this module predicts; the verdict, the cross-checks and the
//! reading of the optimum ([`crate::equivalent`]) use it to exempt that dip.

use crate::conditions::opposing_sign;
use crate::ideal::IdealResponse;
use crate::plant::Plant;
use crate::series::{idx_at, low_pass};

/// Longest Phase 1 the cross-checks compare (s): inner voltage loops act within a few ms.
const PHASE1_MAX_S: f64 = 1e-3;

/// The end of Phase 1 as far as every voltage-source controller follows it (s after the
/// jump): until the frozen current reaches I_th, at most 1 ms and a quarter cycle.
pub(crate) fn phase1_end_s(plant: &Plant, i_th_pu: f64) -> f64 {
    phase1_end_from(
        IdealResponse::new(plant).t_lim_s(i_th_pu),
        plant.conditions.f_nom_hz,
    )
}

/// [`phase1_end_s`] from the frozen current's `t_lim` (s, `None`: it never reaches I_th).
pub(crate) fn phase1_end_from(t_lim_s: Option<f64>, f_nom_hz: f64) -> f64 {
    let cycle = 1.0 / f_nom_hz;
    t_lim_s.unwrap_or(cycle).min(PHASE1_MAX_S).min(0.25 * cycle)
}

/// The trace's deviation `P − p_pre` at each sample of a prediction `(t − t0, P_pred −
/// P_pre)`, paired with the prediction: `(trace, predicted)`.
pub(crate) fn paired(
    time_s: &[f64],
    p: &[f64],
    p_pre: f64,
    t0: f64,
    predicted: &[(f64, f64)],
) -> Vec<(f64, f64)> {
    let Some(last) = time_s.len().checked_sub(1) else {
        return Vec::new();
    };
    predicted
        .iter()
        .map(|&(dt, q)| (p[idx_at(time_s, t0 + dt - 1e-12).min(last)] - p_pre, q))
        .collect()
}

/// The least-squares scale of the trace on the prediction, `k = Σ d·p / Σ p²` over
/// [`paired`] samples (1 when the trace follows the prediction); `None` when the prediction
/// is empty or zero.
pub(crate) fn scale_on(pairs: &[(f64, f64)]) -> Option<f64> {
    let (dp, pp) = pairs
        .iter()
        .fold((0.0, 0.0), |(dp, pp), &(d, q)| (dp + d * q, pp + q * q));
    (pp > 0.0).then(|| dp / pp)
}

/// The predicted deviation `P_pred − P_pre` (signed, pu) after the declared filter at the
/// trace's samples in `[t0, t0 + window_s]`, as `(t − t0, deviation)`: the frozen-voltage
/// P_poi (eq. vmeas on the closed form).
pub(crate) fn predicted_deviation(
    plant: &Plant,
    time_s: &[f64],
    t0: f64,
    window_s: f64,
    filter_ms: Option<f64>,
) -> Vec<(f64, f64)> {
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let at = |dt: f64| ideal.powers_at(dt).p_poi_pu;
    predicted_through((time_s, t0, window_s), filter_ms, p_pre, at)
}

/// The predicted frozen-voltage change of |i2| (pu) after the filter the trace's |i2| went
/// through (`filter_ms`, `None` when it is raw) at the trace's samples in `[t0, t0 +
/// window_s]`, as `(t − t0, |i2|_pred − |i2(0−)|)`.
pub(crate) fn predicted_current(
    plant: &Plant,
    time_s: &[f64],
    t0: f64,
    window_s: f64,
    filter_ms: Option<f64>,
) -> Vec<(f64, f64)> {
    let ideal = IdealResponse::new(plant);
    let i_pre = plant.steady.i2_pu.norm();
    let at = |dt: f64| ideal.i2_mag_at(dt);
    predicted_through((time_s, t0, window_s), filter_ms, i_pre, at)
}

/// `at(t − t0)` after the filter at the trace's samples in `[t0, t0 + window_s]`, less
/// `pre`, as `(t − t0, deviation)`; `pre` before t0, so that the filter starts in steady
/// state.
fn predicted_through(
    (time_s, t0, window_s): (&[f64], f64, f64),
    filter_ms: Option<f64>,
    pre: f64,
    at: impl Fn(f64) -> f64,
) -> Vec<(f64, f64)> {
    let (t, mut v): (Vec<f64>, Vec<f64>) = time_s
        .iter()
        .filter(|&&x| x >= t0 - 0.01 && x <= t0 + window_s)
        .map(|&x| (x, if x < t0 { pre } else { at(x - t0) }))
        .unzip();
    if let Some(ms) = filter_ms.filter(|&m| m > 0.0) {
        low_pass(&t, &mut v, ms * 1e-3);
    }
    t.iter()
        .zip(&v)
        .filter(|(&x, _)| x >= t0)
        .map(|(&x, &y)| (x - t0, y - pre))
        .collect()
}

/// The Proposition-1 dip as the trace shows it: when the frozen-voltage P_poi of `plant`,
/// read through the trace's filter at the trace's samples, is back at P_pre in the opposing
/// direction (s after the jump; half a cycle when it is not back within a cycle), and the
/// dip's depth before then (its non-opposing excursion there, pu ≥ 0).
pub(crate) fn filtered_geometric_dip(
    plant: &Plant,
    time_s: &[f64],
    t0: f64,
    filter_ms: Option<f64>,
) -> (f64, f64) {
    let cycle = 1.0 / plant.conditions.f_nom_hz;
    let dir = plant.conditions.opposing_sign();
    let dev = predicted_deviation(plant, time_s, t0, cycle, filter_ms);
    let end = dev
        .iter()
        .find(|&&(t, d)| t > 0.0 && dir * d >= 0.0)
        .map_or(0.5 * cycle, |&(t, _)| t);
    let before = &dev[..dev.partition_point(|&(t, _)| t <= end)];
    (end, non_opposing(before, plant.conditions.dtheta_rad))
}

/// The non-opposing part of a predicted deviation (≥ 0): `max(0, −min dir·d)`, `dir =
/// −sign(Δθ)`.
pub(crate) fn non_opposing(deviation: &[(f64, f64)], dtheta_rad: f64) -> f64 {
    let dir = opposing_sign(dtheta_rad);
    deviation
        .iter()
        .map(|&(_, d)| dir * d)
        .fold(0.0, f64::min)
        .abs()
}

/// When the frozen-voltage P_poi is back at P_pre in the opposing direction (s after the
/// jump): the end of the Proposition-1 geometric dip, `dir·(P(t) − P_pre) ≥ 0` with `dir =
/// −sign(Δθ)` (a negative jump dips P first, a positive one raises it first); found on the
/// closed form by a scan of one cycle and bisection to 1e-12 s; half a cycle when it does not
/// return within a cycle.
pub(crate) fn geometric_end(plant: &Plant) -> f64 {
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let dir = plant.conditions.opposing_sign();
    let back = |t: f64| dir * (ideal.powers_at(t).p_poi_pu - p_pre) >= 0.0;
    let cycle = 1.0 / plant.conditions.f_nom_hz;
    let n = 2000;
    let hit = (1..=n)
        .map(|k| cycle * k as f64 / n as f64)
        .find(|&t| back(t));
    match hit {
        None => 0.5 * cycle,
        Some(b) => {
            let (mut lo, mut hi) = (b - cycle / n as f64, b);
            while hi - lo > 1e-12 {
                let m = 0.5 * (lo + hi);
                if back(m) {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            hi
        }
    }
}
