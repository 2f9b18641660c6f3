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
//! frozen-voltage response fits the trace's Phase 1 best. `check` uses it only when the
//! settled shift of the POI voltage's angle has confirmed the declared Δθ (`jump_angle`);
//! otherwise the fit is named in the failed `initial_excursion` as the other possible
//! explanation, with the fix. It fits nothing when a reactance is declared, when the
//! terminal-stiff prediction already explains the trace, or when no reactance in range does
//! (a trace of the other sign, a |Δθ| far off).

use super::consistency::pre_mean;
use crate::conditions::TestConditions;
use crate::error::Result;
use crate::geometric::{phase1_end_s, predicted_deviation, scale_on};
use crate::mapping::Measured;
use crate::plant::Plant;
use crate::series::idx_at;

/// How the trace is read: I_th (the end of Phase 1), its filter, its noise (pu).
#[derive(Debug, Clone, Copy)]
pub(super) struct Read {
    pub(super) i_th_pu: f64,
    pub(super) filter_ms: Option<f64>,
    pub(super) noise_pu: f64,
}

/// Grid over `[0, x_max]` on which the misfit is scanned before it is refined.
const SCAN_STEPS: usize = 40;

/// The source reactance (pu) whose frozen-voltage response fits the trace's Phase 1 best
/// (least squares, to 1e-4 pu), for conditions that declare none and a trace the
/// terminal-stiff prediction does not explain (the `initial_excursion` size test, `|scale −
/// 1| > rel + noise/size`); `None` otherwise, or when even the best fit in `[0, x_max_pu]`
/// fails that test. The fit is on the shape, not on the scale alone: the scale is not
/// monotone in the reactance (behind a larger one the frozen response dips more at −25° but
/// less at −10°, where the current's rise lifts P_poi sooner), so at small jumps several
/// reactances give scale 1 and only one the trace's shape. Phase 1 is the terminal-stiff
/// one for every candidate (the shortest: the current rises slower behind a reactance).
pub(super) fn fit(
    c: &TestConditions,
    m: &Measured,
    t0: f64,
    read: Read,
    (rel, x_max_pu): (f64, f64),
) -> Result<Option<f64>> {
    if c.source_x_pu != 0.0 || c.source_r_pu != 0.0 || x_max_pu <= 0.0 {
        return Ok(None);
    }
    let Some(p_pre) = pre_mean(&m.time_s, &m.p_poi_pu, t0) else {
        return Ok(None);
    };
    let window_s = phase1_end_s(&Plant::new(c)?, read.i_th_pu);
    let predicted = |x: f64| -> Result<Vec<(f64, f64)>> {
        let mut cx = c.clone();
        cx.source_x_pu = x;
        let plant = Plant::new(&cx.behind_source().unwrap_or(cx))?;
        Ok(predicted_deviation(
            &plant,
            &m.time_s,
            t0,
            window_s,
            read.filter_ms,
        ))
    };
    // The size test of `initial_excursion` on the prediction behind `x`.
    let explains = |p: &[(f64, f64)]| {
        let size = p.iter().map(|q| q.1.abs()).fold(0.0, f64::max);
        let k = scale_on(&m.time_s, &m.p_poi_pu, p_pre, t0, p);
        size > read.noise_pu && k.is_some_and(|k| (k - 1.0).abs() <= rel + read.noise_pu / size)
    };
    let p0 = predicted(0.0)?;
    if p0.len() < 2 || explains(&p0) {
        return Ok(None);
    }
    let last = m.time_s.len() - 1;
    let misfit = |x: f64| -> Result<f64> {
        Ok(predicted(x)?
            .iter()
            .map(|&(dt, q)| {
                let d = m.p_poi_pu[idx_at(&m.time_s, t0 + dt - 1e-12).min(last)] - p_pre;
                (d - q).powi(2)
            })
            .sum())
    };
    let h = x_max_pu / SCAN_STEPS as f64;
    let mut best = (0.0, misfit(0.0)?);
    for j in 1..=SCAN_STEPS {
        let e = misfit(j as f64 * h)?;
        if e < best.1 {
            best = (j as f64 * h, e);
        }
    }
    // Golden section on the grid cell either side of the best point.
    let (mut a, mut b) = ((best.0 - h).max(0.0), (best.0 + h).min(x_max_pu));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    while b - a > 1e-4 {
        let (u, v) = (b - g * (b - a), a + g * (b - a));
        if misfit(u)? <= misfit(v)? {
            b = v;
        } else {
            a = u;
        }
    }
    let x = 0.5 * (a + b);
    Ok(explains(&predicted(x)?).then_some(x))
}

#[cfg(test)]
mod tests {
    use super::*;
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
            .map(|&x| match x < 0.1 {
                true => p_pre,
                false => ideal.powers_at(x - 0.1).p_poi_pu,
            })
            .collect();
        low_pass(&t, &mut p, 1e-3);
        Measured {
            time_s: std::sync::Arc::new(t),
            p_poi_pu: p,
            p_poi_raw_pu: Vec::new(),
            i2_pu: None,
            q_poi_pu: None,
            v_poi_pu: None,
            v_alpha_beta: None,
            jump_time_s: Some(0.1),
            provenance: Vec::new(),
        }
    }

    const READ: Read = Read {
        i_th_pu: 1.2,
        filter_ms: Some(1.0),
        noise_pu: 1e-4,
    };

    #[test]
    fn the_reactance_behind_a_frozen_voltage_is_recovered() {
        for (deg, xs) in [(-25.0, 0.1), (-25.0, 0.3), (-10.0, 0.15), (25.0, 0.2)] {
            let c = TestConditions::new().with_dtheta_deg(deg);
            let m = frozen_trace(&c, xs);
            let got = fit(&c, &m, 0.1, READ, (0.25, 0.4)).unwrap();
            assert!(
                got.is_some_and(|g| (g - xs).abs() < 2e-4),
                "{deg}°, {xs}: {got:?}"
            );
        }
    }

    #[test]
    fn no_fit_when_declared_needless_out_of_range_or_too_shallow() {
        let c = TestConditions::new().with_dtheta_deg(-25.0);
        // A reactance the terminal-stiff prediction already explains within the tolerance.
        let m = frozen_trace(&c, 0.01);
        assert_eq!(fit(&c, &m, 0.1, READ, (0.25, 0.4)).unwrap(), None);
        // Beyond the range searched: the best fit, at its end, still leaves the trace 1.6
        // times as deep as predicted.
        let m = frozen_trace(&c, 0.3);
        assert_eq!(fit(&c, &m, 0.1, READ, (0.25, 0.1)).unwrap(), None);
        // Declared already.
        let mut declared = c.clone();
        declared.source_x_pu = 0.05;
        assert_eq!(fit(&declared, &m, 0.1, READ, (0.25, 0.4)).unwrap(), None);
        // A trace of the opposite sign (Δθ declared +25° for a −25° trace) has no fit.
        let wrong = TestConditions::new().with_dtheta_deg(25.0);
        assert_eq!(
            fit(&wrong, &frozen_trace(&c, 0.1), 0.1, READ, (0.25, 0.4)).unwrap(),
            None
        );
    }
}
