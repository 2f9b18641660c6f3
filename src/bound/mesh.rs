//! Graded time mesh for the Phase-2 transcription.
//!
//! The limiter transition right after `t_lim` needs fine steps; later the trajectory relaxes
//! on the `τ_sync` scale. Because the zero-order-hold discretisation is exact for any step
//! length (see [`super::zoh`]), the step may grow without a stability or accuracy penalty on
//! the dynamics: `h(τ) = step·(1 + τ/grading)`. Halving `step` halves every interval, so the
//! mesh refines uniformly. This module only produces interval lengths.

/// Interval lengths `h_k` (s) covering `[0, horizon_s]` exactly, with `h(τ) = step·(1 + τ/grading)`.
///
/// A final sliver shorter than half its nominal length is merged into the previous interval.
pub fn graded(horizon_s: f64, step_s: f64, grading_s: f64) -> Vec<f64> {
    let mut hs = Vec::new();
    let mut tau = 0.0;
    while tau < horizon_s {
        let h = step_s * (1.0 + tau / grading_s);
        let left = horizon_s - tau;
        if left <= h {
            match hs.last_mut() {
                Some(prev) if left < 0.5 * h => *prev += left,
                _ => hs.push(left),
            }
            break;
        }
        hs.push(h);
        tau += h;
    }
    hs
}

/// The number of intervals [`graded`] gives, closely (±1), without building them:
/// `∫₀ᵀ dτ/h(τ) = (grading/step)·ln(1 + T/grading)`. Non-finite for non-finite inputs.
pub fn count(horizon_s: f64, step_s: f64, grading_s: f64) -> f64 {
    grading_s / step_s * (horizon_s / grading_s).ln_1p()
}

/// Knot times `τ_0 = 0, …, τ_N = horizon` (s) of a mesh.
pub fn knots(hs: &[f64]) -> Vec<f64> {
    let mut t = Vec::with_capacity(hs.len() + 1);
    t.push(0.0);
    let mut acc = 0.0;
    for h in hs {
        acc += h;
        t.push(acc);
    }
    t
}
