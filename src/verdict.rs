//! Classification of one test: why the power went (or did not go) against the required
//! direction, decided from the measurements, the bound at the declared I_max, I_mono and the
//! Proposition-1 prediction. Pure: no I/O, no rendering (see [`crate::report`]).
//!
//! Classes in order of precedence (the first that holds wins):
//!
//! 1. `data_inconsistent` — the measured Phase-2 dip is shallower than the bound's dip at the
//!    declared I_max by more than the tolerance (`dip < (1 − tol)·dip_bound − noise`), or
//!    `max |i2|` exceeds the declared I_max by more than `i_tol_rel`.
//! 2. `inconclusive` — the bound was not solved, or the measurements could not be made.
//! 3. `control_deficiency` — the dip is deeper than the bound's by more than the tolerance
//!    (`dip > (1 + tol)·dip_bound + noise`), or a dip exists although `I_max ≥ I_mono`, or
//!    the response does not return to P_pre (no settling, loss of synchronism), or it enters
//!    momentary cessation.
//! 4. `insufficient_margin` — a Phase-2 dip exists (`dip > noise`, the criterion of I_mono),
//!    `I_max < I_mono` (or no I_mono exists), and the dip is within the tolerance of the bound's.
//! 5. `physical_limitation` — no Phase-2 dip, the initial excursion matches the
//!    Proposition-1 prediction within the tolerance (after the declared filter), some criterion
//!    failed, every failed criterion is one the geometric dip alone can fail
//!    (`opposing_direction`, `rise_time`), and `d(t) ≥ −noise` after the initial window.
//! 6. `control_deficiency` (late) — a pack criterion failed that neither a current limit
//!    below I_mono nor the geometric dip explains.
//! 7. `compliant` — no Phase-2 dip and every applicable criterion passes (an initial geometric
//!    dip that the pack exempts is reported and explained, not held against the test).
//!
//! `noise` is the bound's `dip_tol_pu` widened by the trace's own pre-jump ripple.
//!
//! Caveat stated in every report: the OCP minimises voltage-tracking error; its P_min is the
//! best dip among controllers with that GFM objective, not among all controllers. A shallower
//! measured dip is therefore flagged as inconsistent with the declaration, not proven impossible.

use crate::mono::{status_or_unsolved, MonoStatus};
use crate::rules::{CriterionResult, Metric, Outcome};
use serde::Serialize;

/// The six classes (JSON names are snake_case).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// The data beat the physical bound or exceed the declared current.
    DataInconsistent,
    /// The verdict could not be formed.
    Inconclusive,
    /// The response is worse than the bound allows, or does not recover.
    ControlDeficiency,
    /// The dip is the physical one of a current limit below I_mono.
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

/// Everything the classification looks at (pu unless named).
#[derive(Debug, Clone, Serialize)]
pub struct Evidence {
    /// Declared I_max.
    pub i_max_declared_pu: f64,
    /// I_mono for these conditions; `None` when none exists or none is needed.
    pub i_mono_pu: Option<f64>,
    /// Status of the I_mono search; `None` when an OCP of the search was not solved.
    pub i_mono_status: Option<MonoStatus>,
    /// Measured Phase-2 dip depth (≥ 0).
    pub dip_measured_pu: f64,
    /// The bound's Phase-2 dip depth at the declared I_max (≥ 0); `None` when unsolved.
    pub dip_bound_pu: Option<f64>,
    /// Whether the bound has a limiting phase at all.
    pub limiting_phase: bool,
    /// Predicted non-opposing initial excursion after the declared filter (≥ 0).
    pub geometric_dip_predicted_pu: f64,
    /// Measured non-opposing initial excursion (≥ 0).
    pub geometric_dip_measured_pu: f64,
    /// Largest opposing-direction violation after the initial window (≥ 0).
    pub late_non_opposing_pu: f64,
    /// Largest |i2| after the jump.
    pub i2_max_pu: f64,
    /// P returns to P_pre and settles.
    pub settles: bool,
    /// Momentary cessation observed.
    pub momentary_cessation: bool,
    /// Noise level: a dip deeper than this counts.
    pub noise_pu: f64,
    /// Relative tolerance on the dip vs the bound (pack; default 0.15).
    pub tol_rel: f64,
    /// Relative tolerance on |i2| vs the declared I_max. Default 0.02.
    pub i_tol_rel: f64,
}

/// A class with the sentences that decided it.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// The class.
    pub class: Class,
    /// Why, in order, with the numbers.
    pub reasons: Vec<String>,
}

/// Classifies. `bound_error` / `measure_error` carry why a part could not be computed.
pub fn classify(e: &Evidence, criteria: &[CriterionResult], bound_error: Option<&str>) -> Verdict {
    let mut reasons = Vec::new();
    let v = |class, reasons| Verdict { class, reasons };
    if let Some(db) = e.dip_bound_pu.filter(|&d| d > e.noise_pu) {
        if e.dip_measured_pu < (1.0 - e.tol_rel) * db - e.noise_pu {
            reasons.push(format!("the measured Phase-2 dip {:.4} pu is shallower than the bound's {:.4} pu at I_max = {:.3} pu by more than {:.0} %: the declaration or the data is wrong", e.dip_measured_pu, db, e.i_max_declared_pu, 100.0 * e.tol_rel));
            return v(Class::DataInconsistent, reasons);
        }
    }
    if e.i2_max_pu > e.i_max_declared_pu * (1.0 + e.i_tol_rel) {
        reasons.push(format!(
            "max |i2| = {:.4} pu exceeds the declared I_max = {:.3} pu by more than {:.0} %",
            e.i2_max_pu,
            e.i_max_declared_pu,
            100.0 * e.i_tol_rel
        ));
        return v(Class::DataInconsistent, reasons);
    }
    if let Some(err) = bound_error {
        reasons.push(format!("the bound could not be computed: {err}"));
        return v(Class::Inconclusive, reasons);
    }
    let dip = e.dip_measured_pu > e.noise_pu;
    let db = e.dip_bound_pu.unwrap_or(0.0);
    let above_mono = match (e.i_mono_status, e.i_mono_pu) {
        (Some(MonoStatus::Found), Some(m)) => e.i_max_declared_pu >= m,
        (Some(MonoStatus::NotNeeded | MonoStatus::NoLimitingPhase), _) => true,
        _ => false,
    };
    let i_mono_text = || {
        e.i_mono_pu
            .map_or(status_or_unsolved(e.i_mono_status).to_string(), |m| {
                format!("{m:.3} pu")
            })
    };
    if dip && e.dip_measured_pu > (1.0 + e.tol_rel) * db + e.noise_pu {
        reasons.push(format!(
            "the Phase-2 dip {:.4} pu is deeper than the bound's {:.4} pu by more than {:.0} %",
            e.dip_measured_pu,
            db,
            100.0 * e.tol_rel
        ));
        return v(Class::ControlDeficiency, reasons);
    }
    if dip && above_mono {
        reasons.push(format!("a Phase-2 dip of {:.4} pu exists although I_max = {:.3} pu ≥ I_mono ({}): the optimum has none", e.dip_measured_pu, e.i_max_declared_pu, i_mono_text()));
        return v(Class::ControlDeficiency, reasons);
    }
    if !e.settles {
        reasons.push("P_poi does not return to and settle at P_pre within the trace (no return / loss of synchronism)".into());
        return v(Class::ControlDeficiency, reasons);
    }
    if e.momentary_cessation {
        reasons.push("|i2| collapses after the jump: momentary cessation".into());
        return v(Class::ControlDeficiency, reasons);
    }
    if dip {
        reasons.push(format!("a Phase-2 dip of {:.4} pu is within {:.0} % of the bound's {:.4} pu, and I_max = {:.3} pu is below I_mono ({}): the inverter is near the physical limit; the remedy is current capability ≥ I_mono", e.dip_measured_pu, 100.0 * e.tol_rel, db, e.i_max_declared_pu, i_mono_text()));
        return v(Class::InsufficientMargin, reasons);
    }
    let failed: Vec<&CriterionResult> = criteria
        .iter()
        .filter(|c| c.result == Outcome::Fail)
        .collect();
    let geometric = e.geometric_dip_measured_pu > e.noise_pu
        && (e.geometric_dip_measured_pu - e.geometric_dip_predicted_pu).abs()
            <= e.tol_rel * e.geometric_dip_predicted_pu + e.noise_pu;
    let only_geometric = failed
        .iter()
        .all(|c| matches!(c.metric, Metric::OpposingDirection | Metric::RiseTime));
    if !failed.is_empty() && geometric && only_geometric && e.late_non_opposing_pu <= e.noise_pu {
        reasons.push(format!("only the Proposition-1 geometric dip fails ({}): measured {:.4} pu vs predicted {:.4} pu; physics, not control — the criterion should exempt the initial sub-cycle transient", failed.iter().map(|c| c.id.as_str()).collect::<Vec<_>>().join(", "), e.geometric_dip_measured_pu, e.geometric_dip_predicted_pu));
        return v(Class::PhysicalLimitation, reasons);
    }
    if !failed.is_empty() {
        reasons.push(format!("no Phase-2 dip, yet criteria fail that neither the current limit nor the geometric dip explains: {}", failed.iter().map(|c| c.id.as_str()).collect::<Vec<_>>().join(", ")));
        return v(Class::ControlDeficiency, reasons);
    }
    reasons.push("no Phase-2 dip and every applicable criterion passes".to_string());
    if e.geometric_dip_measured_pu > e.noise_pu {
        reasons.push(format!("the initial excursion of {:.4} pu is the Proposition-1 geometric dip (predicted {:.4} pu): reported, not held against the test", e.geometric_dip_measured_pu, e.geometric_dip_predicted_pu));
    }
    v(Class::Compliant, reasons)
}
