//! What one check produces: the [`CheckReport`] (the JSON report is this struct, keys fixed by
//! [`FIXED_KEYS`] and `docs/report-schema.md`), its parts, and the exit policy. Statuses stay
//! typed here; they become strings only in serde's and the report's hands.

use super::*;
pub use crate::variation::Band;

/// JSON report schema version (bump on any key change).
pub const SCHEMA_VERSION: &str = "gfmcheck.report/1";

/// Top-level JSON keys scripts depend on (`docs/report-schema.md`).
pub const FIXED_KEYS: &[&str] = &[
    "class",
    "i_max_declared_pu",
    "i_mono_pu",
    "dip_measured_pu",
    "dip_bound_pu",
    "geometric_dip_predicted_pu",
    "geometric_dip_measured_pu",
    "p_pre_pu",
    "criteria",
    "robustness",
    "traceability",
    "schema_version",
    "consistency",
    "i_max_equivalent_pu",
    "i_mono_measured_pu",
    "findings",
    "case_check",
];

/// The bound at the declared I_max, as the report needs it.
#[derive(Debug, Clone, Serialize)]
pub struct BoundSummary {
    /// Whether there is a Phase 2 to bound.
    pub status: BoundStatus,
    /// Clarabel status (`Solved`/`AlmostSolved`) when solved.
    pub solver_status: Option<SolveStatus>,
    /// Interior-point iterations.
    pub iterations: Option<u32>,
    /// t_lim of the frozen response (s after the jump).
    pub t_lim_s: Option<f64>,
    /// P_poi(0−) of the declared conditions (pu).
    pub p_pre_pu: f64,
    /// P_min^ph2 at the declared I_max (pu).
    pub p_min_ph2_pu: Option<f64>,
    /// Window of P_min (s after the jump).
    pub window_s: (f64, f64),
    /// Notes of the bound.
    pub notes: Vec<String>,
}

/// Whether the declared test has a current-limiting phase for the bound to solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundStatus {
    /// The Phase-2 OCP was solved at the declared I_max.
    Solved,
    /// The frozen-voltage current never reaches I_th: no Phase 2, no bound dip.
    NoLimitingPhase,
}

impl std::fmt::Display for BoundStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Solved => "solved",
            Self::NoLimitingPhase => "no_limiting_phase",
        })
    }
}

fn unsolved_when_none<S: serde::Serializer>(
    s: &Option<MonoStatus>,
    out: S,
) -> std::result::Result<S::Ok, S::Error> {
    out.serialize_str(crate::mono::status_or_unsolved(*s))
}

/// One robustness variation and its outcome.
#[derive(Debug, Clone, Serialize)]
pub struct Variation {
    /// What was changed (the flag and value, or `SCR × f`).
    pub variation: String,
    /// Whether the variation is physical for the declared plant (e.g. `rate-anchor off` is
    /// not with an LC filter: vc is then a capacitor voltage and cannot jump).
    pub physical: bool,
    /// The class under it (`inconclusive` when its bound could not be solved).
    pub class: Class,
    /// The paper's I_mono under it.
    pub i_mono_pu: Option<f64>,
    /// The I_mono the class uses under it (measured when the trace is filtered).
    pub i_mono_used_pu: Option<f64>,
}

/// How robust the class is.
#[derive(Debug, Clone, Serialize)]
pub struct Robustness {
    /// Whether every physical variation gives the same class.
    pub class_stable: bool,
    /// I_mono's band.
    pub band: Band,
    /// The variations (non-physical ones labelled, and excluded from the band and stability).
    pub variations: Vec<Variation>,
}

/// What the report prints about where the numbers came from.
#[derive(Debug, Clone, Serialize)]
pub struct Traceability {
    /// gfmcheck version.
    pub gfmcheck_version: String,
    /// Git commit of the build (`unknown` outside a checkout).
    pub git_commit: String,
    /// Input files and their SHA-256.
    pub inputs: Vec<(String, String)>,
    /// Rule pack id.
    pub pack_id: String,
    /// Rule pack version.
    pub pack_version: String,
    /// Where the pack came from.
    pub pack_source: String,
    /// Solver status at the declared I_max.
    pub solver_status: Option<SolveStatus>,
    /// Solver iterations at the declared I_max.
    pub solver_iterations: Option<u32>,
}

/// Series for the plots (trace time relative to the jump).
#[derive(Debug, Clone, Serialize)]
pub struct Series {
    /// Measured time after the jump (s).
    pub t_s: Vec<f64>,
    /// Measured P_poi (pu).
    pub p_poi_pu: Vec<f64>,
    /// Measured |i2| (pu); empty for a power-only trace.
    pub i2_pu: Vec<f64>,
    /// Bound trajectory time after the jump (s).
    pub bound_t_s: Vec<f64>,
    /// Bound P_poi (pu), shifted so that its P_pre equals the measured P_pre.
    pub bound_p_poi_pu: Vec<f64>,
    /// Bound |i2| (pu).
    pub bound_i2_pu: Vec<f64>,
}

/// Wall time of a check's stages (s); never serialised (a report does not depend on it).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Reading and mapping the trace.
    pub read_s: f64,
    /// The optimum, the I_mono searches, the equivalent current and the robustness study.
    pub bound_s: f64,
    /// Everything else: measurements, cross-checks, criteria, classification.
    pub classify_s: f64,
}

/// The result of one check: the JSON report is this struct.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// Report schema.
    pub schema_version: &'static str,
    /// The class.
    pub class: Class,
    /// Why.
    pub reasons: Vec<String>,
    /// Declared I_max (pu).
    pub i_max_declared_pu: f64,
    /// I_mono for these conditions (pu).
    pub i_mono_pu: Option<f64>,
    /// Status of the I_mono search.
    #[serde(serialize_with = "unsolved_when_none")]
    pub i_mono_status: Option<MonoStatus>,
    /// I_mono as the test measures it: the optimum through the declared filter, sampled
    /// like the trace (pu). The class uses it when the trace is filtered.
    pub i_mono_measured_pu: Option<f64>,
    /// The trace's equivalent current: the I_max at which the GFM-optimal inverter, read like
    /// the trace, dips exactly as deep (pu).
    pub i_max_equivalent_pu: Option<f64>,
    /// How the equivalent current was found, and its tolerance.
    pub equivalent: Option<Equivalent>,
    /// Margin `I_mono − I_max` (pu; positive: below the mandate), on the I_mono the class uses.
    pub margin_pu: Option<f64>,
    /// Declaration-vs-trace cross-checks.
    pub consistency: Vec<Consistency>,
    /// Named findings beside the class (e.g. `beats_gfm_optimum`).
    pub findings: Vec<Finding>,
    /// How the operating point of the bound was taken (declared, or measured P and Q).
    pub operating_point: String,
    /// Measured Phase-2 dip (pu).
    pub dip_measured_pu: Option<f64>,
    /// Bound Phase-2 dip at the declared I_max (pu).
    pub dip_bound_pu: Option<f64>,
    /// Predicted geometric dip after the declared filter (pu).
    pub geometric_dip_predicted_pu: f64,
    /// Measured geometric dip (pu).
    pub geometric_dip_measured_pu: Option<f64>,
    /// Measured P_pre (pu).
    pub p_pre_pu: Option<f64>,
    /// Proposition 1 for the declared conditions (unfiltered, exact).
    pub proposition1: Dip,
    /// Criteria results.
    pub criteria: Vec<CriterionResult>,
    /// Robustness of the class.
    pub robustness: Robustness,
    /// Traceability.
    pub traceability: Traceability,
    /// The measurements (absent when inconclusive before measuring).
    pub measurements: Option<Measurements>,
    /// The bound at the declared I_max.
    pub bound: Option<BoundSummary>,
    /// Declared conditions; serialised with `dtheta_deg` before `dtheta_rad`.
    #[serde(serialize_with = "with_degrees")]
    pub conditions: TestConditions,
    /// The first-order filter applied to (or declared for) the trace's P_poi (ms); the
    /// optimum is read through the same one. `None`: unfiltered.
    pub filter_ms: Option<f64>,
    /// Bound conventions used.
    pub conventions: BoundSettings,
    /// Channel choices and conversions.
    pub provenance: Vec<String>,
    /// Trace warnings, then the pack's warnings about the declared test conditions.
    pub trace_warnings: Vec<String>,
    /// The declared test against the pack's case list.
    pub case_check: crate::rules::CaseCheck,
    /// The solved points of the P_min^ph2(I_max) curve (for the report's plot).
    pub dip_curve: Vec<CurvePoint>,
    /// Plot series.
    #[serde(skip)]
    pub series: Option<Series>,
    /// How long the stages took (not part of the report).
    #[serde(skip)]
    pub timings: StageTimes,
}

impl Default for Robustness {
    fn default() -> Self {
        Self {
            class_stable: true,
            band: Band::default(),
            variations: Vec::new(),
        }
    }
}

/// The conditions with the jump also in degrees (`dtheta_deg`), for readers of the JSON.
fn with_degrees<S: serde::Serializer>(
    c: &TestConditions,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct WithDegrees<'a> {
        dtheta_deg: f64,
        #[serde(flatten)]
        conditions: &'a TestConditions,
    }
    WithDegrees {
        dtheta_deg: c.dtheta_rad.to_degrees(),
        conditions: c,
    }
    .serialize(s)
}

impl CheckReport {
    /// Process exit code: 0 no finding against the unit (`compliant` with no failed
    /// criterion, or `physical_limitation`: its only misses are the Proposition-1 geometric
    /// dip, physics and never a failure of the unit; the missed criteria stay in the report);
    /// 1 a finding; 3 inconclusive.
    pub fn exit_code(&self) -> u8 {
        let failed = self
            .criteria
            .iter()
            .any(|c| c.result == crate::rules::Outcome::Fail);
        match self.class {
            Class::Inconclusive => 3,
            Class::PhysicalLimitation => 0,
            Class::Compliant if !failed => 0,
            _ => 1,
        }
    }
}
