//! The phase jump as the POI voltage shows it: the angle of the voltage space vector
//! `(2/3)(va + a·vb + a²·vc)`, demodulated at the nominal frequency, before the jump and at
//! the end of the trace.
//!
//! The infinite bus steps by Δθ and stays at f_nom. Once the unit has re-synchronised and is
//! back at its pre-jump operating point, the whole network's phasor diagram is the pre-jump
//! one turned by Δθ, so the settled shift of the POI voltage's angle measures Δθ whatever the
//! impedances and the controller. Proposition 1's size does not: it depends on where the
//! unit's voltage is stiff (at its terminal, or behind a source reactance). This module
//! measures the shift. It does not judge it (the `jump_angle` cross-check does), and it does
//! not see the jump's timing (`jump_time` does).
//!
//! Sign: the angle is measured counter-clockwise, positive sequence, so a negative jump (the
//! bus lags after it) gives a negative shift. A set mapped in the order a, c, b turns the
//! other way; it is then unreadable, never a wrong angle.

use std::f64::consts::PI;

/// Longest demodulation window (s): whole cycles of f_nom up to this span.
const WINDOW_S: f64 = 0.1;

/// The settled angle shift of the POI voltage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AngleShift {
    /// The shift: `raw_rad − correction_rad`, wrapped to (−π, π] (rad).
    pub dtheta_rad: f64,
    /// Angle at the end window's centre − angle at the pre-jump window's centre (rad).
    pub raw_rad: f64,
    /// The turn the bus's own frequency offset (the pre-jump slope) makes between the two
    /// centres (rad). A timebase 100 ppm off turns a 60 Hz set by 2° per second.
    pub correction_rad: f64,
    /// The bus's frequency offset from f_nom (Hz), read before the jump.
    pub offset_hz: f64,
    /// That correction's uncertainty (rad): the spread of the pre-jump slope between the
    /// window's first and second halves of thirds, times the time between the centres.
    /// Large when the pre-jump window is disturbed (noise, interharmonics, a step).
    pub uncertainty_rad: f64,
    /// How far the voltage turns against the bus across the end window (rad, signed: the end
    /// window's slope less the pre-jump one, over the window): 0 once the unit has settled.
    pub drift_rad: f64,
    /// Length of each window (s).
    pub window_s: f64,
}

/// Why the shift cannot be read.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Unreadable {
    /// Fewer than three whole cycles before the jump or after it.
    TooShort,
    /// In a window the voltage is not a positive-sequence set at f_nom (another frequency,
    /// the phases in the order a, c, b): its demodulated mean is below 90 % of its mean
    /// magnitude. `before_jump`: in the pre-jump window, where the bus is steady, so the
    /// declaration (f_nom, or the phases' mapping) is wrong; at the end, the unit may still
    /// be slipping.
    NotAtFnom { before_jump: bool },
    /// No voltage in a window (a zero channel).
    NoVoltage,
}

/// The demodulated vector `z = (α + jβ)·e^{−jωt}` and `|v|` at sample `k`.
fn demodulated(t: &[f64], ab: &[Vec<f64>; 2], omega: f64, k: usize) -> [f64; 3] {
    let (c, s) = ((omega * t[k]).cos(), (omega * t[k]).sin());
    let (x, y) = (ab[0][k], ab[1][k]);
    // (x + jy)(c − js)
    [x * c + y * s, y * c - x * s, x.hypot(y)]
}

/// `∫ z dt` over `[a, b]` as (re, im), and `∫ |v| dt`: trapezoids between the samples, the
/// ends interpolated linearly at `a` and `b` (clipped to the trace). For a positive-sequence
/// set at f_nom the first points along the set's angle and is as long as the second. Exact
/// edges keep a window's centre where it is put: summing from sample to sample moved it by
/// up to half a step, and a slope read over 60 ms was then off by 1e-3 of itself.
fn phasor(t: &[f64], ab: &[Vec<f64>; 2], omega: f64, a: f64, b: f64) -> ((f64, f64), f64) {
    let (lo, hi) = (
        t.partition_point(|&x| x < a),
        t.partition_point(|&x| x <= b),
    );
    if hi <= lo {
        return ((0.0, 0.0), 0.0);
    }
    let at = |k: usize| demodulated(t, ab, omega, k);
    // The value at `edge`, interpolated between samples `k − 1` and `k` (or sample `k`).
    let edge = |k: usize, x: f64| -> (f64, [f64; 3]) {
        match k.checked_sub(1).filter(|_| k < t.len()) {
            Some(j) => {
                let (zj, zk) = (at(j), at(k));
                let u = (x - t[j]) / (t[k] - t[j]);
                (x, [0, 1, 2].map(|i| zj[i] + u * (zk[i] - zj[i])))
            }
            None => (t[k.min(t.len() - 1)], at(k.min(t.len() - 1))),
        }
    };
    let points = std::iter::once(edge(lo, a))
        .chain((lo..hi).map(|k| (t[k], at(k))))
        .chain(std::iter::once(edge(hi, b)));
    let mut sum = [0.0; 3];
    let mut prev: Option<(f64, [f64; 3])> = None;
    for (x, z) in points {
        if let Some((px, pz)) = prev {
            let dt = (x - px).max(0.0);
            (0..3).for_each(|i| sum[i] += 0.5 * (pz[i] + z[i]) * dt);
        }
        prev = Some((x, z));
    }
    ((sum[0], sum[1]), sum[2])
}

fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

/// A window's reading: the angle at its centre, its slope (rad/s) and the slope's spread
/// (rad/s), from the phasors of its first, middle and last thirds (whole cycles each): the
/// slope is the mean of the two turns between them, the spread their difference.
struct Reading {
    angle: f64,
    slope: f64,
    spread: f64,
    /// Distance between the first and last thirds' centres (s).
    span: f64,
}

/// The reading of the whole cycles `[a, a + n·T]` (`n ≥ 3`).
fn read_window(
    t: &[f64],
    ab: &[Vec<f64>; 2],
    f_hz: f64,
    a: f64,
    cycles: usize,
) -> Result<Reading, Unreadable> {
    let omega = 2.0 * PI * f_hz;
    let cyc = 1.0 / f_hz;
    let b = a + cycles as f64 * cyc;
    let third = (cycles / 3) as f64 * cyc;
    let read = |from: f64, to: f64| {
        let (p, m) = phasor(t, ab, omega, from, to);
        if m <= 0.0 || m.is_nan() {
            Err(Unreadable::NoVoltage)
        } else if p.0.hypot(p.1) > 0.9 * m {
            Ok(p.1.atan2(p.0))
        } else {
            Err(Unreadable::NotAtFnom { before_jump: false })
        }
    };
    let mid = 0.5 * (a + b);
    let angle = read(a, b)?;
    let (first, middle, last) = (
        read(a, a + third)?,
        read(mid - 0.5 * third, mid + 0.5 * third)?,
        read(b - third, b)?,
    );
    let d = mid - (a + 0.5 * third);
    let (s1, s2) = (wrap(middle - first) / d, wrap(last - middle) / d);
    Ok(Reading {
        angle,
        slope: 0.5 * (s1 + s2),
        spread: (s2 - s1).abs(),
        span: 2.0 * d,
    })
}

/// The shift of the POI voltage's angle from the whole cycles of f_nom just before `t0_s` to
/// the same number at the end of the trace (at most [`WINDOW_S`], at least three cycles, and
/// no more than fit into half the trace after the jump). The pre-jump slope is the bus's
/// frequency offset (a timebase or f_nom slightly off): its turn between the windows'
/// centres is taken out, with its spread over that time as the correction's uncertainty.
pub(crate) fn settled_shift(
    time_s: &[f64],
    v_alpha_beta: &[Vec<f64>; 2],
    t0_s: f64,
    guard_s: f64,
    f_nom_hz: f64,
) -> Result<AngleShift, Unreadable> {
    let (Some(&start), Some(&end)) = (time_s.first(), time_s.last()) else {
        return Err(Unreadable::TooShort);
    };
    // The pre-jump window ends on the last sample before `t0 − guard`: no sample of a jump
    // declared up to `guard` late enters it.
    let before_jump = time_s.partition_point(|&x| x < t0_s - guard_s.max(0.0));
    let Some(&pre_end) = time_s[..before_jump].last() else {
        return Err(Unreadable::TooShort);
    };
    let cyc = 1.0 / f_nom_hz;
    let fits = |span: f64| ((span.min(WINDOW_S) + 1e-9 * cyc) / cyc).floor() as usize;
    let cycles = fits(pre_end - start).min(fits(0.5 * (end - t0_s)));
    if cycles < 3 {
        return Err(Unreadable::TooShort);
    }
    let w = cycles as f64 * cyc;
    let pre =
        read_window(time_s, v_alpha_beta, f_nom_hz, pre_end - w, cycles).map_err(|e| match e {
            Unreadable::NotAtFnom { .. } => Unreadable::NotAtFnom { before_jump: true },
            other => other,
        })?;
    let post = read_window(time_s, v_alpha_beta, f_nom_hz, end - w, cycles)?;
    let gap = end - pre_end;
    let raw = post.angle - pre.angle;
    Ok(AngleShift {
        dtheta_rad: wrap(raw - pre.slope * gap),
        raw_rad: wrap(raw),
        correction_rad: pre.slope * gap,
        offset_hz: pre.slope / (2.0 * PI),
        uncertainty_rad: pre.spread * gap,
        drift_rad: (post.slope - pre.slope) * post.span,
        window_s: w,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A balanced set at `f` with angle `phi(t)` (rad) and amplitude 1, as α and β.
    fn set(t: &[f64], f: f64, phi: impl Fn(f64) -> f64) -> [Vec<f64>; 2] {
        let w = 2.0 * PI * f;
        let va: Vec<f64> = t.iter().map(|&x| (w * x + phi(x)).cos()).collect();
        let vb: Vec<f64> = t
            .iter()
            .map(|&x| (w * x + phi(x) - 2.0 * PI / 3.0).cos())
            .collect();
        let vc: Vec<f64> = t
            .iter()
            .map(|&x| (w * x + phi(x) + 2.0 * PI / 3.0).cos())
            .collect();
        let n = t.len();
        [
            (0..n)
                .map(|k| (2.0 / 3.0) * (va[k] - 0.5 * (vb[k] + vc[k])))
                .collect(),
            (0..n).map(|k| (vb[k] - vc[k]) / 3f64.sqrt()).collect(),
        ]
    }

    fn grid(end: f64, dt: f64) -> Vec<f64> {
        (0..=(end / dt).round() as usize)
            .map(|k| k as f64 * dt)
            .collect()
    }

    #[test]
    fn a_step_of_the_angle_is_read_back_exactly_with_its_sign() {
        let t = grid(1.0, 5e-5);
        for deg in [-60.0f64, -25.0, -10.0, 10.0, 25.0, 170.0] {
            let d = deg.to_radians();
            let ab = set(&t, 60.0, |x| if x >= 0.3 { 0.4 + d } else { 0.4 });
            let s = settled_shift(&t, &ab, 0.3, 0.0, 60.0).unwrap();
            assert!((s.dtheta_rad - d).abs() < 1e-9, "{deg}: {s:?}");
            assert!(
                s.drift_rad.abs() < 1e-9 && s.uncertainty_rad < 1e-9 && s.offset_hz.abs() < 1e-9,
                "{deg}: {s:?}"
            );
            assert!((s.window_s - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn a_transient_that_has_died_out_does_not_move_the_reading() {
        // The angle swings after the jump and settles at Δθ (a damped re-synchronisation),
        // on a 50 Hz set sampled unevenly.
        let mut t = grid(1.5, 1e-4);
        for (k, x) in t.iter_mut().enumerate() {
            *x += 3e-5 * ((k * 7919) % 13) as f64 / 13.0;
        }
        let d = (-25.0f64).to_radians();
        let phi = |x: f64| {
            if x < 0.2 {
                0.0
            } else {
                d * (1.0 - (-(x - 0.2) / 0.05).exp() * (30.0 * (x - 0.2)).cos())
            }
        };
        let s = settled_shift(&t, &set(&t, 50.0, phi), 0.2, 0.0, 50.0).unwrap();
        assert!((s.dtheta_rad - d).abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn a_wrong_frequency_or_phase_order_is_unreadable_and_a_slow_turn_is_drift() {
        let t = grid(1.0, 5e-5);
        // 50 Hz read as 60 Hz: the phasor turns a full cycle every 0.1 s.
        let read = settled_shift(&t, &set(&t, 50.0, |_| 0.0), 0.3, 0.0, 60.0);
        assert_eq!(read, Err(Unreadable::NotAtFnom { before_jump: true }));
        // a, c, b: a negative-sequence set turns at −2ω against the demodulation.
        let mut ab = set(&t, 60.0, |_| 0.0);
        ab[1].iter_mut().for_each(|y| *y = -*y);
        assert_eq!(
            settled_shift(&t, &ab, 0.3, 0.0, 60.0),
            Err(Unreadable::NotAtFnom { before_jump: true })
        );
        // Slipping 5 Hz at the end: the end window cannot be read, and that is the unit's doing.
        let slipping = set(&t, 60.0, |x| {
            if x < 0.3 {
                0.0
            } else {
                2.0 * PI * 5.0 * (x - 0.3)
            }
        });
        assert_eq!(
            settled_shift(&t, &slipping, 0.3, 0.0, 60.0),
            Err(Unreadable::NotAtFnom { before_jump: false })
        );
        // Still slipping at 0.1 Hz against the bus at the end: 36°/s over the 66.7 ms between
        // the end window's first and last thirds (2 cycles each) is 2.4°.
        let ab = set(&t, 60.0, |x| {
            if x < 0.3 {
                0.0
            } else {
                2.0 * PI * 0.1 * (x - 0.3)
            }
        });
        let s = settled_shift(&t, &ab, 0.3, 0.0, 60.0).unwrap();
        assert!((s.drift_rad.to_degrees() - 2.4).abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn a_jump_declared_late_within_the_guard_stays_out_of_the_pre_window() {
        // The step at 0.3 s, declared at 0.3005 s: with a 1 ms guard the pre-jump window ends
        // before the step and the shift is exact; without one, the samples after the step
        // bend the pre-jump slope and its spread shows it (several degrees over the gap).
        let t = grid(1.0, 5e-5);
        let d = (-25.0f64).to_radians();
        let ab = set(&t, 60.0, |x| if x >= 0.3 { d } else { 0.0 });
        let s = settled_shift(&t, &ab, 0.3005, 1e-3, 60.0).unwrap();
        assert!(
            (s.dtheta_rad - d).abs() < 1e-9 && s.uncertainty_rad < 1e-9,
            "{s:?}"
        );
        let s = settled_shift(&t, &ab, 0.3005, 0.0, 60.0).unwrap();
        assert!(s.uncertainty_rad.to_degrees() > 2.0, "{s:?}");
    }

    #[test]
    fn a_bus_off_f_nom_is_taken_out_of_the_shift() {
        // A timebase 300 ppm slow (the bus at 59.982 Hz in trace time) over a 2 s trace: the
        // uncorrected shift was off by 0.018 Hz·360°·1.7 s = 11° (the windows' centres).
        let t = grid(2.0, 5e-5);
        let d = (-25.0f64).to_radians();
        let f = 60.0 * (1.0 - 3e-4);
        let ab = set(&t, f, |x| if x >= 0.3 { d } else { 0.0 });
        let s = settled_shift(&t, &ab, 0.3, 0.0, 60.0).unwrap();
        assert!((s.dtheta_rad - d).abs() < 1e-6, "{s:?}");
        assert!((s.offset_hz + 60.0 * 3e-4).abs() < 1e-6, "{s:?}");
        assert!(
            s.uncertainty_rad < 1e-9 && s.drift_rad.abs() < 1e-9,
            "{s:?}"
        );
    }

    #[test]
    fn too_little_trace_or_no_voltage_is_unreadable() {
        let t = grid(0.05, 5e-5);
        let ab = set(&t, 60.0, |_| 0.0);
        assert_eq!(
            settled_shift(&t, &ab, 0.01, 0.0, 60.0),
            Err(Unreadable::TooShort)
        );
        let t = grid(1.0, 5e-5);
        let zero = [vec![0.0; t.len()], vec![0.0; t.len()]];
        assert_eq!(
            settled_shift(&t, &zero, 0.3, 0.0, 60.0),
            Err(Unreadable::NoVoltage)
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Any step, any starting angle and amplitude, a bus up to 0.05 Hz off f_nom, 50 or
        /// 60 Hz, jittered sampling: the shift comes back to 1e-6 rad, the offset to 1e-6 Hz.
        #[test]
        fn any_step_on_any_set_is_read_back(
            deg in -175.0f64..175.0,
            phi0 in -3.1f64..3.1,
            amp in 0.01f64..100.0,
            off_hz in -0.05f64..0.05,
            fifty in proptest::bool::ANY,
            jitter in 0.0f64..0.9,
        ) {
            let f = if fifty { 50.0 } else { 60.0 };
            let dt = 1e-4;
            let mut t = grid(1.2, dt);
            for (k, x) in t.iter_mut().enumerate().skip(1) {
                *x += jitter * dt * (((k * 7919) % 101) as f64 / 101.0 - 0.5);
            }
            let d = deg.to_radians();
            let w_off = 2.0 * PI * off_hz;
            let mut ab = set(&t, f, |x| phi0 + w_off * x + if x >= 0.4 { d } else { 0.0 });
            ab.iter_mut().for_each(|c| c.iter_mut().for_each(|v| *v *= amp));
            let s = settled_shift(&t, &ab, 0.4, 0.0, f).unwrap();
            proptest::prop_assert!((s.dtheta_rad - d).abs() < 1e-6, "{:?}", s);
            proptest::prop_assert!((s.offset_hz - off_hz).abs() < 1e-6, "{:?}", s);
        }
    }
}
