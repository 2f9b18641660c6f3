//! The Proposition-1 geometric dip on the trace's own samples: the frozen-voltage P_poi (eq.
//! vmeas on the closed form of [`crate::ideal`]) after the declared filter, and when it ends.
//! Physics, never a failure: this module predicts; the verdict compares.

use super::*;

/// Predicted non-opposing initial excursion on the trace's own samples, after the declared
/// filter: the frozen-voltage P_poi (eq. vmeas on the closed form) sampled where the trace is.
pub(super) fn predicted_geometric(
    plant: &Plant,
    measured: &Measured,
    t0: f64,
    window_s: f64,
    filter_ms: Option<f64>,
) -> f64 {
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let dir = if plant.conditions.dtheta_rad < 0.0 {
        1.0
    } else {
        -1.0
    };
    let (t, mut p): (Vec<f64>, Vec<f64>) = measured
        .time_s
        .iter()
        .filter(|&&x| x >= t0 - 0.01 && x <= t0 + window_s)
        .map(|&x| {
            (
                x,
                if x < t0 {
                    p_pre
                } else {
                    ideal.powers_at(x - t0).p_poi_pu
                },
            )
        })
        .unzip();
    if let Some(ms) = filter_ms.filter(|&m| m > 0.0) {
        low_pass(&t, &mut p, ms * 1e-3);
    }
    t.iter()
        .zip(&p)
        .filter(|(&x, _)| x >= t0)
        .map(|(_, &v)| dir * (v - p_pre))
        .fold(0.0, f64::min)
        .abs()
}

/// When the frozen-voltage P_poi is back at P_pre (s after the jump): the end of the
/// Proposition-1 geometric dip; half a cycle when it does not return within a cycle.
pub(super) fn geometric_end(plant: &Plant) -> f64 {
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let cycle = 1.0 / plant.conditions.f_nom_hz;
    bound::trajectory::recovery_time(&ideal, p_pre, cycle, &[]).unwrap_or(0.5 * cycle)
}
