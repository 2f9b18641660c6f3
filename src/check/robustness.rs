//! How robust the class is: the optimum recomputed under each variation of
//! [`crate::variation`] (SCR ±10 %, the I_th range, each open convention flipped), and the
//! test re-classified with the same measurements, cross-checks and criteria.

use super::*;
use crate::variation::{summarise, BandRow, VariationKind};

/// Bracket width of the study's I_mono and I_eq searches (pu): the band is reported to a few
/// hundredths and the classes compare I_eq with a 0.02 pu tolerance, so no more is needed.
const STUDY_TOL_PU: f64 = 6e-3;

/// Grid of the study's I_eq inversion (pu; see [`DipCurve::equivalent`]): linear
/// interpolation in a 0.02 pu cell is within ~1e-3 pu of the root on the paper's case, well
/// inside the 0.02 pu the classes compare I_eq with, and the study's traces share cells.
const STUDY_GRID_PU: f64 = 0.02;

/// What the robustness study holds fixed: the declared test, the base evidence and the
/// trace's readings.
pub(super) struct Study<'a> {
    pub(super) input: &'a CheckInput,
    /// The conditions the base bound was solved at (after the operating point stage).
    pub(super) conditions: &'a TestConditions,
    pub(super) base: &'a Evidence,
    pub(super) consistency: &'a [Consistency],
    pub(super) criteria: &'a [CriterionResult],
    pub(super) verdict: &'a Verdict,
    pub(super) measured: &'a Measured,
    pub(super) t0: f64,
    pub(super) reading: &'a Reading,
    /// The top of the declared case's I_mono climb when that search (the one the class
    /// uses) found none in range: every limit up to it dips.
    pub(super) top_pu: Option<f64>,
    /// The operating point was measured (Q mapped): no P/Q reference to vary.
    pub(super) measured_op: bool,
    /// The solves shared with other checks.
    pub(super) store: &'a BoundCache,
}

/// Recomputes the optimum with SCR ±10 % and each open convention flipped (in parallel), and
/// re-classifies with the same measurements, cross-checks and criteria.
pub(super) fn robustness(st: &Study) -> Robustness {
    use rayon::prelude::*;
    let kinds: Vec<VariationKind> =
        VariationKind::all(st.conditions, &st.input.bound, st.input.i_max_pu)
            .into_iter()
            .filter(|k| !(st.measured_op && matches!(k, VariationKind::PqRef(_))))
            .collect();
    let variations: Vec<Variation> = kinds.par_iter().map(|&k| variation(st, k)).collect();
    let rows: Vec<BandRow> = variations
        .iter()
        .map(|v| BandRow {
            variation: v.variation.clone(),
            physical: v.physical,
            i_mono_pu: v.i_mono_used_pu,
        })
        .collect();
    Robustness {
        class_stable: variations
            .iter()
            .filter(|v| v.physical)
            .all(|v| v.class == st.verdict.class),
        band: summarise(st.base.i_mono_used(), &rows),
        variations,
    }
}

fn variation(st: &Study, kind: VariationKind) -> Variation {
    let (mut c, mut s) = (st.conditions.clone(), st.input.bound.clone());
    kind.apply(&mut c, &mut s);
    let out = |class, i_mono_pu, i_mono_used_pu| Variation {
        variation: kind.to_string(),
        physical: kind.physical(&c),
        class,
        i_mono_pu,
        i_mono_used_pu,
    };
    let reclassify = || -> Result<(Class, Option<f64>, Option<f64>)> {
        let plant = Plant::new(&c)?;
        // Four times the declared case's finest step: at the paper's base case it moves
        // I_mono by 0.17 % (1.4977 → 1.5003 pu), well inside the band this study reports, and
        // solves about four times faster.
        let s = BoundSettings {
            step_s: 4.0 * s.step_s,
            ..s.clone()
        }
        .validate()?;
        let curve = DipCurve::new(&plant, &s, st.reading.clone()).sharing(st.store);
        // Warm-started near the declared case's I_mono on a 0.02 pu grid (doubling), to a
        // STUDY_TOL_PU bracket: the band and the class need no more, and the study stays within
        // its time budget. When the declared case has none in range, near the top of its climb
        // (where the limiter stopped acting or the ceiling): the search steps down from there
        // if the variation stops dipping, up (doubling) if it still dips. A climb from I_th
        // instead took ~55 solves per variation at −60°, SCR 10, P_pre 1 (the limiter acts up
        // to 6.6 pu there); from the top it takes a few.
        let start_pu = st.base.i_mono_used().or(st.top_pu);
        let ms = MonoSettings {
            grid_step_pu: match start_pu {
                Some(_) => st.input.mono.grid_step_pu.min(0.02),
                None => st.input.mono.grid_step_pu,
            },
            tol_pu: st.input.mono.tol_pu.max(STUDY_TOL_PU),
            start_pu,
            ..st.input.mono.clone()
        };
        let o = optimum(
            &curve,
            &plant,
            &s,
            &ms,
            st.input.i_max_pu,
            Searches::Used(st.base.filtered),
        )?;
        let mut e = st.base.clone();
        let m = &st.measured;
        // The trace read as the declared case reads it: its window started no earlier than
        // this variation's geometric dip as the trace shows it.
        let filter = (st.t0, st.reading.filter_ms());
        let (_, window, depth) = trace_window(&c, &plant, &m.time_s, filter, o.summary.window_s)?;
        let spec = spec_for(st.input, &c, s.i_th_pu, window, depth);
        if let Ok(mm) = measure(&m.time_s, &m.p_poi_pu, m.i2_pu.as_deref(), st.t0, &spec) {
            e.dip_measured_pu = mm.dip_window_pu;
        }
        e.i_mono_pu = o.mono.i_mono_pu;
        e.i_mono_status = Some(o.mono.status);
        e.i_mono_measured_pu = o.measured.i_mono_pu;
        e.limiting_phase = o.limiting();
        let tol = st.input.pack.consistency().i_eq_pu;
        e.equivalent = match o.limiting() {
            true => {
                let hint = st
                    .base
                    .equivalent
                    .as_ref()
                    .and_then(|q| q.i_max_equivalent_pu);
                let eq = (hint, STUDY_GRID_PU);
                Some(curve.equivalent(e.dip_measured_pu, e.noise_pu, &o.measured, tol, eq)?)
            }
            false => None,
        };
        let class = classify(&e, st.consistency, st.criteria, None).class;
        // Only the I_mono the class uses was searched: the paper's is not reported for a
        // filtered trace.
        let raw = (!st.base.filtered).then_some(e.i_mono_pu).flatten();
        Ok((class, raw, e.i_mono_used()))
    };
    match reclassify() {
        Ok((class, raw, used)) => out(class, raw, used),
        Err(_) => out(Class::Inconclusive, None, None),
    }
}
