//! The TOML document of a rule pack (`schema = "gfmcheck.rulepack/1"`), as serde reads it:
//! pack metadata and sources, the test it describes, measurement settings, `[[criteria]]`
//! with applicability ([`When`]), consequence ([`OnFail`]) and source status, and
//! `[classification]`. Every table denies unknown keys. Range checks beyond types are
//! `validate`'s; metric parameters are typed in `metric`.

use super::*;
pub use crate::conditions::MeasurementPoint;

/// Sign of the jump for [`When::sign`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sign {
    /// `Δθ < 0` (the grid angle steps back; P must rise).
    Neg,
    /// `Δθ > 0`.
    Pos,
}

/// When a criterion applies; every key present must hold, an absent key matches anything.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct When {
    /// Declared pre-disturbance P (pu), [`Context::p_pre_pu`].
    pub p_pre_pu: Option<Range>,
    /// `|Δθ|` (deg).
    pub abs_delta_theta_deg: Option<Range>,
    /// The test reached the current limit ([`Context::current_limited`]).
    pub current_limited: Option<bool>,
    /// Sign of the jump.
    pub sign: Option<Sign>,
}

impl When {
    /// `None` when the criterion applies to `ctx`, otherwise why not.
    pub fn excludes(&self, ctx: &Context) -> Option<String> {
        if let Some(r) = self.p_pre_pu.filter(|r| !r.contains(ctx.p_pre_pu)) {
            return Some(format!(
                "applies for P_pre in {} pu; the test has {} pu",
                r.text(),
                num(ctx.p_pre_pu)
            ));
        }
        let abs = ctx.dtheta_deg.abs();
        if let Some(r) = self.abs_delta_theta_deg.filter(|r| !r.contains(abs)) {
            return Some(format!(
                "applies for |Δθ| in {} deg; the test has {}°",
                r.text(),
                num(abs)
            ));
        }
        let limited = ctx.current_limited;
        if let Some(want) = self
            .current_limited
            .filter(|&w| limited.is_some_and(|l| l != w))
        {
            let what = if want {
                "current-limited"
            } else {
                "not current-limited"
            };
            return Some(format!("applies only when the test is {what}"));
        }
        match self.sign {
            Some(Sign::Neg) if ctx.dtheta_deg >= 0.0 => {
                Some("applies to negative jumps only".into())
            }
            Some(Sign::Pos) if ctx.dtheta_deg <= 0.0 => {
                Some("applies to positive jumps only".into())
            }
            _ => None,
        }
    }

    /// When the criterion is keyed on the current limit and the test cannot say whether it
    /// reached it (no |i2|, or no declared I_max): why, so that a miss is `inconclusive`.
    pub fn undecided(&self, ctx: &Context) -> Option<String> {
        (self.current_limited.is_some() && ctx.current_limited.is_none()).then(|| {
            "applies only when the test is (or is not) current-limited, and without |i2| or a \
             declared I_max it cannot be told whether the test reached I_max"
                .to_string()
        })
    }
}

/// What a criterion that is not met does to its result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnFail {
    /// Result `fail` (default).
    #[default]
    Fail,
    /// Result `warn`.
    Warn,
    /// Result `warn` with severity `info`: shown, but never part of a verdict
    /// ([`RulePack::classify`] ignores it).
    Info,
}

impl OnFail {
    /// The value as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            OnFail::Fail => "fail",
            OnFail::Warn => "warn",
            OnFail::Info => "info",
        }
    }

    pub(super) fn outcome(self) -> Outcome {
        match self {
            OnFail::Fail => Outcome::Fail,
            OnFail::Warn | OnFail::Info => Outcome::Warn,
        }
    }
}

/// How a threshold is traced to its source (printed beside each result; `rules show` lists it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceStatus {
    /// The code's text was read and `quote` is its wording. Requires a source with
    /// `read = true` and a non-empty `quote`.
    Verbatim,
    /// The code's text was read; the criterion restates it in other words (`quote` may hold the
    /// nearest wording). Requires a source with `read = true`.
    Paraphrase,
    /// gfmcheck's reading: the code gives no number or no definition (say so in `note`).
    Interpretation,
    /// Only a third-party summary of the code was read (the paper's summary included).
    Secondary,
    /// No text was found for this threshold.
    Unverified,
}

impl SourceStatus {
    /// The status as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            SourceStatus::Verbatim => "verbatim",
            SourceStatus::Paraphrase => "paraphrase",
            SourceStatus::Interpretation => "interpretation",
            SourceStatus::Secondary => "secondary",
            SourceStatus::Unverified => "unverified",
        }
    }

    /// What a miss does when the criterion gives no `on_fail`: `warn` for `secondary` and
    /// `unverified` thresholds (no text read to hold a test to), `fail` otherwise.
    pub fn default_on_fail(self) -> OnFail {
        match self {
            SourceStatus::Secondary | SourceStatus::Unverified => OnFail::Warn,
            _ => OnFail::Fail,
        }
    }
}

impl fmt::Display for SourceStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Maturity of a pack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Numbers not all checked against the official text.
    Draft,
    /// Every threshold checked against the official text.
    Verified,
    /// The code revision has been replaced.
    Superseded,
}

impl Status {
    /// The status as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Draft => "draft",
            Status::Verified => "verified",
            Status::Superseded => "superseded",
        }
    }
}

/// Power base of the pack's `pu`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PowerBase {
    /// Rated active power (MW).
    RatedActivePower,
    /// Rated apparent power (MVA, `Snom`).
    RatedApparentPower,
}

/// A document a pack cites.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// Id used by `criteria.source`.
    pub id: String,
    /// Title.
    pub title: String,
    /// Where to get it (may be empty).
    #[serde(default)]
    pub url: String,
    /// Section/page.
    #[serde(default)]
    pub locator: String,
    /// The pack author read the text itself (required for `status = "verbatim"` and
    /// `"paraphrase"`).
    pub read: bool,
    /// Revision, edition or commit of the document that was read.
    #[serde(default)]
    pub revision: String,
    /// Date of that revision (ISO 8601, as precise as known).
    #[serde(default)]
    pub date: String,
    /// Free text.
    #[serde(default)]
    pub note: String,
}

/// `[pack]`: identity of the pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackInfo {
    /// Id (`[a-z0-9._-]+`); a shipped pack's id is its file stem.
    pub id: String,
    /// Human name.
    pub name: String,
    /// Pack version (semver of the pack, not of the code).
    pub version: String,
    /// The one document (code, specification or tool) the pack transcribes.
    pub code_document: String,
    /// Its revision, edition or commit: one version per pack.
    pub code_revision: String,
    /// Date of that revision (ISO 8601, as precise as known).
    pub code_date: String,
    /// Maturity.
    pub status: Status,
    /// Nominal frequency the code assumes (Hz); converts `cycle` at load-time checks.
    pub nominal_frequency_hz: f64,
    /// Power base of `pu`.
    pub power_base: PowerBase,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Cited documents.
    #[serde(default)]
    pub sources: Vec<Source>,
}

/// Relative tolerances on the declared network.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkTolerance {
    /// Allowed relative SCR deviation.
    pub scr_rel: Option<f64>,
    /// Allowed relative X/R deviation.
    pub x_over_r_rel: Option<f64>,
}

/// `[test_network]`: the network the code prescribes (all optional).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestNetwork {
    /// Short-circuit ratio.
    pub scr: Option<f64>,
    /// X/R of the grid impedance.
    pub x_over_r: Option<f64>,
    /// Where the criteria are measured.
    pub measurement_point: Option<MeasurementPoint>,
    /// Tolerances on `scr`, `x_over_r`.
    pub tolerance: Option<NetworkTolerance>,
}

/// `[operating_point]`: the pre-disturbance point the code prescribes (pu ranges).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// Active power (pu).
    pub p_pre_pu: Option<Range>,
    /// Reactive power (pu).
    pub q_pre_pu: Option<Range>,
    /// Voltage (pu).
    pub v_pre_pu: Option<Range>,
}

/// A case's pre-disturbance P: a value (± `[consistency] p_pre_pu`) or a range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CaseP {
    /// `p_pre_pu = 0.5`.
    Value(f64),
    /// `p_pre_pu = { max = 0.5 }`.
    Range(Range),
}

/// `[[cases]]`: one part of the code's test sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Id.
    pub id: String,
    /// Pre-disturbance P of this case (pu), when it differs from `[operating_point]`.
    pub p_pre_pu: Option<CaseP>,
    /// Jumps in sequence (deg, signed). Exactly one of this and `delta_theta_xtot` is given.
    #[serde(default)]
    pub delta_theta_deg: Vec<f64>,
    /// Jumps in sequence as signed multiples k of X_tot: `Δθ = k·(Xeff + 1/SCR)` rad, with
    /// the unit's declared Xeff and the case's SCR (RTE DyCoV's `DeltaPhase = k*(Xeff+Xgrid)`).
    #[serde(default)]
    pub delta_theta_xtot: Vec<f64>,
    /// Time between jumps (s).
    pub spacing_s: Option<f64>,
    /// SCR of this case, when it differs from `[test_network]`.
    pub scr: Option<f64>,
    /// X/R of this case, when it differs from `[test_network]`.
    pub x_over_r: Option<f64>,
    /// Measurement point of this case, when it differs from `[test_network]`.
    pub measurement_point: Option<MeasurementPoint>,
    /// The unit's Xeff (pu) the case prescribes (RTE DyCoV @1c548a69 fixes it in the PCS);
    /// compared with the declared `[unit] xeff_pu`, never used in place of it.
    pub xeff_pu: Option<f64>,
    /// Free text.
    #[serde(default)]
    pub note: String,
}

/// The power channel the metrics read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PSignal {
    /// P at the POI (pu), as mapped by src/mapping.rs.
    PPoiPu,
}

/// The current channel the metrics read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ISignal {
    /// |i2| (pu), as mapped by src/mapping.rs.
    I2Pu,
}

/// How the jump instant is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum T0Mode {
    /// The declared jump time.
    Declared,
    /// Detected from the grid-angle channel.
    Detect,
}

/// Measurement filter kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// No filter.
    None,
    /// First-order low-pass with `tau_s`.
    Lowpass1,
}

/// `filter = { kind, tau_s }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Filter {
    /// Kind.
    pub kind: FilterKind,
    /// Time constant (s), required for `lowpass1`.
    pub tau_s: Option<f64>,
}

/// `[measurement]`: how the pack wants the trace measured (see [`MeasureOverrides`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Power channel.
    pub p_signal: Option<PSignal>,
    /// Current channel.
    pub i_signal: Option<ISignal>,
    /// Jump instant.
    pub t0: Option<T0Mode>,
    /// Pre-window `[a, b]` relative to t0 (s); `b` must be 0 (src/measure.rs ends it at t0).
    pub pre_window_s: Option<[f64; 2]>,
    /// Filter applied before measuring.
    pub filter: Option<Filter>,
    /// EMT delay (s): the envelope metric's default `emt_delay`.
    pub emt_delay_s: Option<f64>,
}

/// How the current-limited state is decided ([`RulePack::current_limited`]).
///
/// The codes relax their criteria when the inverter "reaches its current limit", i.e. the
/// declared I_max. Reaching the limiter threshold I_th alone is not that; the two values that
/// keyed on it (`declared`, `either`) are refused at load time with that reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Detection {
    /// |i2| ≥ `fraction`·I_max (declared) for ≥ `min_duration_s` (the only accepted value).
    #[default]
    IFraction,
    /// Refused: keyed on I_th (`Measurements::t_lim_s`).
    Declared,
    /// Refused: I_th or the fraction of I_max.
    Either,
}

/// `[current_limit]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentLimit {
    /// Detection rule (default and only accepted value `i_fraction`).
    #[serde(default)]
    pub detection: Detection,
    /// Fraction of I_max for `i_fraction` (default 0.98).
    #[serde(default = "default_fraction")]
    pub fraction: f64,
    /// Minimum time above it (s, default 0.002).
    #[serde(default = "default_min_duration")]
    pub min_duration_s: f64,
}

pub(super) fn default_fraction() -> f64 {
    0.98
}

pub(super) fn default_min_duration() -> f64 {
    0.002
}

impl Default for CurrentLimit {
    fn default() -> Self {
        Self {
            detection: Detection::IFraction,
            fraction: default_fraction(),
            min_duration_s: default_min_duration(),
        }
    }
}

/// `[classification]`: verdict classes from criterion outcomes ([`RulePack::classify`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Classification {
    /// Relative tolerance of the measured geometric dip against its prediction (default 0.15).
    pub tolerance_rel: Option<f64>,
    /// Criteria whose miss means the data or the declaration is wrong (checked first).
    #[serde(default)]
    pub data_inconsistent: Vec<String>,
    /// Criteria whose miss means a control deficiency (checked second).
    #[serde(default)]
    pub control_deficiency: Vec<String>,
    /// Criteria whose miss means insufficient current margin (checked third).
    #[serde(default)]
    pub insufficient_margin: Vec<String>,
}

impl Classification {
    /// The class a criterion's miss (`fail`, or `warn` not `info`) maps to, if listed; the
    /// first list in the fixed order `data_inconsistent`, `control_deficiency`,
    /// `insufficient_margin`.
    pub fn class_of(&self, id: &str) -> Option<&'static str> {
        [
            ("data_inconsistent", &self.data_inconsistent),
            ("control_deficiency", &self.control_deficiency),
            ("insufficient_margin", &self.insufficient_margin),
        ]
        .into_iter()
        .find(|(_, ids)| ids.iter().any(|x| x == id))
        .map(|(name, _)| name)
    }
}

/// `[consistency]`: tolerances of the declaration-vs-trace cross-checks and of the
/// equivalent current (`docs/verdicts.md`). Every key has a default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConsistencyTolerances {
    /// Declared vs measured pre-jump P_poi (pu). Default 0.05.
    pub p_pre_pu: f64,
    /// Declared vs measured pre-jump Q_poi (pu), when Q is mapped. Default 0.05.
    pub q_pre_pu: f64,
    /// Declared vs measured pre-jump |v_poi| (pu), when V is mapped. Default 0.02.
    pub v_poi_pu: f64,
    /// Declared vs detected jump instant (s), at least two sample steps. Default 0.001.
    pub jump_time_s: f64,
    /// Declared Δθ vs the jump angle the trace shows: the settled shift of the POI voltage's
    /// angle, when the phase voltages are mapped, or Phase 1 of P_poi and |i2| read together
    /// (degrees); a reading uncertain by more than half this is not evaluated. Default 2.
    pub jump_angle_deg: f64,
    /// How far the trace's least-squares scale on the predicted frozen-voltage response may
    /// be from 1 over Phase 1 (plus the noise relative to the prediction). Default 0.25.
    pub initial_excursion_rel: f64,
    /// |i2| above the declared I_max, or a current plateau below it (pu). Default 0.02.
    pub i_max_pu: f64,
    /// Equivalent current vs declared I_max (pu), before the noise widening. Default 0.02.
    pub i_eq_pu: f64,
    /// Samples the trace must have in the predicted geometric-dip window. Default 3 (the dip
    /// lasts well under a millisecond at high SCR, so a 100 µs export resolves it with a few).
    pub geometric_samples: usize,
    /// Largest source reactance gfmcheck infers when none is declared (pu): the initial
    /// excursion is then matched by a stiff voltage behind some reactance in `[0, this]`.
    /// Default 0.4 (the top of the REGFM models' Xe range, 0.04–0.40 pu).
    pub source_x_max_pu: f64,
    /// Longest sample step allowed between the jump and the Phase-2 window's end (ms,
    /// absolute): a gap, or a coarse export, hides the dip. Default 1.
    pub max_step_ms: f64,
    /// Longest sample step allowed after the Phase-2 window's end to the trace's end (ms,
    /// absolute): a hole there hides the return and the settling the criteria read, while
    /// the slower response there bears a coarser export. Default 20.
    pub max_tail_step_ms: f64,
    /// Declared grid impedance vs the one the POI phase voltages and currents show, relative
    /// to the declared |Zg| (complex difference). Default 0.05 (SCR 3 declared for SCR 3.2
    /// passes; SCR 4, or X/R 3 for 6, fails).
    pub grid_impedance_rel: f64,
}

impl Default for ConsistencyTolerances {
    fn default() -> Self {
        Self {
            p_pre_pu: 0.05,
            q_pre_pu: 0.05,
            v_poi_pu: 0.02,
            jump_time_s: 1e-3,
            jump_angle_deg: 2.0,
            initial_excursion_rel: 0.25,
            i_max_pu: 0.02,
            i_eq_pu: 0.02,
            geometric_samples: 3,
            source_x_max_pu: 0.4,
            max_step_ms: 1.0,
            max_tail_step_ms: 20.0,
            grid_impedance_rel: 0.05,
        }
    }
}

/// `[[criteria]]`: one acceptance criterion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// Id (unique in the pack).
    pub id: String,
    /// Metric.
    pub metric: Metric,
    /// Acceptance bounds (required for metrics with a value, forbidden otherwise).
    pub threshold: Option<Threshold>,
    /// Applicability (absent: always).
    #[serde(default)]
    pub when: When,
    /// Metric-specific parameters (`rules/README.md`).
    #[serde(default)]
    pub params: toml::Table,
    /// What a miss does (default: [`SourceStatus::default_on_fail`]).
    pub on_fail: Option<OnFail>,
    /// How the threshold is traced to its source.
    pub status: SourceStatus,
    /// Id of a `[[pack.sources]]` entry.
    pub source: String,
    /// Section/page in the source.
    #[serde(default)]
    pub locator: String,
    /// The source's words (verbatim for `status = "verbatim"`).
    #[serde(default)]
    pub quote: String,
    /// Free text (printed with the result).
    #[serde(default)]
    pub note: String,
}

impl Criterion {
    /// What a miss does: `on_fail`, or the status's default.
    pub fn on_fail(&self) -> OnFail {
        self.on_fail.unwrap_or(self.status.default_on_fail())
    }
}

/// The whole TOML document of a pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackFile {
    /// Schema version, [`SCHEMA`].
    pub schema: String,
    /// `[pack]`.
    pub pack: PackInfo,
    /// `[test_network]`.
    #[serde(default)]
    pub test_network: TestNetwork,
    /// `[operating_point]`.
    #[serde(default)]
    pub operating_point: OperatingPoint,
    /// `[[cases]]`.
    #[serde(default)]
    pub cases: Vec<Case>,
    /// `[measurement]`.
    #[serde(default)]
    pub measurement: Measurement,
    /// `[current_limit]`.
    #[serde(default)]
    pub current_limit: CurrentLimit,
    /// `[[criteria]]`.
    #[serde(default)]
    pub criteria: Vec<Criterion>,
    /// `[consistency]`.
    #[serde(default)]
    pub consistency: ConsistencyTolerances,
    /// `[classification]`.
    #[serde(default)]
    pub classification: Classification,
}
