//! Classification of one test: why the power went (or did not go) against the required
//! direction, decided from the declaration cross-checks, the measurements, the GFM-optimal
//! bound read like the trace, the equivalent current and the Proposition-1 prediction. Pure:
//! no I/O, no rendering (see [`crate::report`]). Formulas and examples: `docs/verdicts.md`.
//!
//! Classes in order of precedence (the first that holds wins):
//!
//! 1. `data_inconsistent` — a declaration cross-check failed (P_pre, Q_pre, |v_poi|, jump
//!    instant, initial excursion against Proposition 1, |i2| above the declared I_max, a
//!    current plateau below it while P dips), or a criterion the pack maps to this class
//!    missed. The reasons name the check.
//! 2. `inconclusive` — the bound was not solved, the measurements could not be made, or the
//!    trace is too short for the pack's criteria.
//! 3. `control_deficiency` — P does not return and settle (unless the trace is too short for
//!    a criterion of the pack), or |i2| collapses (momentary cessation).
//! 4. With a Phase-2 dip (`dip > noise`), in current: the equivalent current `I_eq` is the
//!    I_max at which the GFM-optimal inverter, read like the trace, dips as deep
//!    ([`crate::equivalent`]), with tolerance `tol`.
//!    - `I_eq < I_max − tol` (or below I_th, or the optimum has no dip at all) →
//!      `control_deficiency`: part of the declared current is not put to use. Not when
//!      `I_max ≥ I_mono` and `I_eq ≥ I_mono − tol`: the optimum at the monotonic threshold
//!      dips as much, so the dip cannot be told from none (a reason says so; on to 5–8).
//!    - `|I_eq − I_max| ≤ tol` and `I_max < I_mono` → `insufficient_margin`: the dip is the
//!      one a voltage-source inverter limited at I_max must show.
//!    - `I_eq > I_max + tol` → the finding `beats_gfm_optimum` (the trace dips less than the
//!      tracking optimum allows); with `I_max < I_mono` and `I_eq < I_mono − tol` also
//!      `insufficient_margin` (its current is put to use and it still dips below the
//!      mandate: a unit that dips deeper at a lower I_max must not fare better than one that
//!      matches the optimum), otherwise the class is what the criteria give (5–8).
//!      I_mono is the measured one (`i_mono_measured_pu`, the optimum read through the declared
//!      filter at the trace's samples) when the trace is filtered, the paper's otherwise.
//!    - A class made in current comes before the criteria: the dip is itself a half-wave of
//!      `P − P_pre`, so the criteria it shapes (direction, peak, rise, displacement, settling,
//!      damping: the voltage-tracking optimum at 1.22 pu fails a 0.3 damping ratio) are what
//!      the current limit explains.
//!    - When a deciding envelope criterion of the pack passes or cannot be decided (the
//!      code's own model of the whole response, RTE DyCoV), this reading is the finding
//!      `dip_inside_envelope` instead.
//! 5. `physical_limitation` — no Phase-2 dip, the trace resolves the geometric window, the
//!    initial excursion matches the Proposition-1 prediction within the tolerance, some
//!    criterion failed, every failed criterion is one the geometric dip alone can fail
//!    (`opposing_direction`, `rise_time`), and `d(t) ≥ −noise` after the initial window.
//!    When the sampling cannot resolve that window the same case is `inconclusive`.
//! 6. The criteria (late): a criterion *decides* when it failed, or warned (not `info`) and
//!    the pack's `[classification]` maps it to a class. An unmapped failure, or one mapped to
//!    `control_deficiency`, that neither a current limit below I_mono nor the geometric dip
//!    explains → `control_deficiency`; otherwise a criterion mapped to `insufficient_margin`
//!    → `insufficient_margin`.
//! 7. `inconclusive` — a criterion whose miss would decide (severity `fail`, or a `warn` the
//!    pack maps) could not be decided (the trace ends before its window, a declared value it
//!    needs is missing), or the declared test is none of the pack's cases.
//! 8. `compliant` — every applicable criterion passes, and the test is one of the pack's cases.
//!
//! `noise` is the bound's `dip_tol_pu` widened by the trace's own pre-jump ripple.
//!
//! Caveat stated in every report: the OCP minimises voltage-tracking error; its optimum is the
//! best dip among controllers that stay as close to an ideal voltage source as the limit
//! allows, not among all controllers. I_mono is the overload a voltage-source inverter needs
//! to recover monotonically; a controller that gives up voltage stiffness can dip less, so a
//! shallower dip is a finding to explain, not wrong data.

use crate::check::{Consistency, CrossCheck, CrossOutcome};
use crate::equivalent::{Equivalent, EquivalentStatus};
use crate::mono::{status_or_unsolved, MonoStatus};
use crate::rules::{CriterionResult, Metric, Outcome};
use serde::Serialize;

/// The six classes (JSON names are snake_case).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// The data contradict the declaration.
    DataInconsistent,
    /// The verdict could not be formed.
    Inconclusive,
    /// The response does not use the declared current, or does not recover.
    ControlDeficiency,
    /// The dip is the one a voltage-source inverter limited below I_mono must show.
    InsufficientMargin,
    /// Only the Proposition-1 geometric dip fails a criterion.
    PhysicalLimitation,
    /// No finding.
    Compliant,
}

impl Class {
    /// The snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::DataInconsistent => "data_inconsistent",
            Self::Inconclusive => "inconclusive",
            Self::ControlDeficiency => "control_deficiency",
            Self::InsufficientMargin => "insufficient_margin",
            Self::PhysicalLimitation => "physical_limitation",
            Self::Compliant => "compliant",
        }
    }
}

impl std::fmt::Display for Class {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A named finding beside the class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FindingKind {
    /// The trace dips less than the voltage-tracking optimum at the declared I_max allows.
    BeatsGfmOptimum,
    /// The pack's envelope, which defines the whole expected response, accepts the trace (or
    /// cannot be formed), yet it dips in the Phase-2 window: the reading in current is
    /// reported, not the class.
    DipInsideEnvelope,
    /// The bound or I_mono search ran with settings away from their defaults (the
    /// conditions file's `[bound]`/`[mono]`, or flags): listed, as the class rests on them.
    NonDefaultSettings,
}

/// A finding with its sentence.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// Which finding.
    pub finding: FindingKind,
    /// What it means here, with the numbers and the caveat.
    pub text: String,
}

/// Everything the classification looks at (pu unless named).
#[derive(Debug, Clone, Serialize)]
pub struct Evidence {
    /// Declared I_max.
    pub i_max_declared_pu: f64,
    /// The paper's I_mono for these conditions.
    pub i_mono_pu: Option<f64>,
    /// Status of that search; `None` when an OCP of the search was not solved.
    pub i_mono_status: Option<MonoStatus>,
    /// I_mono as the test measures it (filter and sampling of the trace).
    pub i_mono_measured_pu: Option<f64>,
    /// Whether the trace is filtered: then the class uses `i_mono_measured_pu`.
    pub filtered: bool,
    /// Measured Phase-2 dip depth (≥ 0).
    pub dip_measured_pu: f64,
    /// Whether the bound has a limiting phase at all.
    pub limiting_phase: bool,
    /// The equivalent current; `None` without a limiting phase or when not solved.
    pub equivalent: Option<Equivalent>,
    /// Predicted non-opposing initial excursion after the declared filter (≥ 0).
    pub geometric_dip_predicted_pu: f64,
    /// Measured non-opposing initial excursion (≥ 0).
    pub geometric_dip_measured_pu: f64,
    /// Whether the sampling resolves the geometric-dip window.
    pub geometric_resolved: bool,
    /// Largest |i2| after the jump (pu); `None` for a power-only trace.
    pub i2_max_pu: Option<f64>,
    /// Why Δθ stays unconfirmed on a trace that holds what reads it (|i2| or the phase
    /// voltages mapped, the `jump_angle` reading not evaluated: noise, a misfit); `None`
    /// when it was confirmed, or the trace holds nothing to read it from.
    pub dtheta_unconfirmed: Option<String>,
    /// Largest opposing-direction violation after the initial window (≥ 0).
    pub late_non_opposing_pu: f64,
    /// P returns to P_pre and settles.
    pub settles: bool,
    /// Momentary cessation observed; `None` for a power-only trace.
    pub momentary_cessation: Option<bool>,
    /// Noise level: a dip deeper than this counts.
    pub noise_pu: f64,
    /// Relative tolerance on the geometric dip vs its prediction (pack; default 0.15).
    pub tol_rel: f64,
    /// Where the declared test departs from the pack's case list (empty: it is one of them).
    pub case_mismatches: Vec<String>,
    /// A deciding envelope criterion of the pack passed or could not be decided: the code's
    /// own model of the whole response governs, so the Phase-2 reading in current is a
    /// finding, not the class (an undecided envelope then makes the class `inconclusive`).
    pub envelope_governs: bool,
}

impl Evidence {
    /// The I_mono the class uses: measured when the trace is filtered, the paper's otherwise.
    pub fn i_mono_used(&self) -> Option<f64> {
        if self.filtered {
            self.i_mono_measured_pu
        } else {
            self.i_mono_pu
        }
    }

    /// When the declared I_max reaches I_mono and the trace's Phase-2 dip reads, in current,
    /// within the tolerance of I_mono (`I_eq ≥ I_mono − tol`): the dip is one the optimum
    /// shows at the monotonic threshold, so the bound cannot tell it from none. The sentence
    /// that says so, with the numbers.
    fn dip_at_mono_threshold(&self) -> Option<String> {
        let m = self.i_mono_used()?;
        let eq = self.equivalent.as_ref()?;
        let i_eq = eq.i_max_equivalent_pu?;
        let at = eq.status == EquivalentStatus::Found
            && self.i_max_declared_pu >= m
            && i_eq >= m - eq.tolerance_pu
            && self.dip_measured_pu > self.noise_pu;
        at.then(|| {
            format!(
                "the Phase-2 dip of {:.4} pu reads as I_eq = {i_eq:.3} ± {:.3} pu, within the \
                 tolerance of I_mono = {m:.3} pu (≤ the declared I_max = {:.3} pu): the optimum \
                 at the monotonic threshold dips as much, so it is no evidence of unused current",
                self.dip_measured_pu, eq.tolerance_pu, self.i_max_declared_pu
            )
        })
    }

    fn i_mono_text(&self) -> String {
        match (self.i_mono_used(), self.i_mono_status) {
            (Some(m), _) => format!("{m:.3} pu"),
            (None, Some(MonoStatus::NoneInRange)) => {
                "none_in_range: the optimum dips at every limit searched".into()
            }
            (None, s) => status_or_unsolved(s).to_string(),
        }
    }
}

/// A class with the sentences that decided it and the findings beside it.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// The class.
    pub class: Class,
    /// Why, in order, with the numbers.
    pub reasons: Vec<String>,
    /// Named findings that do not decide the class.
    pub findings: Vec<Finding>,
}

/// Classifies. `bound_error` carries why the bound could not be computed.
pub fn classify(
    e: &Evidence,
    consistency: &[Consistency],
    criteria: &[CriterionResult],
    bound_error: Option<&str>,
) -> Verdict {
    let mut findings = Vec::new();
    let v = |class, reasons, findings| Verdict {
        class,
        reasons,
        findings,
    };
    let failed = |keep: &dyn Fn(&Consistency) -> bool| -> Vec<String> {
        consistency
            .iter()
            .filter(|c| c.outcome == CrossOutcome::Fail && keep(c))
            .map(|c| format!("cross-check `{}` failed: {}", c.check, c.note))
            .collect()
    };
    let mut data = failed(&|c| c.consequence() == Class::DataInconsistent);
    data.extend(mapped(criteria, Class::DataInconsistent));
    if !data.is_empty() {
        return v(Class::DataInconsistent, data, findings);
    }
    if let Some(err) = bound_error {
        let r = vec![format!("the bound could not be computed: {err}")];
        return v(Class::Inconclusive, r, findings);
    }
    let short = failed(&|c| c.stops_the_verdict());
    if !short.is_empty() {
        return v(Class::Inconclusive, short, findings);
    }
    // Not settled by the end of a trace that is too short for the pack's criteria is no
    // finding: a longer trace may settle (the criteria then make the class `inconclusive`).
    let short = criteria
        .iter()
        .any(|c| c.trace_too_short && c.severity != crate::rules::OnFail::Info);
    if !e.settles && !short {
        let r = vec!["P_poi does not return to and settle at P_pre within the trace (no return / loss of synchronism)".into()];
        return v(Class::ControlDeficiency, r, findings);
    }
    if e.momentary_cessation == Some(true) {
        let r = vec!["|i2| collapses after the jump: momentary cessation".into()];
        return v(Class::ControlDeficiency, r, findings);
    }
    let dip = e.dip_measured_pu > e.noise_pu;
    match in_current(e, dip, &mut findings) {
        Some((_, why)) if e.envelope_governs => findings.push(Finding {
            finding: FindingKind::DipInsideEnvelope,
            text: format!("the pack's envelope defines the whole expected response and it decides (the response lies inside it, or it could not be formed); read in current against the voltage-tracking optimum of the declared circuit it would be: {why}"),
        }),
        // A finding against the unit needs a trace that resolves the dip: on one too coarse
        // for the geometric-dip window (`sampling`), the dip read between its samples moved
        // I_eq by 0.04 pu (twice the class tolerance) from 0.1 to 0.5 ms on the same run.
        // Nor on a Δθ the trace could have confirmed and did not: a declared jump 5° too
        // small on a noisy trace read as 0.07 pu of current not put to use.
        Some((Class::ControlDeficiency, why)) if e.dtheta_unconfirmed.is_some() => {
            let note = e.dtheta_unconfirmed.as_deref().unwrap_or_default();
            let r = vec![format!("{why}; but the trace does not confirm the declared Δθ, on which the bound and this reading rest (`jump_angle` not evaluated: {note}): a control deficiency cannot be told from a mis-declared jump")];
            return v(Class::Inconclusive, r, findings);
        }
        Some((Class::ControlDeficiency, why)) if !e.geometric_resolved => {
            let r = vec![format!("{why}; but the trace's sampling cannot resolve the geometric-dip window (`sampling`), and on so coarse a trace the dip's reading in current moves with the step: a control deficiency cannot be told from the sampling (export at the simulation's step, or at least every 0.1 ms)")];
            return v(Class::Inconclusive, r, findings);
        }
        Some(verdict) => {
            let mut reasons = vec![verdict.1];
            let unchecked = consistency
                .iter()
                .any(|c| c.check == CrossCheck::VPoi && c.outcome == CrossOutcome::NotEvaluated);
            if unchecked {
                reasons.push("this reading in current rests on the declared network (SCR, X/R, L2), which the trace does not confirm (no |v_poi| channel): a mis-declared network moves I_eq; map v_poi to cross-check it".into());
            }
            return v(verdict.0, reasons, findings);
        }
        None => {}
    }
    // A criterion decides when it failed, or warned and the pack maps it to a class. The
    // dip-vs-bound criteria are reported, but the class is made in current (item 4), not on
    // their relative dip comparison, which moves with discretisation near I_mono (a pack
    // cannot map them: rules/validate.rs).
    let failed_criteria: Vec<&CriterionResult> = criteria
        .iter()
        .filter(|c| c.decides() && (c.result == Outcome::Fail || c.maps_to.is_some()))
        .filter(|c| {
            !matches!(
                c.metric,
                Metric::OcpBoundConsistency | Metric::DipVsOcpBound
            )
        })
        .collect();
    let ids = || {
        failed_criteria
            .iter()
            .map(|c| c.id.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let geometric = e.geometric_dip_measured_pu > e.noise_pu
        && (e.geometric_dip_measured_pu - e.geometric_dip_predicted_pu).abs()
            <= e.tol_rel * e.geometric_dip_predicted_pu + e.noise_pu;
    let only_geometric = failed_criteria
        .iter()
        .all(|c| matches!(c.metric, Metric::OpposingDirection | Metric::RiseTime));
    if !failed_criteria.is_empty() && only_geometric && e.late_non_opposing_pu <= e.noise_pu {
        if !e.geometric_resolved {
            let r = vec![format!("only criteria the geometric dip can fail are missed ({}), but the trace's sampling cannot resolve the geometric-dip window: physics and control cannot be told apart", ids())];
            return v(Class::Inconclusive, r, findings);
        }
        if geometric {
            let r = vec![format!("only the Proposition-1 geometric dip fails ({}): measured {:.4} pu vs predicted {:.4} pu; physics, not control — the criterion should exempt the initial sub-cycle transient", ids(), e.geometric_dip_measured_pu, e.geometric_dip_predicted_pu)];
            return v(Class::PhysicalLimitation, r, findings);
        }
    }
    if !failed_criteria.is_empty() {
        // Unmapped failures are control findings; a pack's mapping decides the others.
        let class_of = |c: &CriterionResult| match c.maps_to {
            Some("insufficient_margin") => Class::InsufficientMargin,
            _ => Class::ControlDeficiency,
        };
        let class = if failed_criteria
            .iter()
            .any(|c| class_of(c) == Class::ControlDeficiency)
        {
            Class::ControlDeficiency
        } else {
            Class::InsufficientMargin
        };
        let listed = failed_criteria
            .iter()
            .filter(|c| class_of(c) == class)
            .map(|c| match c.maps_to {
                Some(m) => format!("{} ({}, mapped to {m} by the pack)", c.id, c.result),
                None => format!("{} ({})", c.id, c.result),
            })
            .collect::<Vec<_>>()
            .join(", ");
        let r = match class {
            Class::ControlDeficiency => format!("no Phase-2 dip a current limit explains, yet criteria fail that neither the current limit nor the geometric dip explains: {listed}"),
            _ => format!("the pack maps these criteria to insufficient current margin: {listed}"),
        };
        return v(class, vec![r], findings);
    }
    // Only a criterion whose miss would decide can leave the class undecided: an unmapped
    // `warn` (AEMO's borrowed damping ratio) never changes it either way.
    let undecided: Vec<String> = criteria
        .iter()
        .filter(|c| c.result == Outcome::Inconclusive && c.miss_would_decide())
        .map(|c| format!("criterion `{}` could not be decided: {}", c.id, c.note))
        .collect();
    if !undecided.is_empty() {
        return v(Class::Inconclusive, undecided, findings);
    }
    if !e.case_mismatches.is_empty() {
        let r = vec![format!(
            "every applicable criterion passes, but the declared test is not one of the pack's cases ({}): it cannot show compliance with the pack",
            e.case_mismatches.join("; ")
        )];
        return v(Class::Inconclusive, r, findings);
    }
    let mut reasons = vec!["every applicable criterion passes".to_string()];
    if !dip {
        reasons[0] = "no Phase-2 dip and every applicable criterion passes".into();
    }
    reasons.extend(e.dip_at_mono_threshold());
    if let (Some(used), Some(raw)) = (e.i_mono_used(), e.i_mono_pu) {
        if e.filtered && used <= e.i_max_declared_pu && e.i_max_declared_pu < raw {
            reasons.push(format!("as the test measures it (through the declared filter, at the trace's samples) the optimum at the declared I_max = {:.3} pu has no Phase-2 dip: I_mono measured {used:.3} pu ≤ I_max < I_mono {raw:.3} pu on the raw P_poi", e.i_max_declared_pu));
        }
    }
    if e.geometric_dip_measured_pu > e.noise_pu {
        reasons.push(format!("the initial excursion of {:.4} pu is the Proposition-1 geometric dip (predicted {:.4} pu): reported, not held against the test", e.geometric_dip_measured_pu, e.geometric_dip_predicted_pu));
    }
    v(Class::Compliant, reasons, findings)
}

/// The reasons of criteria the pack maps to `class` that decide (`fail`, or `warn` not `info`).
fn mapped(criteria: &[CriterionResult], class: Class) -> Vec<String> {
    criteria
        .iter()
        .filter(|c| c.decides() && c.maps_to == Some(class.as_str()))
        .map(|c| {
            format!(
                "criterion `{}` ({}) is mapped to {} by the pack: {}",
                c.id,
                c.result,
                class.as_str(),
                c.note
            )
        })
        .collect()
}

/// The classification in current (item 4): a class with its reason, or `None` to go on to the
/// criteria (pushing `beats_gfm_optimum` when the trace dips less than the optimum).
/// When the unit's current peaks where it dips like the optimum (within the tolerance, and
/// below the declared I_max), the trace cannot tell a control that leaves current unused
/// from a limiter set below the declared I_max: the reason says both.
fn limit_caveat(i2_max_pu: Option<f64>, i_eq: f64, i_max: f64, tol: f64) -> String {
    match i2_max_pu {
        Some(peak) if (peak - i_eq).abs() <= tol && peak < i_max - tol => format!(
            "; its |i2| peaks at {peak:.3} pu, where it dips like the optimum: if that is the \
             limit the unit enforces, the declared I_max is not its limit (declare {peak:.3} pu \
             and the dip reads against that)"
        ),
        _ => String::new(),
    }
}

fn in_current(e: &Evidence, dip: bool, findings: &mut Vec<Finding>) -> Option<(Class, String)> {
    let i_max = e.i_max_declared_pu;
    if !e.limiting_phase {
        return dip.then(|| (Class::ControlDeficiency, format!("a Phase-2 dip of {:.4} pu exists although the declared conditions have no current-limiting phase (the frozen-voltage current never reaches I_th): the optimum has none", e.dip_measured_pu)));
    }
    let eq = e.equivalent.as_ref()?;
    let tol = eq.tolerance_pu;
    let mono_text = e.i_mono_text();
    let below_mono = e.i_mono_used().is_none_or(|m| i_max < m);
    match (eq.status, eq.i_max_equivalent_pu) {
        (EquivalentStatus::NoCurve, _) if dip => Some((Class::ControlDeficiency, format!("a Phase-2 dip of {:.4} pu exists although the optimum, read like the trace, has none at any I_max ≥ I_th", e.dip_measured_pu))),
        (EquivalentStatus::BelowIth, _) if dip => Some((Class::ControlDeficiency, format!("the Phase-2 dip of {:.4} pu is deeper than the optimum's even at I_th: it dips like an inverter with less current than its limiter threshold; {:.3} pu of the declared current is not put to use", e.dip_measured_pu, i_max))),
        (EquivalentStatus::Found, Some(i_eq)) if dip && i_eq < i_max - tol && e.dip_at_mono_threshold().is_none() => Some((Class::ControlDeficiency, format!("dips like an optimal inverter with {i_eq:.3} pu: {:.3} pu of the declared I_max = {i_max:.3} pu is not put to use (tolerance {tol:.3} pu){}", i_max - i_eq, limit_caveat(e.i2_max_pu, i_eq, i_max, tol)))),
        (EquivalentStatus::Found, Some(i_eq)) if dip && i_eq <= i_max + tol && below_mono => Some((Class::InsufficientMargin, format!("behaves like the optimum at {i_eq:.3} pu (declared I_max = {i_max:.3} pu, tolerance {tol:.3} pu); monotone recovery needs {mono_text}: the dip is the one a voltage-source inverter limited at I_max must show, and more current capability is the remedy"))),
        (EquivalentStatus::Found | EquivalentStatus::AtLeastMono, Some(i_eq)) if i_eq > i_max + tol => {
            findings.push(Finding {
                finding: FindingKind::BeatsGfmOptimum,
                text: format!("the trace dips {:.4} pu, less than the voltage-tracking optimum at the declared I_max = {i_max:.3} pu allows (it behaves like the optimum at {}{i_eq:.3} pu). A controller that gives up voltage-source stiffness can do this: explain it, it is not by itself wrong data", e.dip_measured_pu, if eq.status == EquivalentStatus::AtLeastMono { "≥ " } else { "" }),
            });
            // It puts its current to use at least as well as the optimum, and still dips below
            // the mandate: the same class as a dip that matches the optimum (a unit must not
            // fare better for dipping deeper at a lower I_max), unless its dip is as small as
            // the optimum's at the monotonic threshold (then the criteria decide).
            let short_of_mono = e.i_mono_used().is_none_or(|m| i_eq < m - tol);
            (eq.status == EquivalentStatus::Found && dip && below_mono && short_of_mono).then(|| {
                let needs = e.i_mono_used().map_or_else(
                    || format!("what a voltage-source inverter needs to recover monotonically (I_mono: {mono_text})"),
                    |m| format!("the {m:.3} pu a voltage-source inverter needs to recover monotonically"),
                );
                (Class::InsufficientMargin, format!("dips less than the voltage-tracking optimum at the declared I_max = {i_max:.3} pu (like the optimum at {i_eq:.3} pu, tolerance {tol:.3} pu): its current is put to use, and the dip remains because I_max is below {needs}; more current capability is the remedy"))
            })
        }
        _ => None,
    }
}
