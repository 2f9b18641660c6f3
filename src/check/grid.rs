//! The grid's impedance as the POI voltage and current show it, when both are mapped as
//! phase quantities (`v_abc` and `i_abc`, or `p_abc`).
//!
//! Between the POI and the infinite bus there is only the grid's `Rg + jXg` (sec. II), so
//! in the stationary frame, space vectors in pu, `v_poi(t) = v_bus(t) + Rg·i2(t) +
//! (Xg/ω0)·di2/dt`, where the bus is a phasor `B` turning at f_nom, stepped by Δθ at t0. This
//! holds at every frequency the trace holds (the LC filter's ringing included), whatever the
//! unit does. Least squares over the two cycles before the jump and the 100 ms after it give
//! the bus phasor before and after the jump (so neither Δθ nor the bus's angle enters),
//! `Rg` and `Xg`, all linear; the unit's current change after the jump is what separates the
//! impedance from the bus. The equation is integrated over blocks of a quarter cycle, so the
//! derivative becomes the current's change across each and noise is not differentiated (the
//! noise on that change biases Xg low by its variance over the transient's; a quarter cycle
//! keeps that under a percent at 0.5 % noise); the bus turns at f_nom plus the offset read
//! before the jump. The declared SCR and X/R are then checked
//! against it (`consistency::grid_impedance`): a wrong SCR otherwise passes every other
//! check and moves the bound.
//!
//! The vectors come in the file's units; they are scaled to pu by the trace's own pre-jump
//! |v_poi| and |i2| (which the mapping converts), and the current's direction is taken from
//! the sign of the pre-jump power. It does not judge the fit and assumes the measurement point
//! is the POI.

use crate::series::idx_at;

/// Span read after the jump (s).
const AFTER_S: f64 = 0.1;

/// Length of each integration block (cycles of f_nom): long enough that the current's change
/// across it stands well above the noise (the integrated relation is exact at any length, so
/// longer blocks only cost rows), and about thirty still fit in the window.
const BLOCK_CYCLES: f64 = 1.0 / 4.0;

/// The grid impedance the trace shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GridFit {
    /// Resistance (pu).
    pub r_pu: f64,
    /// Reactance at f_nom (pu).
    pub x_pu: f64,
    /// Two standard deviations of |Z| from the least squares (pu).
    pub uncertainty_pu: f64,
    /// RMS of the residual over the RMS of the fitted signal (the model's miss).
    pub residual_rel: f64,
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
    /// Fewer than [`MIN_SAMPLES_PER_CYCLE`] samples a cycle (the count).
    Coarse(f64),
}

/// Fewest samples a cycle of f_nom the fit is made on. Its discretisation error is not in
/// its uncertainty and grows about linearly with the step: on the droop model at SCR 3 the
/// fit was off by 1.5 % every 0.25 ms (67 a cycle at 60 Hz), 2.5 % every 0.5 ms and 5.4 %
/// every 1 ms, where the 5 % tolerance would fail a right declaration.
pub(crate) const MIN_SAMPLES_PER_CYCLE: f64 = 64.0;

/// What the fit reads.
pub(crate) struct Phasors<'a> {
    pub time_s: &'a [f64],
    pub v: &'a [Vec<f64>; 2],
    pub i: &'a [Vec<f64>; 2],
    /// Pre-jump means of |v_poi|, |i2| and P_poi (pu).
    pub v_pre_pu: f64,
    pub i_pre_pu: f64,
    pub p_pre_pu: f64,
    /// The bus's frequency offset from f_nom (Hz), read before the jump.
    pub offset_hz: f64,
}

fn mean_abs(x: &[Vec<f64>; 2], a: usize, b: usize) -> f64 {
    (a..b).map(|k| x[0][k].hypot(x[1][k])).sum::<f64>() / (b - a).max(1) as f64
}

type Vec6 = nalgebra::SVector<f64, 6>;

/// Fits `v = B·e^{jωt} + R·i + (X/ω0)·di/dt` with `B` one phasor before the jump and another
/// after it (so neither Δθ nor the bus's angle enters), ω the bus's frequency (f_nom plus
/// `offset_hz`), integrated over blocks of [`BLOCK_CYCLES`] (trapezoids; the derivative
/// term integrates to the current's change, so noise is not differentiated). Blocks that
/// straddle the jump are left out.
pub(crate) fn fit(ph: &Phasors, t0: f64, f_nom_hz: f64) -> Result<GridFit, Unfit> {
    let t = ph.time_s;
    let w0 = 2.0 * std::f64::consts::PI * f_nom_hz;
    let w = w0 + 2.0 * std::f64::consts::PI * ph.offset_hz;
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
    let at = |k: usize| {
        let u = w * t[k];
        (
            (sv * ph.v[0][k], sv * ph.v[1][k]),
            (si * ph.i[0][k], si * ph.i[1][k]),
            (u.cos(), u.sin()),
        )
    };
    let step = (t[b] - t[a]) / (b - a) as f64;
    let per_cycle = 1.0 / (f_nom_hz * step);
    if per_cycle < MIN_SAMPLES_PER_CYCLE * (1.0 - 1e-9) {
        return Err(Unfit::Coarse(per_cycle));
    }
    let per_block = ((BLOCK_CYCLES / f_nom_hz / step).round() as usize).max(1);
    let mut rows: Vec<(Vec6, f64)> = Vec::new();
    for (lo, hi) in [(a, k0 - 1), (k0, b)] {
        let post = lo >= k0;
        let mut s = lo;
        while s + per_block <= hi {
            let e = s + per_block;
            // Trapezoids of v, u and i over [t_s, t_e]; the current's change across it.
            let (mut y, mut u, mut i) = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0));
            let first = at(s);
            let mut p = first;
            for k in s..e {
                let h = 0.5 * (t[k + 1] - t[k]);
                let q = at(k + 1);
                y = (y.0 + h * (p.0 .0 + q.0 .0), y.1 + h * (p.0 .1 + q.0 .1));
                i = (i.0 + h * (p.1 .0 + q.1 .0), i.1 + h * (p.1 .1 + q.1 .1));
                u = (u.0 + h * (p.2 .0 + q.2 .0), u.1 + h * (p.2 .1 + q.2 .1));
                p = q;
            }
            let (first, last) = (first.1, p.1);
            let d = ((last.0 - first.0) / w0, (last.1 - first.1) / w0);
            let (bx, by) = if post { (2, 3) } else { (0, 1) };
            // ∫v = B·∫u + R·∫i + (X/ω0)·Δi, real and imaginary parts.
            let mut re = Vec6::zeros();
            (re[bx], re[by], re[4], re[5]) = (u.0, -u.1, i.0, d.0);
            let mut im = Vec6::zeros();
            (im[bx], im[by], im[4], im[5]) = (u.1, u.0, i.1, d.1);
            rows.push((re, y.0));
            rows.push((im, y.1));
            s = e;
        }
    }
    let (mut ata, mut atb) = (nalgebra::SMatrix::<f64, 6, 6>::zeros(), Vec6::zeros());
    for (r, y) in &rows {
        ata += r * r.transpose();
        atb += r * *y;
    }
    let inv = ata.try_inverse().ok_or(Unfit::Singular)?;
    let beta = inv * atb;
    let ss: f64 = rows.iter().map(|(r, y)| (y - r.dot(&beta)).powi(2)).sum();
    let yy: f64 = rows.iter().map(|(_, y)| y * y).sum();
    let dof = rows.len().saturating_sub(6).max(1) as f64;
    let (r, x) = (beta[4], beta[5]);
    let z = r.hypot(x);
    // Var|Z| = gᵀ Cov g, g = (R, X)/|Z| over the (R, X) block of σ²(AᵀA)⁻¹.
    let var = ss / dof * (r * r * inv[(4, 4)] + 2.0 * r * x * inv[(4, 5)] + x * x * inv[(5, 5)])
        / (z * z).max(1e-30);
    if !(var.is_finite() && var >= 0.0) || rows.len() < 16 {
        return Err(Unfit::Singular);
    }
    Ok(GridFit {
        r_pu: r,
        x_pu: x,
        uncertainty_pu: 2.0 * var.sqrt(),
        residual_rel: (ss / yy.max(1e-30)).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bus 1∠0 stepping to 1∠Δθ behind `R + jX`, driven by a current whose amplitude and
    /// angle move after the jump (any current: the relation is the network's), sampled every
    /// `dt`; the voltage in volts (×`kv`), the current reversed (load convention) in amperes.
    fn synthetic(r: f64, x: f64, dt: f64, kv: f64) -> (Vec<f64>, [Vec<f64>; 2], [Vec<f64>; 2]) {
        synthetic_at(r, x, dt, kv, 0.0)
    }

    /// [`synthetic`] with the bus (and the current) turning at 60 Hz + `offset_hz`.
    fn synthetic_at(
        r: f64,
        x: f64,
        dt: f64,
        kv: f64,
        offset_hz: f64,
    ) -> (Vec<f64>, [Vec<f64>; 2], [Vec<f64>; 2]) {
        let w0 = 2.0 * std::f64::consts::PI * 60.0;
        let w = w0 + 2.0 * std::f64::consts::PI * offset_hz;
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
            let a = w * t + ph;
            (m * a.cos(), m * a.sin())
        };
        let (mut v, mut i) = ([vec![], vec![]], [vec![], vec![]]);
        for &tk in &t {
            let (ia, ib) = cur(tk);
            // The derivative from the right: at t0 the current's slope jumps, and v(t0) is
            // the voltage just after it.
            let h = 1e-8;
            let (pa, pb) = cur(tk + h);
            let (da, db) = ((pa - ia) / h / w0, (pb - ib) / h / w0);
            let bus = w * tk + if tk >= 0.2 { -25f64.to_radians() } else { 0.0 };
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
                offset_hz: 0.0,
            };
            let g = fit(&ph, 0.2, 60.0).unwrap();
            assert!(
                (g.r_pu - r).abs() < 2e-3 && (g.x_pu - x).abs() < 2e-3,
                "{r} {x} {dt}: {g:?}"
            );
            assert!(g.residual_rel < 1e-3, "{g:?}");
        }
    }

    #[test]
    fn no_fit_without_a_pre_jump_window_or_power_or_on_a_coarse_trace() {
        let (t, v, i) = synthetic(0.05, 0.3, 50e-6, 1.0);
        let ph = |p| Phasors {
            time_s: &t,
            v: &v,
            i: &i,
            v_pre_pu: 1.0,
            i_pre_pu: 1.0,
            p_pre_pu: p,
            offset_hz: 0.0,
        };
        assert_eq!(fit(&ph(0.9), 0.01, 60.0), Err(Unfit::TooShort));
        assert_eq!(fit(&ph(0.0), 0.2, 60.0), Err(Unfit::NoScale));
        // Every 0.5 ms at 60 Hz: 33 samples a cycle.
        let (t, v, i) = synthetic(0.05, 0.3, 5e-4, 1.0);
        let coarse = Phasors {
            time_s: &t,
            v: &v,
            i: &i,
            ..ph(0.9)
        };
        assert!(
            matches!(fit(&coarse, 0.2, 60.0), Err(Unfit::Coarse(n)) if (n - 33.33).abs() < 0.01)
        );
    }

    fn phasors<'a>(
        t: &'a [f64],
        v: &'a [Vec<f64>; 2],
        i: &'a [Vec<f64>; 2],
        kv: f64,
        offset_hz: f64,
    ) -> Phasors<'a> {
        let k = idx_at(t, 0.15);
        Phasors {
            time_s: t,
            v,
            i,
            v_pre_pu: v[0][k].hypot(v[1][k]) / kv,
            i_pre_pu: i[0][k].hypot(i[1][k]) / 1000.0,
            p_pre_pu: (v[0][k] * -i[0][k] + v[1][k] * -i[1][k]) / kv / 1000.0,
            offset_hz,
        }
    }

    /// White noise of 0.5 % of the amplitude on every phase quantity at 20 µs, eight draws: a
    /// derivative by differences would amplify it by 1/(ω0·dt) ≈ 130. The integral blocks
    /// read |Z| with the spread the stated uncertainty (2σ) claims: every draw within 1.5×
    /// it (3σ), their RMS error within 0.75× it, their mean within a third of it.
    #[test]
    fn noise_on_the_phase_quantities_is_not_differentiated() {
        let (r, x) = (0.0548, 0.3288);
        let (t, clean_v, clean_i) = synthetic(r, x, 20e-6, 1.0);
        let scale = phasors(&t, &clean_v, &clean_i, 1.0, 0.0);
        let (mut errs, mut widths) = (vec![], vec![]);
        for seed in 1..=8u64 {
            let (mut v, mut i) = (clean_v.clone(), clean_i.clone());
            let mut s = seed;
            let mut uniform = || {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                2.0 * 3f64.sqrt() * ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
            };
            for c in 0..2 {
                for k in 0..t.len() {
                    v[c][k] += 0.005 * uniform();
                    i[c][k] += 5.0 * uniform();
                }
            }
            let g = fit(
                &Phasors {
                    v: &v,
                    i: &i,
                    ..scale
                },
                0.2,
                60.0,
            )
            .unwrap();
            let err = g.r_pu.hypot(g.x_pu) - r.hypot(x);
            assert!(err.abs() < 1.5 * g.uncertainty_pu, "{seed}: {g:?}");
            errs.push(err);
            widths.push(g.uncertainty_pu);
        }
        let n = errs.len() as f64;
        let width = widths.iter().sum::<f64>() / n;
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let mean = errs.iter().sum::<f64>() / n;
        assert!(width < 0.03 * r.hypot(x), "{widths:?}");
        assert!(
            rms < 0.75 * width && mean.abs() < width / 3.0,
            "{errs:?} {width}"
        );
    }

    /// A bus 0.2 Hz off nominal: read at f_nom the bus phasor would turn 0.14 rad over the
    /// window and leak into the impedance; with the offset given the fit is exact again, and
    /// without it the misfit shows.
    #[test]
    fn the_bus_turns_at_the_offset_frequency() {
        let (r, x) = (0.05, 0.3);
        let (t, v, i) = synthetic_at(r, x, 50e-6, 1.0, 0.2);
        let g = fit(&phasors(&t, &v, &i, 1.0, 0.2), 0.2, 60.0).unwrap();
        assert!(
            (g.r_pu - r).abs() < 2e-3 && (g.x_pu - x).abs() < 2e-3,
            "{g:?}"
        );
        let off = fit(&phasors(&t, &v, &i, 1.0, 0.0), 0.2, 60.0).unwrap();
        assert!(off.residual_rel > 10.0 * g.residual_rel, "{g:?} {off:?}");
    }
}
