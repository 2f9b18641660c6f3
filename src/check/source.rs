//! The inverter's effective source reactance, inferred from Phase 1 when the conditions
//! declare none.
//!
//! Over the first millisecond a voltage-source inverter follows the frozen-voltage response
//! (Proposition 1, then Phase 1), but *where* its voltage is frozen is the unit's own: at
//! its terminal (the paper's model, `source_x_pu = 0`), or behind a virtual or physical
//! coupling reactance `Xs` (the REGFM models' `Xe`). Read through a 1 ms filter, the VSM
//! stiff behind 0.1 pu dips about twice as much at −25° as the terminal-stiff prediction,
//! and the longer geometric dip behind it spills into the Phase-2 window, where it reads as
//! a dip the unit does not have. A wrong |Δθ| changes the same excursion, so on P_poi alone
//! the two cannot be told apart. This module finds the `Xs` in `[0, source_x_max_pu]` whose
//! frozen-voltage response fits the trace's Phase 1 best. `check` uses it only when
//! `jump_angle` has confirmed the declared Δθ: from the settled shift of the POI voltage's
//! angle, or, without it, from Phase 1 of P_poi and |i2| read together (`super::phase1`:
//! the current tells the two apart). Otherwise the fit is named in the failed
//! `initial_excursion` as the other possible explanation, with the fix. It fits nothing when a reactance is declared, when the
//! terminal-stiff prediction already explains the trace, or when no reactance in range does
//! (a trace of the other sign, a |Δθ| far off).

use super::consistency::{
    follows, jump_angle_in_phase1, mean_over, size_allowance, AngleFrom, Consistency, CrossOutcome,
    SourceFit,
};
use super::phase1;
use crate::conditions::TestConditions;
use crate::geometric::{paired, phase1_end_s, predicted_deviation, scale_on};
use crate::mapping::Measured;
use crate::plant::Plant;
use crate::rules::ConsistencyTolerances;

/// How the trace is read and judged, as `initial_excursion` reads it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Read {
    /// I_th (pu): Phase 1 ends where the frozen current reaches it.
    pub(super) i_th_pu: f64,
    /// The trace's filter (ms).
    pub(super) filter_ms: Option<f64>,
    /// P_pre over the pack's pre-window (pu).
    pub(super) p_pre_pu: f64,
    /// The noise (pu).
    pub(super) noise_pu: f64,
    /// `initial_excursion_rel`.
    pub(super) rel: f64,
    /// Samples Phase 1 must hold (`geometric_samples`).
    pub(super) min_samples: usize,
    /// `source_x_max_pu`.
    pub(super) x_max_pu: f64,
}

/// Grid over `[0, x_max]` on which the misfit is scanned before it is refined.
const SCAN_STEPS: usize = 40;

/// The frozen-voltage deviation behind source reactance `x` over `[t0, t0 + window_s]` (or,
/// with `window_s` `None`, over that plant's own Phase 1), paired with the trace's; `None`
/// when the conditions have no steady state behind `x` (e.g. P and Q referenced at the
/// terminal, with too large a reactance to carry them).
fn pairs_behind(
    c: &TestConditions,
    x: f64,
    m: &Measured,
    t0: f64,
    read: &Read,
    window_s: Option<f64>,
) -> Option<Vec<(f64, f64)>> {
    let mut cx = c.clone();
    cx.source_x_pu = x;
    let plant = Plant::new(&cx.behind_source().unwrap_or(cx)).ok()?;
    let w = window_s.unwrap_or_else(|| phase1_end_s(&plant, read.i_th_pu));
    let predicted = predicted_deviation(&plant, &m.time_s, t0, w, read.filter_ms);
    Some(paired(
        &m.time_s,
        &m.p_poi_pu,
        read.p_pre_pu,
        t0,
        &predicted,
    ))
}

/// `initial_excursion`'s verdict on these pairs: evaluated (enough samples, a prediction
/// above the noise), and whether the trace follows it.
fn judged(pairs: &[(f64, f64)], read: &Read) -> Option<bool> {
    let size = pairs.iter().map(|q| q.1.abs()).fold(0.0, f64::max);
    if pairs.len() < read.min_samples || size <= read.noise_pu {
        return None;
    }
    let k = scale_on(pairs)?;
    Some(follows(k, size_allowance(read.rel, read.noise_pu, size)))
}

/// The source reactance (pu) whose frozen-voltage response fits the trace's Phase 1 best
/// (least squares, to 1e-4 pu), for conditions that declare none and a trace that
/// `initial_excursion` evaluates and fails on the terminal-stiff prediction; `None`
/// otherwise, or when `initial_excursion` would still fail behind the best fit in `[0,
/// x_max_pu]` (judged as it will be, over that plant's own Phase 1). The fit is on the
/// shape, not on the scale alone: the scale is not monotone in the reactance (behind a
/// larger one the frozen response dips more at −25° but less at −10°, where the current's
/// rise lifts P_poi sooner), so at small jumps several reactances give scale 1 and only one
/// the trace's shape. The misfit is taken over the terminal-stiff Phase 1 for every
/// candidate (the shortest: the current rises slower behind a reactance); a candidate
/// without a steady state is skipped. Never an error: a fit that cannot be made is `None`.
pub(super) fn fit(c: &TestConditions, m: &Measured, t0: f64, read: &Read) -> Option<f64> {
    if c.source_x_pu != 0.0
        || c.source_r_pu != 0.0
        || read.x_max_pu.is_nan()
        || read.x_max_pu <= 0.0
    {
        return None;
    }
    let p0 = pairs_behind(c, 0.0, m, t0, read, None)?;
    if judged(&p0, read)? {
        return None;
    }
    let window_s = phase1_end_s(&Plant::new(c).ok()?, read.i_th_pu);
    let misfit = |x: f64| {
        pairs_behind(c, x, m, t0, read, Some(window_s)).map_or(f64::INFINITY, |p| {
            p.iter().map(|(d, q)| (d - q).powi(2)).sum::<f64>()
        })
    };
    let h = read.x_max_pu / SCAN_STEPS as f64;
    let best = (0..=SCAN_STEPS)
        .map(|j| (j as f64 * h, misfit(j as f64 * h)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    if !best.1.is_finite() {
        return None;
    }
    // Golden section on the grid cells either side of the best point.
    let (a, b) = ((best.0 - h).max(0.0), (best.0 + h).min(read.x_max_pu));
    let x = super::phase1::golden(a, b, 1e-4, misfit);
    judged(&pairs_behind(c, x, m, t0, read, None)?, read)?.then_some(x)
}

/// What [`infer`] reads the trace with.
pub(super) struct Setting<'a> {
    pub(super) i_th_pu: f64,
    pub(super) filter_ms: Option<f64>,
    /// The filter the trace's |i2| went through (ms; `None`: raw).
    pub(super) current_filter_ms: Option<f64>,
    pub(super) noise_pu: f64,
    pub(super) tols: &'a ConsistencyTolerances,
    /// The pre-jump window's length and the Phase-2 window's end after t0 (s).
    pub(super) windows_s: (f64, f64),
    pub(super) emt_delay_s: f64,
}

/// The conditions `check` goes on with, what became of the fit, and the `jump_angle`
/// cross-check. Δθ is confirmed or contradicted by the settled angle of the POI voltage
/// (`voltage_angle`) or, when that is not mapped or not readable, by Phase 1 of P_poi and
/// |i2| read together (`super::phase1`, which then becomes the `jump_angle` row). A
/// reactance fitted to a trace the measurements and `initial_excursion` will read (the
/// pre-jump and Phase-2 windows covered, no EMT delay) replaces the undeclared one when Δθ
/// is confirmed; it is only named when Δθ stays unconfirmed (with the reason, when a reading
/// was tried), and dropped when Δθ is contradicted.
/// `t0` is the instant Phase 1 is read from ([`jump_instant`]).
pub(super) fn infer(
    conditions: TestConditions,
    m: &Measured,
    t0: f64,
    voltage_angle: Option<Consistency>,
    set: &Setting,
) -> (TestConditions, SourceFit, Option<Consistency>) {
    let (pre_s, window_end_s) = set.windows_s;
    let covered = m.time_s.first().is_some_and(|&a| a <= t0 - pre_s + 1e-12)
        && m.time_s.last().is_some_and(|&b| b >= t0 + window_end_s)
        && set.emt_delay_s == 0.0;
    let fitted = mean_over(&m.time_s, &m.p_poi_pu, t0 - pre_s, t0)
        .filter(|_| covered)
        .and_then(|p_pre_pu| {
            let read = Read {
                i_th_pu: set.i_th_pu,
                filter_ms: set.filter_ms,
                p_pre_pu,
                noise_pu: set.noise_pu,
                rel: set.tols.initial_excursion_rel,
                min_samples: set.tols.geometric_samples,
                x_max_pu: set.tols.source_x_max_pu,
            };
            fit(&conditions, m, t0, &read)
        });
    let (angle, by) = match voltage_angle {
        Some(c) if c.outcome != CrossOutcome::NotEvaluated => (Some(c), AngleFrom::Voltage),
        _ if m.i2_pu.is_none() || set.emt_delay_s > 0.0 => (voltage_angle, AngleFrom::Voltage),
        _ => (
            Some(in_phase1(&conditions, m, t0, voltage_angle, set)),
            AngleFrom::Phase1,
        ),
    };
    let undeclared = conditions.source_x_pu == 0.0 && conditions.source_r_pu == 0.0;
    let fit = match (fitted, angle.as_ref().map(|c| c.outcome)) {
        (None, Some(CrossOutcome::NotEvaluated) | None) if undeclared && covered => {
            SourceFit::Unfitted(angle.as_ref().map(|c| c.note.clone()))
        }
        (None, _) | (Some(_), Some(CrossOutcome::Fail)) => SourceFit::NotFitted,
        (Some(x), Some(CrossOutcome::Pass)) => SourceFit::Inferred(x, by),
        (Some(x), Some(CrossOutcome::NotEvaluated)) => {
            SourceFit::Unconfirmed(x, angle.as_ref().map(|c| c.note.clone()))
        }
        (Some(x), None) => SourceFit::Unconfirmed(x, None),
    };
    let mut conditions = conditions;
    if let SourceFit::Inferred(x, _) = fit {
        conditions.source_x_pu = x;
    }
    (conditions, fit, angle)
}

/// The `jump_angle` row read from Phase 1, carrying the voltage's reason when it was tried.
fn in_phase1(
    conditions: &TestConditions,
    m: &Measured,
    t0: f64,
    voltage_angle: Option<Consistency>,
    set: &Setting,
) -> Consistency {
    let setting = phase1::Setting {
        i_th_pu: set.i_th_pu,
        filter_ms: set.filter_ms,
        current_filter_ms: set.current_filter_ms,
        pre_window_s: set.windows_s.0,
        min_samples: set.tols.geometric_samples,
        x_max_pu: set.tols.source_x_max_pu,
    };
    let reading = phase1::read(conditions, m, t0, &setting);
    let voltage_note = voltage_angle.map(|c| c.note);
    jump_angle_in_phase1(reading, conditions, set.tols, voltage_note.as_deref())
}

/// The jump instant the Phase-1 reading is made at: the sample at which the unfiltered
/// P_poi steps (`consistency::detected_jump`) when the declared instant lies up to two
/// sample steps off it, outside that step (a declaration a sample early or late: the
/// `jump_time` tolerance allows far more); otherwise the declared one. Farther off, the step
/// found may be a later feature of the response (the limiter's ringing on a noisy trace), so
/// it is not trusted. (Searching the instant within the step by the fit's misfit does not
/// work: a later instant and a smaller |Δθ| fit alike, and the reading drifted by 1.3°.)
pub(super) fn jump_instant(m: &Measured, t0: f64) -> f64 {
    match super::consistency::detected_jump(&m.time_s, m.p_poi_raw(), t0) {
        Some((at, dt))
            if (at - t0).abs() <= 2.0 * dt * (1.0 + 1e-9) && !(t0 > at - dt && t0 <= at) =>
        {
            at
        }
        _ => t0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conditions::PqReference;
    use crate::ideal::IdealResponse;
    use crate::series::low_pass;

    /// A trace that is the frozen-voltage response behind `xs` (closed form), through the
    /// 1 ms filter, sampled every 20 µs, jump at 0.1 s; Δθ as declared in `c`.
    fn frozen_trace(c: &TestConditions, xs: f64) -> Measured {
        let mut behind = c.clone();
        behind.source_x_pu = xs;
        let plant = Plant::new(&behind.behind_source().unwrap()).unwrap();
        let ideal = IdealResponse::new(&plant);
        let s = &plant.steady;
        let p_pre = plant.p_poi_pu(s.vc_pu, s.i2_pu, s.vg_pu);
        let t: Vec<f64> = (0..10_000).map(|k| k as f64 * 20e-6).collect();
        let mut p: Vec<f64> = t
            .iter()
            .map(|&x| {
                if x < 0.1 {
                    p_pre
                } else {
                    ideal.powers_at(x - 0.1).p_poi_pu
                }
            })
            .collect();
        low_pass(&t, &mut p, 1e-3);
        Measured::of_power(t, p, None, 0.1)
    }

    fn read(m: &Measured, x_max_pu: f64) -> Read {
        Read {
            i_th_pu: 1.2,
            filter_ms: Some(1.0),
            p_pre_pu: m.p_poi_pu[0],
            noise_pu: 1e-4,
            rel: 0.25,
            min_samples: 3,
            x_max_pu,
        }
    }

    #[test]
    fn the_reactance_behind_a_frozen_voltage_is_recovered() {
        for (deg, xs) in [(-25.0, 0.1), (-25.0, 0.3), (-10.0, 0.15), (25.0, 0.2)] {
            let c = TestConditions::new().with_dtheta_deg(deg);
            let m = frozen_trace(&c, xs);
            let got = fit(&c, &m, 0.1, &read(&m, 0.4));
            assert!(
                got.is_some_and(|g| (g - xs).abs() < 2e-4),
                "{deg}°, {xs}: {got:?}"
            );
        }
    }

    #[test]
    fn candidates_without_a_steady_state_are_skipped() {
        // P and Q at the terminal: behind more than about 0.09 pu at SCR 3 and P = 1 there is
        // no steady state; the fit skips those candidates and still finds 0.05 pu.
        let mut c = TestConditions::new().with_dtheta_deg(-25.0);
        c.p_ref = PqReference::Terminal;
        c.q_ref = PqReference::Terminal;
        let mut far = c.clone();
        far.source_x_pu = 0.3;
        assert!(Plant::new(&far.behind_source().unwrap()).is_err());
        let m = frozen_trace(&c, 0.05);
        let got = fit(&c, &m, 0.1, &read(&m, 0.4));
        assert!(got.is_some_and(|g| (g - 0.05).abs() < 2e-4), "{got:?}");
    }

    #[test]
    fn no_fit_when_declared_needless_out_of_range_or_too_shallow() {
        let c = TestConditions::new().with_dtheta_deg(-25.0);
        // A reactance the terminal-stiff prediction already explains within the tolerance.
        let m = frozen_trace(&c, 0.01);
        assert_eq!(fit(&c, &m, 0.1, &read(&m, 0.4)), None);
        // Beyond the range searched: the best fit, at its end, still leaves the trace 1.6
        // times as deep as predicted.
        let m = frozen_trace(&c, 0.3);
        assert_eq!(fit(&c, &m, 0.1, &read(&m, 0.1)), None);
        // Declared already.
        let mut declared = c.clone();
        declared.source_x_pu = 0.05;
        assert_eq!(fit(&declared, &m, 0.1, &read(&m, 0.4)), None);
        // A trace of the opposite sign (Δθ declared +25° for a −25° trace) has no fit.
        let wrong = TestConditions::new().with_dtheta_deg(25.0);
        assert_eq!(fit(&wrong, &m, 0.1, &read(&m, 0.4)), None);
    }
}
