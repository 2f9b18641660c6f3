//! The grid's impedance as the POI voltage and current show it, when both are mapped as
//! phase quantities (`v_abc` and `i_abc`, or `p_abc`).
//!
//! Between the POI and the infinite bus there is only the grid's `Rg + jXg` (sec. II), so
//! in the stationary frame, space vectors in pu, `v_poi(t) = v_bus(t) + Rg·i2(t) +
//! (Xg/ω0)·di2/dt`, where the bus is a phasor `B` turning at f_nom, stepped by Δθ at t0. This
//! holds at every frequency the trace holds (the LC filter's ringing included), whatever the
//! unit does. Least squares over the two cycles before the jump and the 100 ms after it give
//! `B`, `Rg` and `Xg` (linear in them); the unit's current change after the jump is what
//! separates the impedance from the bus phasor. The declared SCR and X/R are then checked
//! against it (`consistency::grid_impedance`): a wrong SCR otherwise passes every other
//! check and moves the bound.
//!
//! The vectors come in the file's units; they are scaled to pu by the trace's own pre-jump
//! |v_poi| and |i2| (which the mapping converts), and the current's direction is taken from
//! the sign of the pre-jump power. The derivative is a central difference. It does not judge
//! the fit and assumes the measurement point is the POI.

use crate::series::idx_at;
use nalgebra::{Matrix4, Vector4};

/// Span read after the jump (s).
const AFTER_S: f64 = 0.1;

/// The grid impedance the trace shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GridFit {
    /// Resistance (pu).
    pub r_pu: f64,
    /// Reactance at f_nom (pu).
    pub x_pu: f64,
    /// Two standard deviations of |Z| from the least squares (pu).
    pub uncertainty_pu: f64,
    /// RMS of the residual over the RMS of |v_poi| (the model's miss).
    pub residual_rel: f64,
    /// Samples read.
    pub samples: usize,
}

/// Why the impedance cannot be read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Unfit {
    /// Fewer than two cycles before the jump in the trace, or too few samples after it.
    TooShort,
    /// No pre-jump |v_poi| or |i2| in pu to scale the vectors, or no pre-jump power to give
    /// the current's direction.
    NoScale,
    /// The current does not change enough after the jump to separate the impedance.
    Singular,
}

/// What the fit reads.
pub(crate) struct Phasors<'a> {
    pub time_s: &'a [f64],
    pub v: &'a [Vec<f64>; 2],
    pub i: &'a [Vec<f64>; 2],
    /// Pre-jump means of |v_poi|, |i2| and P_poi (pu).
    pub v_pre_pu: f64,
    pub i_pre_pu: f64,
    pub p_pre_pu: f64,
}

fn mean_abs(x: &[Vec<f64>; 2], a: usize, b: usize) -> f64 {
    (a..b).map(|k| x[0][k].hypot(x[1][k])).sum::<f64>() / (b - a).max(1) as f64
}

/// Fits `v = B·e^{jω0 t}·e^{jΔθ·[t ≥ t0]} + R·i + (X/ω0)·di/dt` (see the module's doc).
pub(crate) fn fit(ph: &Phasors, t0: f64, f_nom_hz: f64, dtheta_rad: f64) -> Result<GridFit, Unfit> {
    let t = ph.time_s;
    let w0 = 2.0 * std::f64::consts::PI * f_nom_hz;
    let (a, k0, b) = (
        idx_at(t, t0 - 2.0 / f_nom_hz),
        idx_at(t, t0),
        idx_at(t, t0 + AFTER_S).min(t.len().saturating_sub(1)),
    );
    if t.first().is_none_or(|&s| s > t0 - 2.0 / f_nom_hz) || k0 < a + 8 || b < k0 + 8 {
        return Err(Unfit::TooShort);
    }
    let (sv, si) = (
        ph.v_pre_pu / mean_abs(ph.v, a, k0),
        ph.i_pre_pu / mean_abs(ph.i, a, k0),
    );
    // The current's direction: the pre-jump power Re(v·conj(i)) has the sign of P_poi.
    let p_vec = (a..k0)
        .map(|k| ph.v[0][k] * ph.i[0][k] + ph.v[1][k] * ph.i[1][k])
        .sum::<f64>()
        * sv
        * si
        / (k0 - a) as f64;
    if !(sv.is_finite() && si.is_finite()) || ph.p_pre_pu.abs() < 0.05 || p_vec.abs() < 0.05 {
        return Err(Unfit::NoScale);
    }
    let si = si * (p_vec * ph.p_pre_pu).signum();
    let (mut ata, mut atb) = (Matrix4::<f64>::zeros(), Vector4::<f64>::zeros());
    let mut rows = Vec::with_capacity(2 * (b - a));
    for k in a.max(1)..b {
        let h = t[k + 1] - t[k - 1];
        let (ia, ib) = (si * ph.i[0][k], si * ph.i[1][k]);
        let da = si * (ph.i[0][k + 1] - ph.i[0][k - 1]) / h / w0;
        let db = si * (ph.i[1][k + 1] - ph.i[1][k - 1]) / h / w0;
        let ang = w0 * t[k] + if t[k] >= t0 { dtheta_rad } else { 0.0 };
        let (c, s) = (ang.cos(), ang.sin());
        // v = (Bx + jBy)(c + js) + R(ia + j ib) + X(da + j db).
        for (row, y) in [
            (Vector4::new(c, -s, ia, da), sv * ph.v[0][k]),
            (Vector4::new(s, c, ib, db), sv * ph.v[1][k]),
        ] {
            ata += row * row.transpose();
            atb += row * y;
            rows.push((row, y));
        }
    }
    let inv = ata.try_inverse().ok_or(Unfit::Singular)?;
    let beta = inv * atb;
    let ss: f64 = rows.iter().map(|(r, y)| (y - r.dot(&beta)).powi(2)).sum();
    let yy: f64 = rows.iter().map(|(_, y)| y * y).sum();
    let dof = rows.len().saturating_sub(4).max(1) as f64;
    let (r, x) = (beta[2], beta[3]);
    let z = r.hypot(x);
    // Var|Z| = gᵀ Cov g, g = (R, X)/|Z| over the (R, X) block of σ²(AᵀA)⁻¹.
    let var = ss / dof * (r * r * inv[(2, 2)] + 2.0 * r * x * inv[(2, 3)] + x * x * inv[(3, 3)])
        / (z * z).max(1e-30);
    if !(var.is_finite() && var >= 0.0) || inv[(3, 3)] * yy > 1e12 * dof {
        return Err(Unfit::Singular);
    }
    Ok(GridFit {
        r_pu: r,
        x_pu: x,
        uncertainty_pu: 2.0 * var.sqrt(),
        residual_rel: (ss / yy.max(1e-30)).sqrt(),
        samples: b - a,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bus 1∠0 stepping to 1∠Δθ behind `R + jX`, driven by a current whose amplitude and
    /// angle move after the jump (any current: the relation is the network's), sampled every
    /// `dt`; the voltage in volts (×`kv`), the current reversed (load convention) in amperes.
    fn synthetic(r: f64, x: f64, dt: f64, kv: f64) -> (Vec<f64>, [Vec<f64>; 2], [Vec<f64>; 2]) {
        let w0 = 2.0 * std::f64::consts::PI * 60.0;
        let t: Vec<f64> = (0..(0.4 / dt) as usize).map(|k| k as f64 * dt).collect();
        let cur = |t: f64| {
            let (m, ph) = if t < 0.2 {
                (1.0, -0.1)
            } else {
                let u = t - 0.2;
                (
                    1.0 + 0.6 * (-u / 0.01).exp() * (1.0 - (-u / 0.001).exp()),
                    -0.1 - 0.3 * (1.0 - (-u / 0.02).exp()),
                )
            };
            let a = w0 * t + ph;
            (m * a.cos(), m * a.sin())
        };
        let (mut v, mut i) = ([vec![], vec![]], [vec![], vec![]]);
        for &tk in &t {
            let (ia, ib) = cur(tk);
            let h = 1e-7;
            let (pa, pb) = cur(tk + h);
            let (ma, mb) = cur(tk - h);
            let (da, db) = ((pa - ma) / (2.0 * h) / w0, (pb - mb) / (2.0 * h) / w0);
            let bus = w0 * tk + if tk >= 0.2 { -25f64.to_radians() } else { 0.0 };
            v[0].push(kv * (bus.cos() + r * ia + x * da));
            v[1].push(kv * (bus.sin() + r * ib + x * db));
            i[0].push(-1000.0 * ia);
            i[1].push(-1000.0 * ib);
        }
        (t, v, i)
    }

    #[test]
    fn the_impedance_behind_the_poi_is_read_back_in_any_unit_and_sign() {
        for (r, x, dt) in [
            (0.0548, 0.3288, 20e-6),
            (0.1, 0.3, 1e-4),
            (0.02, 0.2, 50e-6),
        ] {
            let (t, v, i) = synthetic(r, x, dt, 230.0);
            let k = idx_at(&t, 0.15);
            let (vpre, ipre) = (
                v[0][k].hypot(v[1][k]) / 230.0,
                i[0][k].hypot(i[1][k]) / 1000.0,
            );
            let p = (v[0][k] * -i[0][k] + v[1][k] * -i[1][k]) / 230.0 / 1000.0;
            let ph = Phasors {
                time_s: &t,
                v: &v,
                i: &i,
                v_pre_pu: vpre,
                i_pre_pu: ipre,
                p_pre_pu: p,
            };
            let g = fit(&ph, 0.2, 60.0, -25f64.to_radians()).unwrap();
            assert!(
                (g.r_pu - r).abs() < 2e-3 && (g.x_pu - x).abs() < 2e-3,
                "{r} {x} {dt}: {g:?}"
            );
            assert!(g.residual_rel < 1e-3, "{g:?}");
        }
    }

    #[test]
    fn no_fit_without_a_pre_jump_window_or_power() {
        let (t, v, i) = synthetic(0.05, 0.3, 50e-6, 1.0);
        let ph = |p| Phasors {
            time_s: &t,
            v: &v,
            i: &i,
            v_pre_pu: 1.0,
            i_pre_pu: 1.0,
            p_pre_pu: p,
        };
        assert_eq!(fit(&ph(0.9), 0.01, 60.0, -0.4), Err(Unfit::TooShort));
        assert_eq!(fit(&ph(0.0), 0.2, 60.0, -0.4), Err(Unfit::NoScale));
    }
}
