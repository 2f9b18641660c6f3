//! The jump angle and the source reactance read together from Phase 1, for a trace whose
//! phase voltages cannot show the jump angle (none mapped, or the unit not settled).
//!
//! Over Phase 1 a voltage-source inverter follows the frozen-voltage response of its voltage
//! stiff behind a source reactance `Xs` (`super::source`). On P_poi alone a larger |Δθ| and a
//! larger `Xs` look alike (both deepen the excursion), but they move the current apart: after
//! a larger jump |i2| rises faster, behind a larger reactance slower (the current's change
//! is about `2 sin(|Δθ|/2) / (Xs + L2 + Lg)`, the step of P_poi about `(L2 + Xs)/(Xs + L2 +
//! Lg)` of the bus's). So P_poi and |i2| together fix both. This module fits `(Δθ, Xs)` by
//! least squares on both deviations from their pre-jump values over Phase 1, each weighted
//! by the trace's own size, both read through [`READ_FILTER_S`]: the trace as `check` reads
//! it, the prediction through the trace's declared filter and then this one. That takes out
//! the LC filter's ringing, which no frozen-voltage model has, and treats trace and model
//! alike. Δθ keeps the declared sign (`initial_current` and `initial_excursion` judge the
//! sign) and is searched over a quarter to four times the declared size.
//!
//! Its uncertainty is two standard deviations of the linearised estimator, with each
//! signal's noise taken as its filtered pre-jump variance plus the fit's residual variance,
//! correlated as a first-order filter correlates white noise (`exp(−|Δt|/τ)`): so neither
//! noise nor a response the frozen model does not explain passes for precision.
//!
//! It does not judge the reading (`consistency::jump_angle_in_phase1` does). `check` makes
//! it whenever |i2| is mapped and the phase voltages cannot decide Δθ (none mapped, or not
//! readable), with or without a declared source reactance (`source::infer`); a reading the
//! frozen-voltage model does not explain, or an uncertain one, is not evaluated.

use crate::conditions::TestConditions;
use crate::geometric::{phase1_end_from, phase1_end_s};
use crate::ideal::IdealResponse;
use crate::mapping::Measured;
use crate::plant::Plant;
use crate::series::{idx_at, low_pass};

/// The time constant both the trace and the prediction are read through (s): the paper's
/// 1 ms measurement filter, about ten periods of the LC resonances it takes out.
pub(crate) const READ_FILTER_S: f64 = 1e-3;

/// Fewest samples of Phase 1 the reading is made on. On fewer, the LC filter's ringing
/// aliased into them bends the two-parameter fit without showing in its residual: on the
/// reference models sampled every 0.2–0.3 ms (3–4 samples) the reading was off by up to 1.7°
/// while claiming ±0.4°; from 8 samples (every 100 µs at −25°) it was within 0.5°.
pub(super) const MIN_SAMPLES: usize = 8;

/// At most this many samples of Phase 1 enter the fit (a finer trace is read at a stride).
const MAX_SAMPLES: usize = 200;

/// Grid over the searched Δθ (a quarter to four times the declared) and over `[0, x_max]`
/// scanned before the fit is refined.
const SCAN: (usize, usize) = (46, 21);

/// Δθ and `Xs` as Phase 1 shows them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Phase1Angle {
    /// The jump angle that fits best (rad, the declared sign).
    pub dtheta_rad: f64,
    /// The source reactance fitted with it (pu).
    pub x_pu: f64,
    /// Two standard deviations of `dtheta_rad` (rad); infinite when the fit does not fix it.
    pub uncertainty_rad: f64,
    /// The larger of the two signals' misfits, each `Σ residual² / Σ deviation²` (0: the
    /// trace follows the fitted response exactly).
    pub misfit: f64,
    /// The fit lies at an end of the Δθ range searched: the jump is at least that far from
    /// the declared one.
    pub at_edge: bool,
    /// Phase 1 as read (s after the jump).
    pub window_s: f64,
    /// Samples of Phase 1 the fit used.
    pub samples: usize,
}

/// Why Phase 1 cannot be read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Unread {
    /// No |i2| mapped.
    NoCurrent,
    /// Fewer samples in Phase 1 than the pack's `geometric_samples` (the count).
    TooFew(usize),
    /// No steady state behind any candidate, or no pre-jump sample.
    NoFit,
}

/// How Phase 1 is read.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Setting {
    /// I_th (pu): Phase 1 ends where the terminal-stiff frozen current, or the trace's
    /// |i2|, reaches it.
    pub i_th_pu: f64,
    /// The trace's filter on P_poi (ms), which the prediction goes through first.
    pub filter_ms: Option<f64>,
    /// The filter the trace's |i2| went through (ms; `None`: raw).
    pub current_filter_ms: Option<f64>,
    /// The pre-jump window (s): the noise is read there.
    pub pre_window_s: f64,
    /// Samples Phase 1 must hold.
    pub min_samples: usize,
    /// The largest source reactance searched (pu).
    pub x_max_pu: f64,
}

/// One signal of the trace over Phase 1: deviations from the pre-jump mean after the read
/// filter, their sum of squares, and the filtered pre-jump variance.
struct Signal {
    dev: Vec<f64>,
    size: f64,
    noise_var: f64,
}

impl Signal {
    fn new(t: &[f64], x: &[f64], pre: usize, picks: &[usize], last: usize) -> Self {
        let mut y = x[pre..=last].to_vec();
        low_pass(&t[pre..=last], &mut y, READ_FILTER_S);
        let n_pre = picks[0] - pre;
        let before = &y[..n_pre];
        let mean = before.iter().sum::<f64>() / n_pre as f64;
        let noise_var = before.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n_pre as f64;
        let dev: Vec<f64> = picks[1..].iter().map(|&k| y[k - pre] - mean).collect();
        let size = dev.iter().map(|d| d * d).sum::<f64>().max(1e-18);
        Self {
            dev,
            size,
            noise_var,
        }
    }
}

/// The trace's Phase 1 and the frozen-voltage response it is compared with.
struct Fit<'a> {
    c: &'a TestConditions,
    set: &'a Setting,
    /// Sample instants: the last before the jump, then those of Phase 1 read.
    t: Vec<f64>,
    t0: f64,
    p: Signal,
    i: Signal,
}

impl Fit<'_> {
    /// The predicted deviations `(ΔP_poi, Δ|i2|)` at the Phase-1 samples behind `x` after
    /// a jump of `dtheta`; `None` without a steady state there.
    fn predicted(&self, dtheta: f64, x: f64) -> Option<(Vec<f64>, Vec<f64>)> {
        let mut c = self.c.clone();
        c.dtheta_rad = dtheta;
        c.source_x_pu = x;
        let plant = Plant::new(&c.behind_source().unwrap_or(c)).ok()?;
        let ideal = IdealResponse::new(&plant);
        let s = &plant.steady;
        let (p0, i0) = (plant.p_poi_pu(s.vc_pu, s.i2_pu, s.vg_pu), s.i2_pu.norm());
        let after = |f: &dyn Fn(f64) -> f64, v0: f64| -> Vec<f64> {
            std::iter::once(v0)
                .chain(self.t[1..].iter().map(|&t| f(t - self.t0)))
                .collect()
        };
        let mut p = after(&|dt| ideal.powers_at(dt).p_poi_pu, p0);
        if let Some(ms) = self.set.filter_ms {
            low_pass(&self.t, &mut p, ms * 1e-3);
        }
        low_pass(&self.t, &mut p, READ_FILTER_S);
        let mut i = after(&|dt| ideal.i2_mag_at(dt), i0);
        if let Some(ms) = self.set.current_filter_ms {
            low_pass(&self.t, &mut i, ms * 1e-3);
        }
        low_pass(&self.t, &mut i, READ_FILTER_S);
        Some((
            p[1..].iter().map(|v| v - p0).collect(),
            i[1..].iter().map(|v| v - i0).collect(),
        ))
    }

    /// The two signals' normalised misfits (∞ without a steady state).
    fn misfits(&self, dtheta: f64, x: f64) -> (f64, f64) {
        self.predicted(dtheta, x)
            .map_or((f64::INFINITY, f64::INFINITY), |(p, i)| {
                let sq = |s: &Signal, m: &[f64]| {
                    s.dev
                        .iter()
                        .zip(m)
                        .map(|(d, q)| (d - q).powi(2))
                        .sum::<f64>()
                        / s.size
                };
                (sq(&self.p, &p), sq(&self.i, &i))
            })
    }

    fn cost(&self, dtheta: f64, x: f64) -> f64 {
        let (a, b) = self.misfits(dtheta, x);
        a + b
    }

    /// The best `Xs` for `dtheta`: a scan over `[0, x_max]`, then golden section on the
    /// cells either side of the best point. Returns `(cost, x)`.
    fn best_x(&self, dtheta: f64) -> (f64, f64) {
        let x_max = self.set.x_max_pu;
        let h = x_max / (SCAN.1 - 1) as f64;
        let (x, _) = (0..SCAN.1)
            .map(|j| (j as f64 * h, self.cost(dtheta, j as f64 * h)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0.0, f64::INFINITY));
        let x = golden((x - h).max(0.0), (x + h).min(x_max), 1e-4, |x| {
            self.cost(dtheta, x)
        });
        (self.cost(dtheta, x), x)
    }

    /// Two standard deviations of the fitted Δθ (rad): `A⁻¹ Jᵀ C J A⁻¹` with `A = JᵀJ`, J
    /// the normalised residuals' Jacobian (central differences, one-sided at `Xs = 0`) and
    /// C the noise covariance (see the module's doc).
    fn uncertainty(&self, dtheta: f64, x: f64, residuals: (&[f64], &[f64])) -> f64 {
        let (hd, hx) = (1e-3, 1e-3);
        let (xl, xh) = ((x - hx).max(0.0), x + hx);
        let (Some(d1), Some(d0), Some(x1), Some(x0)) = (
            self.predicted(dtheta + hd, x),
            self.predicted(dtheta - hd, x),
            self.predicted(dtheta, xh),
            self.predicted(dtheta, xl),
        ) else {
            return f64::INFINITY;
        };
        let column = |a: &(Vec<f64>, Vec<f64>), b: &(Vec<f64>, Vec<f64>), span: f64| {
            let p =
                a.0.iter()
                    .zip(&b.0)
                    .map(|(u, v)| (u - v) / span / self.p.size.sqrt());
            let i =
                a.1.iter()
                    .zip(&b.1)
                    .map(|(u, v)| (u - v) / span / self.i.size.sqrt());
            p.chain(i).collect::<Vec<f64>>()
        };
        let (jd, jx) = (column(&d1, &d0, 2.0 * hd), column(&x1, &x0, xh - xl));
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
        let (a11, a12, a22) = (dot(&jd, &jd), dot(&jd, &jx), dot(&jx, &jx));
        let det = a11 * a22 - a12 * a12;
        if det.is_nan() || det <= 0.0 {
            return f64::INFINITY;
        }
        // Δθ's row of A⁻¹Jᵀ, per signal.
        let g: Vec<f64> = jd
            .iter()
            .zip(&jx)
            .map(|(d, x)| (a22 * d - a12 * x) / det)
            .collect();
        let n = self.p.dev.len();
        let t = &self.t[1..];
        let variance = |s: &Signal, r: &[f64], g: &[f64]| {
            let v = s.noise_var
                + r.iter().map(|e| e * e).sum::<f64>() / n.saturating_sub(2).max(1) as f64;
            let mut sum = 0.0;
            for (k, gk) in g.iter().enumerate() {
                for (l, gl) in g.iter().enumerate() {
                    sum += gk * gl * (-(t[k] - t[l]).abs() / READ_FILTER_S).exp();
                }
            }
            v / s.size * sum
        };
        let var = variance(&self.p, residuals.0, &g[..n]) + variance(&self.i, residuals.1, &g[n..]);
        2.0 * var.sqrt()
    }
}

/// Golden-section minimum of `f` on `[a, b]` to `tol`.
pub(super) fn golden(mut a: f64, mut b: f64, tol: f64, f: impl Fn(f64) -> f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut u, mut v) = (b - g * (b - a), a + g * (b - a));
    let (mut fu, mut fv) = (f(u), f(v));
    while b - a > tol {
        if fu <= fv {
            (b, v, fv) = (v, u, fu);
            u = b - g * (b - a);
            fu = f(u);
        } else {
            (a, u, fu) = (u, v, fv);
            v = a + g * (b - a);
            fv = f(v);
        }
    }
    0.5 * (a + b)
}

/// Reads Δθ and `Xs` from Phase 1 of P_poi and |i2| (see the module's doc). Phase 1 ends
/// where the trace's |i2| reaches I_th, or earlier where the terminal-stiff frozen current
/// under Δθ does (at most 1 ms and a quarter cycle). Δθ is first the declared one (where that
/// leaves too few samples, a declared jump larger than the trace's ending Phase 1 early, the
/// trace's own Phase 1 is read instead); the reading is then made again over the window of
/// the angle read, when that holds other samples and enough, so the window a wrong
/// declaration sets neither hides the reading nor widens its uncertainty.
pub(crate) fn read(
    c: &TestConditions,
    m: &Measured,
    t0: f64,
    set: &Setting,
) -> Result<Phase1Angle, Unread> {
    let i2 = m.i2_pu.as_deref().ok_or(Unread::NoCurrent)?;
    let t = &m.time_s;
    let first = idx_at(t, t0);
    let reached = (first..t.len()).find(|&k| i2[k] >= set.i_th_pu);
    let traced_s = reached.map_or(f64::INFINITY, |k| t[k] - t0);
    let need = set.min_samples.max(MIN_SAMPLES);
    let count = |w: f64| idx_at(t, t0 + w + 1e-12).saturating_sub(first);
    let stiff_s = |dtheta_rad: f64| -> Result<f64, Unread> {
        let c = TestConditions {
            dtheta_rad,
            ..c.clone()
        };
        let plant = Plant::new(&c).map_err(|_| Unread::NoFit)?;
        Ok(phase1_end_s(&plant, set.i_th_pu).min(traced_s))
    };
    let declared_s = stiff_s(c.dtheta_rad)?;
    let first_s = if count(declared_s) >= need {
        declared_s
    } else {
        let own_s = phase1_end_from(None, c.f_nom_hz).min(traced_s);
        if count(own_s) < need {
            return Err(Unread::TooFew(count(declared_s)));
        }
        own_s
    };
    let first_read = read_over(c, m, t0, set, first_s)?;
    // Reread over the window of the angle read, where that holds other samples and enough.
    let window_s = stiff_s(first_read.dtheta_rad)?;
    let n = count(window_s);
    if n == count(first_s) || n < need {
        if first_s != declared_s && n < need {
            return Err(Unread::TooFew(n));
        }
        return Ok(first_read);
    }
    read_over(c, m, t0, set, window_s)
}

/// [`read`] over `[t0, t0 + window_s]`.
fn read_over(
    c: &TestConditions,
    m: &Measured,
    t0: f64,
    set: &Setting,
    window_s: f64,
) -> Result<Phase1Angle, Unread> {
    let i2 = m.i2_pu.as_deref().ok_or(Unread::NoCurrent)?;
    let t = &m.time_s;
    let first = idx_at(t, t0);
    let last = idx_at(t, t0 + window_s + 1e-12);
    let count = last.saturating_sub(first);
    let pre = idx_at(t, t0 - set.pre_window_s);
    if first < pre + 2 {
        return Err(Unread::NoFit);
    }
    let stride = count.div_ceil(MAX_SAMPLES);
    let picks: Vec<usize> = std::iter::once(first - 1)
        .chain((first..last).step_by(stride))
        .collect();
    let fit = Fit {
        c,
        set,
        t: picks.iter().map(|&k| t[k]).collect(),
        t0,
        p: Signal::new(t, &m.p_poi_pu, pre, &picks, last - 1),
        i: Signal::new(t, i2, pre, &picks, last - 1),
    };
    let sign = c.dtheta_rad.signum();
    let size = c.dtheta_rad.abs();
    let (lo, hi) = (0.25 * size, (4.0 * size).min(179f64.to_radians()));
    let h = (hi - lo) / (SCAN.0 - 1) as f64;
    let (d, _) = (0..SCAN.0)
        .map(|j| {
            let d = lo + j as f64 * h;
            (d, fit.best_x(sign * d).0)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or(Unread::NoFit)?;
    let d = golden((d - h).max(lo), (d + h).min(hi), 1e-5, |d| {
        fit.best_x(sign * d).0
    });
    let (cost, x) = fit.best_x(sign * d);
    if !cost.is_finite() {
        return Err(Unread::NoFit);
    }
    let dtheta = sign * d;
    let (pp, ip) = fit.predicted(dtheta, x).ok_or(Unread::NoFit)?;
    let res =
        |s: &Signal, q: &[f64]| -> Vec<f64> { s.dev.iter().zip(q).map(|(a, b)| a - b).collect() };
    let (rp, ri) = (res(&fit.p, &pp), res(&fit.i, &ip));
    let (mp, mi) = fit.misfits(dtheta, x);
    Ok(Phase1Angle {
        dtheta_rad: dtheta,
        x_pu: x,
        uncertainty_rad: fit.uncertainty(dtheta, x, (&rp, &ri)),
        misfit: mp.max(mi),
        at_edge: d - lo < 1e-4 || hi - d < 1e-4,
        window_s,
        samples: picks.len() - 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::series::low_pass;

    /// The frozen-voltage response behind `xs` after a jump of `deg` (closed form, the test
    /// conditions otherwise), P_poi through the 1 ms filter, |i2| raw, sampled every `dt_s`,
    /// jump at 0.1 s; `noise` adds a deterministic pseudo-random ±noise (pu) to both.
    fn frozen(deg: f64, xs: f64, dt_s: f64, noise: f64) -> Measured {
        let mut c = TestConditions::new().with_dtheta_deg(deg);
        c.source_x_pu = xs;
        let plant = Plant::new(&c.behind_source().unwrap_or(c)).unwrap();
        let ideal = IdealResponse::new(&plant);
        let s = &plant.steady;
        let (p0, i0) = (plant.p_poi_pu(s.vc_pu, s.i2_pu, s.vg_pu), s.i2_pu.norm());
        let n = (0.2 / dt_s) as usize;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt_s).collect();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut jitter = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            noise * ((seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0)
        };
        let at = |x: f64, v0: f64, f: &dyn Fn(f64) -> f64| if x < 0.1 { v0 } else { f(x - 0.1) };
        let mut p: Vec<f64> = t
            .iter()
            .map(|&x| at(x, p0, &|d| ideal.powers_at(d).p_poi_pu))
            .collect();
        low_pass(&t, &mut p, 1e-3);
        p.iter_mut().for_each(|v| *v += jitter());
        let i: Vec<f64> = t
            .iter()
            .map(|&x| at(x, i0, &|d| ideal.i2_mag_at(d)) + jitter())
            .collect();
        Measured::of_power(t, p, Some(i), 0.1)
    }

    fn setting() -> Setting {
        Setting {
            i_th_pu: 1.2,
            filter_ms: Some(1.0),
            current_filter_ms: None,
            pre_window_s: 0.1,
            min_samples: 3,
            x_max_pu: 0.4,
        }
    }

    fn declared(deg: f64) -> TestConditions {
        TestConditions::new().with_dtheta_deg(deg)
    }

    #[test]
    fn a_jump_behind_a_reactance_is_read_back_whatever_the_declared_size() {
        // Declared −25° on traces of −25° behind 0.1 pu, of −35° at the terminal and of −18°
        // behind 0.25 pu: the first and the last dip alike on P_poi through the filter.
        for (deg, xs, decl) in [
            (-25.0, 0.1, -25.0),
            (-35.0, 0.0, -25.0),
            (-18.0, 0.25, -25.0),
        ] {
            let m = frozen(deg, xs, 20e-6, 0.0);
            let r = read(&declared(decl), &m, 0.1, &setting()).unwrap();
            assert!(
                (r.dtheta_rad.to_degrees() - deg).abs() < 0.02,
                "{deg}°: {r:?}"
            );
            assert!((r.x_pu - xs).abs() < 2e-3, "{xs}: {r:?}");
            assert!(
                r.uncertainty_rad.to_degrees() < 0.1 && r.misfit < 1e-4,
                "{r:?}"
            );
            assert!(!r.at_edge);
        }
    }

    /// Declared −60° on a −25° trace every 50 µs: the declared jump's Phase 1 (its frozen
    /// current reaches I_th within about 0.3 ms) holds too few samples; the trace's own
    /// Phase 1 is read instead and reread over the window of the angle found, which is the
    /// window a right declaration reads over (within a microsecond: the angles differ by
    /// 0.001°), with the same result.
    #[test]
    fn a_declared_jump_too_large_does_not_shorten_the_reading_away() {
        let m = frozen(-25.0, 0.1, 50e-6, 0.0);
        let right = read(&declared(-25.0), &m, 0.1, &setting()).unwrap();
        let stiff = Plant::new(&declared(-60.0)).unwrap();
        let short = phase1_end_s(&stiff, 1.2);
        assert!(short < MIN_SAMPLES as f64 * 50e-6, "{short}");
        let wrong = read(&declared(-60.0), &m, 0.1, &setting()).unwrap();
        assert!(
            (wrong.window_s - right.window_s).abs() < 1e-6,
            "{wrong:?} {right:?}"
        );
        assert!(
            (wrong.dtheta_rad - right.dtheta_rad).abs().to_degrees() < 0.01
                && (right.dtheta_rad.to_degrees() + 25.0).abs() < 0.05,
            "{wrong:?} {right:?}"
        );
    }

    #[test]
    fn noise_widens_the_uncertainty_and_a_far_jump_lands_on_the_edge() {
        let clean = read(
            &declared(-25.0),
            &frozen(-25.0, 0.1, 20e-6, 0.0),
            0.1,
            &setting(),
        );
        let noisy = read(
            &declared(-25.0),
            &frozen(-25.0, 0.1, 20e-6, 0.02),
            0.1,
            &setting(),
        );
        let (clean, noisy) = (clean.unwrap(), noisy.unwrap());
        assert!(
            noisy.uncertainty_rad > 20.0 * clean.uncertainty_rad,
            "{clean:?} {noisy:?}"
        );
        // Declared −5° on a −25° trace: the best fit in [−1.25°, −20°] is at its end.
        let r = read(
            &declared(-5.0),
            &frozen(-25.0, 0.1, 20e-6, 0.0),
            0.1,
            &setting(),
        );
        assert!(r.unwrap().at_edge);
    }

    #[test]
    fn unreadable_without_current_or_samples() {
        let mut m = frozen(-25.0, 0.1, 20e-6, 0.0);
        m.i2_pu = None;
        assert_eq!(
            read(&declared(-25.0), &m, 0.1, &setting()),
            Err(Unread::NoCurrent)
        );
        let coarse = frozen(-25.0, 0.1, 5e-4, 0.0);
        assert_eq!(
            read(&declared(-25.0), &coarse, 0.1, &setting()),
            Err(Unread::TooFew(2))
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// Any jump of 5–60° either way behind 0–0.3 pu, sampled every 5–100 µs, declared
        /// up to 30 % off: read back to 0.05° (the fit's tolerance, not the model's).
        #[test]
        fn any_frozen_response_is_read_back(
            deg in 5.0f64..60.0,
            negative in proptest::bool::ANY,
            xs in 0.0f64..0.3,
            dt in 5e-6f64..1e-4,
            off in 0.7f64..1.3,
        ) {
            let deg = if negative { -deg } else { deg };
            let m = frozen(deg, xs, dt, 0.0);
            match read(&declared(deg * off), &m, 0.1, &setting()) {
                Ok(r) => proptest::prop_assert!(
                    (r.dtheta_rad.to_degrees() - deg).abs() < 0.05,
                    "{:?}", r
                ),
                Err(e) => proptest::prop_assert!(matches!(e, Unread::TooFew(_)), "{:?}", e),
            }
        }
    }
}
