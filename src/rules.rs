//! Grid-code rule packs (`schema = "gfmcheck.rulepack/1"`) and their evaluator.
//!
//! A rule pack is one TOML file per code or test (`rules/*.toml`, documented key by key in
//! `rules/README.md`). It states the test it describes (network, operating point, jump
//! sequence), how to measure (`[measurement]`, `[current_limit]`) and a list of
//! `[[criteria]]`. Each criterion names a metric from a **closed catalogue** ([`Metric`]),
//! a threshold with a unit ([`Unit`]), when it applies ([`When`]), what a miss means
//! ([`OnFail`]) and where the threshold comes from ([`Provenance`], source, locator, quote).
//! Unknown keys, metrics, units or schema versions are load errors ([`RulesError`], naming the
//! file, the key and the line), never silently ignored.
//!
//! Inputs: pack text (a file, or a pack shipped inside the binary: [`builtin`]) and, for
//! [`RulePack::evaluate`], a [`Context`]: the [`Measurements`] of one trace (src/measure.rs,
//! whose definitions every metric uses), the declared test and the OCP bound's dip.
//! Output: one [`CriterionResult`] per criterion, in pack order, with the provenance printed
//! beside it. This module draws no overall verdict (that is the caller's, e.g. with
//! [`RulePack::classify`]) and never reads a trace itself.
//!
//! Units: `pu` (plant rating), `pu_per_deg` (scaled by `|Δθ|`), `deg`, `s`, `ms`, `cycle`
//! (`1/f_nom` of the test), `ratio`. Values are reported in `pu`, `s` or as a ratio.
//!
//! ```
//! use gfmcheck::rules::{self, RulePack};
//! let (file, text) = rules::builtin("ercot-ags-esr").expect("shipped pack");
//! let pack = RulePack::from_toml(file, text)?;
//! assert_eq!(pack.id(), "ercot-ags-esr");
//! // A typo is an error naming the key, not a silently ignored line:
//! let bad = text.replace("metric = \"rise_time\"", "metric = \"rise_tme\"");
//! let err = RulePack::from_toml("bad.toml", &bad).unwrap_err();
//! assert!(err.key.ends_with(".metric"), "{err}");
//! # Ok::<(), gfmcheck::rules::RulesError>(())
//! ```

use crate::envelope::{self, Compat, EnvelopeParams};
use crate::measure::{MeasureSpec, Measurements};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;
use std::path::Path;

/// The schema version this module reads.
pub const SCHEMA: &str = "gfmcheck.rulepack/1";
/// Id of the default pack (the paper's two-tier test).
pub const DEFAULT_PACK: &str = "two-tier";

/// Relative guard on threshold and range comparisons (so `0.02 pu/deg × 10°` meets `0.2 pu`).
const GUARD: f64 = 1e-9;

/// The packs shipped inside the binary: (id, file name, text).
const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "two-tier",
        "two-tier.toml",
        include_str!("../rules/two-tier.toml"),
    ),
    (
        "ercot-ags-esr",
        "ercot-ags-esr.toml",
        include_str!("../rules/ercot-ags-esr.toml"),
    ),
    (
        "aemo-gfm",
        "aemo-gfm.toml",
        include_str!("../rules/aemo-gfm.toml"),
    ),
    (
        "miso-bpm015",
        "miso-bpm015.toml",
        include_str!("../rules/miso-bpm015.toml"),
    ),
    (
        "rte-dycov-envelope",
        "rte-dycov-envelope.toml",
        include_str!("../rules/rte-dycov-envelope.toml"),
    ),
];

/// A shipped pack by id: `(file name, TOML text)`; `None` for an unknown id.
pub fn builtin(id: &str) -> Option<(&'static str, &'static str)> {
    BUILTIN
        .iter()
        .find(|(i, _, _)| *i == id)
        .map(|(_, file, text)| (*file, *text))
}

/// Ids of the shipped packs, default first.
pub fn builtin_list() -> Vec<&'static str> {
    BUILTIN.iter().map(|(id, _, _)| *id).collect()
}

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// A rule pack that cannot be used: what is wrong, where, and what to do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RulesError {
    /// The pack's file (or built-in name).
    pub file: String,
    /// Dotted key path of the offending entry, e.g. `criteria[2].threshold.min.unit`
    /// (array indices from 0); empty when the whole file is at fault.
    pub key: String,
    /// 1-based line of the offending entry, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub hint: String,
}

impl fmt::Display for RulesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "rule pack '{}'", self.file)?;
        if let Some(line) = self.line {
            write!(f, " line {line}")?;
        }
        if !self.key.is_empty() {
            write!(f, ", key `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)?;
        if !self.hint.is_empty() {
            write!(f, " (hint: {})", self.hint)?;
        }
        Ok(())
    }
}

impl std::error::Error for RulesError {}

// ---------------------------------------------------------------------------------------------
// Schema: the TOML document
// ---------------------------------------------------------------------------------------------

/// Unit of a [`Quantity`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Per unit on the pack's power base.
    Pu,
    /// Per unit per degree of `|Δθ|`: the threshold is `value·|Δθ|` pu.
    PuPerDeg,
    /// Degrees (reserved: no v1 metric takes an angle threshold).
    Deg,
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Cycles of the test's nominal frequency (`1/f_nom` s).
    Cycle,
    /// Dimensionless.
    Ratio,
}

impl Unit {
    /// The unit as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Pu => "pu",
            Unit::PuPerDeg => "pu_per_deg",
            Unit::Deg => "deg",
            Unit::S => "s",
            Unit::Ms => "ms",
            Unit::Cycle => "cycle",
            Unit::Ratio => "ratio",
        }
    }

    fn is_time(self) -> bool {
        matches!(self, Unit::S | Unit::Ms | Unit::Cycle)
    }
}

/// A number with its unit, `{ value = 0.02, unit = "pu_per_deg" }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quantity {
    /// The number, in `unit`.
    pub value: f64,
    /// Its unit.
    pub unit: Unit,
}

impl Quantity {
    /// The value in seconds (for time units, with `cycle = 1/f_nom_hz`); `None` otherwise.
    pub fn seconds(&self, f_nom_hz: f64) -> Option<f64> {
        match self.unit {
            Unit::S => Some(self.value),
            Unit::Ms => Some(self.value * 1e-3),
            Unit::Cycle => Some(self.value / f_nom_hz),
            _ => None,
        }
    }
}

/// Acceptance bounds of a criterion, `{ min = Quantity, max = Quantity }` (either or both,
/// inclusive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Threshold {
    /// The value must be ≥ this.
    pub min: Option<Quantity>,
    /// The value must be ≤ this.
    pub max: Option<Quantity>,
}

/// An inclusive range of plain numbers, `{ min = a, max = b }` (either may be absent).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Lower end (inclusive); absent: unbounded.
    pub min: Option<f64>,
    /// Upper end (inclusive); absent: unbounded.
    pub max: Option<f64>,
}

impl Range {
    /// `x` lies in the range (with a 1e-9 relative guard).
    pub fn contains(&self, x: f64) -> bool {
        self.min.is_none_or(|a| x >= a - GUARD * a.abs().max(1.0))
            && self.max.is_none_or(|b| x <= b + GUARD * b.abs().max(1.0))
    }

    fn text(&self) -> String {
        let lo = self.min.map_or("−∞".to_string(), num);
        let hi = self.max.map_or("∞".to_string(), num);
        format!("[{lo}, {hi}]")
    }
}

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
        if let Some(want) = self.current_limited.filter(|&w| w != ctx.current_limited) {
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
    fn outcome(self) -> Outcome {
        match self {
            OnFail::Fail => Outcome::Fail,
            OnFail::Warn | OnFail::Info => Outcome::Warn,
        }
    }
}

/// Where a threshold comes from (printed beside each result).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Provenance {
    /// The code's text was read; the quote is verbatim. Requires a source with `read = true`.
    Verbatim,
    /// A third-party summary of the code.
    Secondary,
    /// Only the paper's summary of the code.
    Paper,
    /// gfmcheck's reading: the code gives no number or no definition.
    Interpretation,
}

impl Provenance {
    /// The provenance as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            Provenance::Verbatim => "verbatim",
            Provenance::Secondary => "secondary",
            Provenance::Paper => "paper",
            Provenance::Interpretation => "interpretation",
        }
    }
}

impl fmt::Display for Provenance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The closed metric catalogue (definitions in `rules/README.md` and src/measure.rs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// P moves against the jump after the Proposition-1 exemption.
    OpposingDirection,
    /// `peak_opposing_change_pu` (pu).
    PeakOpposingChange,
    /// `rise_time_s` (s after t0).
    RiseTime,
    /// `displaced_s` (s), from the rise or from the jump.
    SustainedDisplacement,
    /// `settling_time_s` (s after t0).
    SettlesToPre,
    /// `damping_ratio`.
    DampingRatio,
    /// The plant is still connected and P returns.
    NoTrip,
    /// `min_i2_pu` stays above the cessation threshold.
    NoMomentaryCessation,
    /// `i2_max_pu` within the declared I_max (optionally: no limiting at all).
    CurrentWithinDeclaredLimit,
    /// P inside the RTE DyCoV envelope (src/envelope.rs).
    Envelope,
    /// The data do not beat the physical bound.
    OcpBoundConsistency,
    /// Measured Phase-2 dip / OCP bound dip.
    DipVsOcpBound,
}

/// Physical dimension of a metric's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dim {
    Power,
    Time,
    Ratio,
}

impl Dim {
    fn units(self) -> &'static [Unit] {
        match self {
            Dim::Power => &[Unit::Pu, Unit::PuPerDeg],
            Dim::Time => &[Unit::S, Unit::Ms, Unit::Cycle],
            Dim::Ratio => &[Unit::Ratio],
        }
    }
}

impl Metric {
    /// The metric as spelled in a pack.
    pub fn as_str(self) -> &'static str {
        match self {
            Metric::OpposingDirection => "opposing_direction",
            Metric::PeakOpposingChange => "peak_opposing_change",
            Metric::RiseTime => "rise_time",
            Metric::SustainedDisplacement => "sustained_displacement",
            Metric::SettlesToPre => "settles_to_pre",
            Metric::DampingRatio => "damping_ratio",
            Metric::NoTrip => "no_trip",
            Metric::NoMomentaryCessation => "no_momentary_cessation",
            Metric::CurrentWithinDeclaredLimit => "current_within_declared_limit",
            Metric::Envelope => "envelope",
            Metric::OcpBoundConsistency => "ocp_bound_consistency",
            Metric::DipVsOcpBound => "dip_vs_ocp_bound",
        }
    }

    /// Dimension of the threshold; `None`: the metric takes no threshold.
    fn threshold_dim(self) -> Option<Dim> {
        match self {
            Metric::PeakOpposingChange => Some(Dim::Power),
            Metric::RiseTime | Metric::SustainedDisplacement | Metric::SettlesToPre => {
                Some(Dim::Time)
            }
            Metric::DampingRatio | Metric::DipVsOcpBound => Some(Dim::Ratio),
            _ => None,
        }
    }

    /// Parameter keys the metric accepts (for error hints).
    fn param_keys(self) -> &'static str {
        match self {
            Metric::OpposingDirection => "exempt_initial, excursion_tolerance_rel",
            Metric::PeakOpposingChange => "window",
            Metric::RiseTime => "fraction, reference, exempt_initial",
            Metric::SustainedDisplacement => "band_pu, from",
            Metric::SettlesToPre => "band_pu",
            Metric::DampingRatio => "(none)",
            Metric::NoTrip => "i_min_pu, tail, require_return",
            Metric::NoMomentaryCessation => "i_min_pu, exempt_initial",
            Metric::CurrentWithinDeclaredLimit => "require_not_engaged, tolerance_pu",
            Metric::Envelope => {
                "d, h_s, xeff_pu, ratio_min, ratio_max, margin_high, margin_low, tunnel_pn_pu, \
                 tunnel_variation, p_min_pu, p_max_pu, wb_rad_s, u0_pu, ugr_pu, emt_delay, compat, \
                 dt, horizon, start_offset, tol_pu"
            }
            Metric::OcpBoundConsistency => "tolerance_pu, i_tolerance_pu",
            Metric::DipVsOcpBound => "floor_pu",
        }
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
    /// The pack author read the text itself (required for `provenance = "verbatim"`).
    pub read: bool,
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
    /// Code revision the pack transcribes.
    #[serde(default)]
    pub code_revision: String,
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

/// Measurement point of the code's criteria.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasurementPoint {
    /// Point of interconnection.
    Poi,
    /// Point of measurement.
    Pom,
    /// Grid entry point.
    Gep,
    /// Inverter terminal.
    Terminal,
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

/// `[[cases]]`: one part of the code's test sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Id.
    pub id: String,
    /// Pre-disturbance P of this case (pu), when it differs from `[operating_point]`.
    pub p_pre_pu: Option<f64>,
    /// Jumps in sequence (deg, signed).
    pub delta_theta_deg: Vec<f64>,
    /// Time between jumps (s).
    pub spacing_s: Option<f64>,
    /// SCR of this case, when it differs from `[test_network]`.
    pub scr: Option<f64>,
    /// X/R of this case, when it differs from `[test_network]`.
    pub x_over_r: Option<f64>,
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Detection {
    /// |i2| reached the declared limiter threshold I_th (`Measurements::t_lim_s` is set).
    Declared,
    /// |i2| ≥ `fraction`·I_max (declared) for ≥ `min_duration_s`.
    IFraction,
    /// Either of the two (default).
    #[default]
    Either,
}

/// `[current_limit]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentLimit {
    /// Detection rule (default `either`).
    #[serde(default)]
    pub detection: Detection,
    /// Fraction of I_max for `i_fraction` (default 0.98).
    #[serde(default = "default_fraction")]
    pub fraction: f64,
    /// Minimum time above it (s, default 0.002).
    #[serde(default = "default_min_duration")]
    pub min_duration_s: f64,
}

fn default_fraction() -> f64 {
    0.98
}

fn default_min_duration() -> f64 {
    0.002
}

impl Default for CurrentLimit {
    fn default() -> Self {
        Self {
            detection: Detection::Either,
            fraction: default_fraction(),
            min_duration_s: default_min_duration(),
        }
    }
}

/// `[classification]`: verdict classes from criterion outcomes ([`RulePack::classify`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Classification {
    /// Relative tolerance of the measured dip against the bound's (default 0.15).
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
    /// What a miss does (default `fail`).
    #[serde(default)]
    pub on_fail: OnFail,
    /// Where the threshold comes from.
    pub provenance: Provenance,
    /// Id of a `[[pack.sources]]` entry.
    pub source: String,
    /// Section/page in the source.
    #[serde(default)]
    pub locator: String,
    /// The source's words (verbatim for `provenance = "verbatim"`).
    #[serde(default)]
    pub quote: String,
    /// Free text (printed with the result).
    #[serde(default)]
    pub note: String,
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
    /// `[classification]`.
    #[serde(default)]
    pub classification: Classification,
}

// ---------------------------------------------------------------------------------------------
// Metric parameters (typed per metric; unknown keys are errors)
// ---------------------------------------------------------------------------------------------

/// Which value "90 % of the initial change" refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
enum RiseReference {
    /// `initial_change_pu`: the first local maximum after the exemption (src/measure.rs).
    #[default]
    FirstPeak,
    /// `peak_opposing_change_pu`.
    GlobalPeak,
}

/// Where the sustained displacement is counted from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
enum DisplacedFrom {
    /// From the rise time (`displaced_s` as measured).
    #[default]
    Rise,
    /// From the jump (`rise_time_s + displaced_s`).
    Jump,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct DirectionParams {
    exempt_initial: Option<Quantity>,
    excursion_tolerance_rel: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PeakParams {
    window: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RiseParams {
    fraction: Option<f64>,
    reference: Option<RiseReference>,
    exempt_initial: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SustainParams {
    band_pu: Option<f64>,
    from: Option<DisplacedFrom>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SettleParams {
    band_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct NoParams {}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TripParams {
    i_min_pu: Option<f64>,
    tail: Option<Quantity>,
    require_return: Option<bool>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CessationParams {
    i_min_pu: Option<f64>,
    exempt_initial: Option<Quantity>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitParams {
    require_not_engaged: Option<bool>,
    tolerance_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConsistencyParams {
    tolerance_pu: Option<f64>,
    i_tolerance_pu: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct DipRatioParams {
    floor_pu: Option<f64>,
}

/// Envelope semantics, as spelled in a pack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
enum CompatName {
    #[serde(rename = "physical")]
    Physical,
    #[serde(rename = "dycov-0d1f7f26")]
    Dycov0d1f7f26,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvelopeRaw {
    d: f64,
    h_s: f64,
    xeff_pu: f64,
    ratio_min: Option<f64>,
    ratio_max: Option<f64>,
    margin_high: Option<f64>,
    margin_low: Option<f64>,
    tunnel_pn_pu: Option<f64>,
    tunnel_variation: Option<f64>,
    p_min_pu: Option<f64>,
    p_max_pu: Option<f64>,
    wb_rad_s: Option<f64>,
    u0_pu: Option<f64>,
    ugr_pu: Option<f64>,
    emt_delay: Option<Quantity>,
    compat: Option<CompatName>,
    dt: Option<Quantity>,
    horizon: Option<Quantity>,
    start_offset: Option<Quantity>,
    tol_pu: Option<f64>,
}

/// Envelope settings resolved at load (times still in their units: `cycle` needs f_nom).
#[derive(Debug, Clone, Copy)]
struct EnvelopeCfg {
    raw: EnvelopeRaw,
    /// Default EMT delay from `[measurement].emt_delay_s` (s).
    emt_default_s: f64,
    /// Default SCR from `[test_network].scr`.
    scr_default: f64,
}

/// A criterion's parameters, typed by metric.
#[derive(Debug, Clone)]
enum Compiled {
    Direction(DirectionParams),
    Peak,
    Rise(RiseParams),
    Sustain(SustainParams),
    Settle,
    Damping,
    Trip(TripParams),
    Cessation(CessationParams),
    Limit(LimitParams),
    Envelope(Box<EnvelopeCfg>),
    Consistency(ConsistencyParams),
    DipRatio(DipRatioParams),
}

// ---------------------------------------------------------------------------------------------
// Evaluation inputs and outputs
// ---------------------------------------------------------------------------------------------

/// Everything a criterion is evaluated against: one trace's measurements and the declared
/// test. The series are the mapped trace (empty slices are allowed: metrics that need them
/// then report that they could not be evaluated).
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// Measurements of the trace (src/measure.rs), made with [`RulePack::measurement_overrides`]
    /// applied to the `MeasureSpec`.
    pub m: &'a Measurements,
    /// Declared jump (deg, signed).
    pub dtheta_deg: f64,
    /// Declared pre-disturbance P (pu); what [`When::p_pre_pu`] tests.
    pub p_pre_pu: f64,
    /// The test reached the current limit (see [`RulePack::current_limited`]).
    pub current_limited: bool,
    /// Nominal frequency of the test (Hz); `cycle = 1/f_nom_hz`.
    pub f_nom_hz: f64,
    /// Declared terminal current limit I_max (pu).
    pub i_max_declared_pu: f64,
    /// OCP bound's Phase-2 dip depth at the declared I_max (pu); `None`: no limiting phase or
    /// not solved.
    pub dip_bound_pu: Option<f64>,
    /// Proposition-1 predicted non-opposing step at the POI (pu, ≥ 0).
    pub geometric_dip_predicted_pu: f64,
    /// Declared SCR of the test network; the envelope metric falls back to `[test_network].scr`.
    pub scr: Option<f64>,
    /// Time of the mapped trace (s).
    pub time_s: &'a [f64],
    /// P_poi (pu).
    pub p_poi_pu: &'a [f64],
    /// |i2| (pu).
    pub i2_pu: &'a [f64],
}

/// Result of one criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Met.
    Pass,
    /// Not met, `on_fail = "fail"`.
    Fail,
    /// Not met, `on_fail = "warn"` or `"info"`.
    Warn,
    /// The criterion's `when` does not match the test (or its metric has nothing to compare).
    NotApplicable,
}

impl Outcome {
    /// The outcome as printed.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Warn => "warn",
            Outcome::NotApplicable => "not_applicable",
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One criterion evaluated on one test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CriterionResult {
    /// Criterion id.
    pub id: String,
    /// Metric name.
    pub metric: String,
    /// Outcome.
    pub result: Outcome,
    /// Measured value, in `value_unit`; `None` when there is none (not measured, or the
    /// criterion does not apply).
    pub value: Option<f64>,
    /// Unit of `value` (`pu`, `s`, `ratio` or empty).
    pub value_unit: String,
    /// The threshold as applied, with units, e.g. `≥ 0.5 pu (0.02 pu/deg × 25°)`.
    pub threshold: String,
    /// Provenance of the threshold.
    pub provenance: Provenance,
    /// Source id.
    pub source: String,
    /// Source title.
    pub source_title: String,
    /// Locator in the source.
    pub locator: String,
    /// Quote from the source.
    pub quote: String,
    /// How the value was obtained, why it does not apply, and the criterion's own note.
    pub note: String,
    /// The criterion's `on_fail` (`info`: never part of a verdict).
    pub severity: OnFail,
}

/// Measurement settings a pack asks for; apply them to the `MeasureSpec` (and the mapping)
/// before measuring, so that the metrics mean what the pack says. `None`: the pack says
/// nothing, keep the default.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct MeasureOverrides {
    /// `[measurement].pre_window_s` length (s) → `MeasureSpec::pre_window_s`.
    pub pre_window_s: Option<f64>,
    /// `opposing_direction.exempt_initial` (s) → `MeasureSpec::initial_window_s`.
    pub initial_window_s: Option<f64>,
    /// `opposing_direction`/`rise_time` `exempt_initial` (s) → `MeasureSpec::exempt_s`.
    pub exempt_s: Option<f64>,
    /// `peak_opposing_change.window` (s) → `MeasureSpec::peak_window_s`.
    pub peak_window_s: Option<f64>,
    /// `sustained_displacement.band_pu` → `MeasureSpec::displaced_band_pu`.
    pub displaced_band_pu: Option<f64>,
    /// `settles_to_pre.band_pu` → `MeasureSpec::settle_band_pu`.
    pub settle_band_pu: Option<f64>,
    /// `no_momentary_cessation.i_min_pu` → `MeasureSpec::cessation_pu`.
    pub cessation_pu: Option<f64>,
    /// `[measurement].filter`: `Some(0.0)` no filter, `Some(τ)` first-order low-pass (s) →
    /// `MappingSpec::filter_ms = τ·1000`.
    pub filter_tau_s: Option<f64>,
    /// `[measurement].t0`.
    pub t0: Option<T0Mode>,
    /// `[measurement].emt_delay_s` (s).
    pub emt_delay_s: Option<f64>,
}

impl MeasureOverrides {
    /// Writes the `MeasureSpec` fields this pack fixes.
    pub fn apply(&self, spec: &mut MeasureSpec) {
        let set = |slot: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut spec.pre_window_s, self.pre_window_s);
        set(&mut spec.initial_window_s, self.initial_window_s);
        set(&mut spec.exempt_s, self.exempt_s);
        set(&mut spec.peak_window_s, self.peak_window_s);
        set(&mut spec.displaced_band_pu, self.displaced_band_pu);
        set(&mut spec.settle_band_pu, self.settle_band_pu);
        set(&mut spec.cessation_pu, self.cessation_pu);
    }
}

// ---------------------------------------------------------------------------------------------
// The pack
// ---------------------------------------------------------------------------------------------

/// A parsed and validated rule pack.
#[derive(Debug, Clone)]
pub struct RulePack {
    file: String,
    doc: PackFile,
    compiled: Vec<Compiled>,
}

impl RulePack {
    /// Reads and validates the pack at `path`.
    pub fn load(path: &Path) -> Result<RulePack, RulesError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| RulesError {
            file: file.clone(),
            key: String::new(),
            line: None,
            message: format!("cannot read the file: {e}"),
            hint: format!(
                "give a rule-pack path or a built-in id ({})",
                builtin_list().join(", ")
            ),
        })?;
        RulePack::from_toml(&file, &text)
    }

    /// Parses and validates pack `text`; `name` is used in errors.
    pub fn from_toml(name: &str, text: &str) -> Result<RulePack, RulesError> {
        check_schema(name, text)?;
        let doc: PackFile = toml::from_str(text).map_err(|e| de_error(name, text, &e))?;
        let compiled = Validator { file: name, text }.pack(&doc)?;
        Ok(RulePack {
            file: name.to_string(),
            doc,
            compiled,
        })
    }

    /// A path if it exists, otherwise a built-in id (`two-tier` or `two-tier.toml`): what
    /// `--rules` accepts.
    pub fn resolve(arg: &str) -> Result<RulePack, RulesError> {
        let path = Path::new(arg);
        if path.exists() {
            return RulePack::load(path);
        }
        let id = arg.strip_suffix(".toml").unwrap_or(arg);
        match builtin(id) {
            Some((file, text)) => RulePack::from_toml(&format!("{file} (built-in)"), text),
            None => Err(RulesError {
                file: arg.to_string(),
                key: String::new(),
                line: None,
                message: "no such file, and no built-in rule pack has this id".into(),
                hint: format!("built-in packs: {}", builtin_list().join(", ")),
            }),
        }
    }

    /// The default pack ([`DEFAULT_PACK`]).
    pub fn default_pack() -> Result<RulePack, RulesError> {
        RulePack::resolve(DEFAULT_PACK)
    }

    /// Pack id.
    pub fn id(&self) -> &str {
        &self.doc.pack.id
    }

    /// Pack version.
    pub fn version(&self) -> &str {
        &self.doc.pack.version
    }

    /// Pack name.
    pub fn name(&self) -> &str {
        &self.doc.pack.name
    }

    /// The file (or built-in name) the pack was read from.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The whole document (serialisable, for `rules show`).
    pub fn document(&self) -> &PackFile {
        &self.doc
    }

    /// The criteria, in pack order.
    pub fn criteria(&self) -> &[Criterion] {
        &self.doc.criteria
    }

    /// A cited source by id.
    pub fn source(&self, id: &str) -> Option<&Source> {
        self.doc.pack.sources.iter().find(|s| s.id == id)
    }

    /// Relative tolerance of the measured Phase-2 dip against the bound's, for
    /// classification (`[classification].tolerance_rel`, default 0.15).
    pub fn tolerance_rel(&self) -> f64 {
        self.doc.classification.tolerance_rel.unwrap_or(0.15)
    }

    /// The `[current_limit]` settings (defaults filled in).
    pub fn current_limit(&self) -> CurrentLimit {
        self.doc.current_limit
    }

    /// Measurement settings the pack fixes, with `cycle` converted at `f_nom_hz` (when two
    /// criteria ask for different values, the first in pack order wins; at the pack's own
    /// nominal frequency that is a load error).
    pub fn measurement_overrides(&self, f_nom_hz: f64) -> MeasureOverrides {
        collect_overrides(&self.doc, f_nom_hz).0
    }

    /// Whether the test reached the current limit, by the pack's `[current_limit]` rule:
    /// `declared`: |i2| reached the declared limiter threshold I_th (`m.t_lim_s` is set);
    /// `i_fraction`: |i2| ≥ `fraction`·`i_max_declared_pu` for at least `min_duration_s`
    /// after `m.t0_s` in the series; `either`: one or the other.
    pub fn current_limited(
        &self,
        m: &Measurements,
        i_max_declared_pu: f64,
        time_s: &[f64],
        i2_pu: &[f64],
    ) -> bool {
        let cl = self.doc.current_limit;
        let by_threshold = m.t_lim_s.is_some();
        let by_fraction = || {
            i_max_declared_pu.is_finite()
                && i_max_declared_pu > 0.0
                && held_above(
                    time_s,
                    i2_pu,
                    m.t0_s,
                    cl.fraction * i_max_declared_pu,
                    cl.min_duration_s,
                )
        };
        match cl.detection {
            Detection::Declared => by_threshold,
            Detection::IFraction => by_fraction(),
            Detection::Either => by_threshold || by_fraction(),
        }
    }

    /// Where the declared test departs from what the pack prescribes (nominal frequency,
    /// network of `[test_network]` or of any case, operating point, jump sequence); empty when
    /// it matches. Advisory: criteria are still evaluated.
    pub fn condition_issues(
        &self,
        f_nom_hz: f64,
        scr: Option<f64>,
        x_over_r: Option<f64>,
        p_pre_pu: f64,
        dtheta_deg: f64,
    ) -> Vec<String> {
        let doc = &self.doc;
        let net = &doc.test_network;
        let tol = net.tolerance;
        let mut out = Vec::new();
        if (f_nom_hz - doc.pack.nominal_frequency_hz).abs() > GUARD * f_nom_hz.abs() {
            out.push(format!(
                "f_nom {} Hz differs from the pack's {} Hz",
                num(f_nom_hz),
                num(doc.pack.nominal_frequency_hz)
            ));
        }
        let scrs: Vec<f64> = net
            .scr
            .into_iter()
            .chain(doc.cases.iter().filter_map(|c| c.scr))
            .collect();
        let xrs: Vec<f64> = net
            .x_over_r
            .into_iter()
            .chain(doc.cases.iter().filter_map(|c| c.x_over_r))
            .collect();
        out.extend(mismatch("SCR", scr, &scrs, tol.and_then(|t| t.scr_rel)));
        out.extend(mismatch(
            "X/R",
            x_over_r,
            &xrs,
            tol.and_then(|t| t.x_over_r_rel),
        ));
        if let Some(r) = doc
            .operating_point
            .p_pre_pu
            .filter(|r| !r.contains(p_pre_pu))
        {
            out.push(format!(
                "P_pre {} pu is outside the pack's operating point {} pu",
                num(p_pre_pu),
                r.text()
            ));
        }
        let jumps: Vec<f64> = doc
            .cases
            .iter()
            .flat_map(|c| c.delta_theta_deg.iter().copied())
            .collect();
        out.extend(mismatch("Δθ (deg)", Some(dtheta_deg), &jumps, Some(0.005)));
        out
    }

    /// Evaluates every criterion on `ctx`, in pack order.
    pub fn evaluate(&self, ctx: &Context) -> Vec<CriterionResult> {
        self.doc
            .criteria
            .iter()
            .zip(&self.compiled)
            .map(|(c, k)| self.evaluate_one(c, k, ctx))
            .collect()
    }

    /// The first verdict class of `[classification]` with a listed criterion whose result is
    /// `fail` or `warn` (severity `info` excluded), in the fixed order `data_inconsistent`,
    /// `control_deficiency`, `insufficient_margin`; `None` when no class matches.
    pub fn classify(&self, results: &[CriterionResult]) -> Option<&'static str> {
        let c = &self.doc.classification;
        let missed = |ids: &[String]| {
            results.iter().any(|r| {
                ids.contains(&r.id)
                    && r.severity != OnFail::Info
                    && matches!(r.result, Outcome::Fail | Outcome::Warn)
            })
        };
        [
            ("data_inconsistent", &c.data_inconsistent),
            ("control_deficiency", &c.control_deficiency),
            ("insufficient_margin", &c.insufficient_margin),
        ]
        .into_iter()
        .find(|(_, ids)| missed(ids))
        .map(|(name, _)| name)
    }

    fn evaluate_one(&self, c: &Criterion, k: &Compiled, ctx: &Context) -> CriterionResult {
        let bounds = c.threshold.map(|t| Bounds::resolve(&t, ctx));
        let (result, eval) = match c.when.excludes(ctx) {
            Some(why) => (Outcome::NotApplicable, Eval::not_applicable(why)),
            None => {
                let e = evaluate_metric(k, bounds.as_ref(), ctx);
                let r = match e.met {
                    None => Outcome::NotApplicable,
                    Some(true) => Outcome::Pass,
                    Some(false) => c.on_fail.outcome(),
                };
                (r, e)
            }
        };
        let threshold = if eval.threshold.is_empty() {
            bounds.map(|b| b.text()).unwrap_or_default()
        } else {
            eval.threshold.clone()
        };
        let note = [eval.note.as_str(), c.note.as_str()]
            .iter()
            .filter(|s| !s.is_empty())
            .copied()
            .collect::<Vec<_>>()
            .join(" ");
        CriterionResult {
            id: c.id.clone(),
            metric: c.metric.as_str().to_string(),
            result,
            value: eval.value,
            value_unit: eval.unit.to_string(),
            threshold,
            provenance: c.provenance,
            source: c.source.clone(),
            source_title: self
                .source(&c.source)
                .map(|s| s.title.clone())
                .unwrap_or_default(),
            locator: c.locator.clone(),
            quote: c.quote.clone(),
            note,
            severity: c.on_fail,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Metric evaluation
// ---------------------------------------------------------------------------------------------

/// A metric's reading on one test. `met`: `None` nothing to compare (not applicable).
#[derive(Debug, Clone, Default)]
struct Eval {
    value: Option<f64>,
    unit: &'static str,
    met: Option<bool>,
    /// Threshold text when the metric builds its own (metrics without a `threshold`).
    threshold: String,
    note: String,
}

impl Eval {
    fn not_applicable(why: String) -> Eval {
        let period = if why.ends_with('.') { "" } else { "." };
        Eval {
            note: format!("{why}{period}"),
            ..Eval::default()
        }
    }

    /// The metric could not be evaluated: counts as not met (so `on_fail` decides).
    fn unevaluable(why: impl fmt::Display) -> Eval {
        Eval {
            met: Some(false),
            note: format!("not evaluated: {why}."),
            ..Eval::default()
        }
    }

    fn compared(
        value: Option<f64>,
        unit: &'static str,
        bounds: Option<&Bounds>,
        note: String,
    ) -> Eval {
        let met = match (value, bounds) {
            (Some(v), Some(b)) => b.contains(v),
            _ => false,
        };
        Eval {
            value,
            unit,
            met: Some(met),
            threshold: String::new(),
            note,
        }
    }
}

/// A threshold resolved for one test: base-unit bounds and their text.
#[derive(Debug, Clone)]
struct Bounds {
    min: Option<(f64, String)>,
    max: Option<(f64, String)>,
}

impl Bounds {
    fn resolve(t: &Threshold, ctx: &Context) -> Bounds {
        Bounds {
            min: t.min.map(|q| resolve_quantity(&q, ctx)),
            max: t.max.map(|q| resolve_quantity(&q, ctx)),
        }
    }

    fn contains(&self, v: f64) -> bool {
        Range {
            min: self.min.as_ref().map(|m| m.0),
            max: self.max.as_ref().map(|m| m.0),
        }
        .contains(v)
    }

    fn text(&self) -> String {
        let parts: Vec<String> = [("≥", &self.min), ("≤", &self.max)]
            .into_iter()
            .filter_map(|(op, b)| b.as_ref().map(|(_, t)| format!("{op} {t}")))
            .collect();
        parts.join(" and ")
    }
}

/// A quantity in its base unit (pu, s, ratio, deg) and its human text.
fn resolve_quantity(q: &Quantity, ctx: &Context) -> (f64, String) {
    let v = q.value;
    match q.unit {
        Unit::Pu => (v, format!("{} pu", num(v))),
        Unit::PuPerDeg => {
            let abs = ctx.dtheta_deg.abs();
            (
                v * abs,
                format!("{} pu ({} pu/deg × {}°)", num(v * abs), num(v), num(abs)),
            )
        }
        Unit::Deg => (v, format!("{}°", num(v))),
        Unit::S => (v, format!("{} s", num(v))),
        Unit::Ms => (v * 1e-3, format!("{} s ({} ms)", num(v * 1e-3), num(v))),
        Unit::Cycle => {
            let s = v / ctx.f_nom_hz;
            let plural = if v == 1.0 { "cycle" } else { "cycles" };
            (
                s,
                format!(
                    "{} s ({} {plural} at {} Hz)",
                    num(s),
                    num(v),
                    num(ctx.f_nom_hz)
                ),
            )
        }
        Unit::Ratio => (v, num(v)),
    }
}

fn evaluate_metric(k: &Compiled, b: Option<&Bounds>, ctx: &Context) -> Eval {
    match k {
        Compiled::Direction(p) => eval_direction(p, ctx),
        Compiled::Peak => eval_peak(b, ctx),
        Compiled::Rise(p) => eval_rise(p, b, ctx),
        Compiled::Sustain(p) => eval_sustain(p, b, ctx),
        Compiled::Settle => eval_settle(b, ctx),
        Compiled::Damping => eval_damping(b, ctx),
        Compiled::Trip(p) => eval_trip(p, ctx),
        Compiled::Cessation(p) => eval_cessation(p, ctx),
        Compiled::Limit(p) => eval_limit(p, ctx),
        Compiled::Envelope(cfg) => eval_envelope(cfg, ctx),
        Compiled::Consistency(p) => eval_consistency(p, ctx),
        Compiled::DipRatio(p) => eval_dip_ratio(p, b, ctx),
    }
}

/// Exemption after t0 (s): the parameter, or half a cycle (the src/measure.rs default).
fn exempt_s(q: Option<Quantity>, ctx: &Context) -> f64 {
    q.and_then(|q| q.seconds(ctx.f_nom_hz))
        .unwrap_or(0.5 / ctx.f_nom_hz)
}

/// `opposing_direction`: after the exemption P moves against the jump
/// (`initial_change_pu > 0` and `peak_opposing_change_pu > 0`); with
/// `excursion_tolerance_rel` the exempt non-opposing excursion must also stay within
/// `(1 + rel)·` the Proposition-1 prediction (+ 1e-3 pu); `rel = −1` allows none at all.
fn eval_direction(p: &DirectionParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let ex_ms = exempt_s(p.exempt_initial, ctx) * 1e3;
    let opposes = m.initial_change_pu > 0.0 && m.peak_opposing_change_pu > 0.0;
    let limit = p
        .excursion_tolerance_rel
        .map(|r| (1.0 + r) * ctx.geometric_dip_predicted_pu + 1e-3);
    let excursion_ok = limit.is_none_or(|l| m.initial_excursion_pu <= l);
    let mut threshold = format!(
        "initial change > 0 pu (opposing, after the exempt first {} ms)",
        num(ex_ms)
    );
    if let Some(l) = limit {
        threshold.push_str(&format!("; exempt excursion ≤ {} pu", num(l)));
    }
    Eval {
        value: Some(m.initial_change_pu),
        unit: "pu",
        met: Some(opposes && excursion_ok),
        threshold,
        note: format!(
            "Non-opposing excursion in the exempt window {} pu (Proposition 1 predicts {} pu); peak opposing change {} pu.",
            num(m.initial_excursion_pu),
            num(ctx.geometric_dip_predicted_pu),
            num(m.peak_opposing_change_pu)
        ),
    }
}

/// `peak_opposing_change`: `m.peak_opposing_change_pu` against the threshold.
fn eval_peak(b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let note = format!("Peak at t0 + {} s.", num(m.t_peak_s));
    Eval::compared(Some(m.peak_opposing_change_pu), "pu", b, note)
}

/// `rise_time`: `m.rise_time_s`, or, for another fraction or `global_peak`, the same
/// definition recomputed on the series.
fn eval_rise(p: &RiseParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let fraction = p.fraction.unwrap_or(0.9);
    let reference = p.reference.unwrap_or_default();
    let (reference_pu, ref_name) = match reference {
        RiseReference::FirstPeak => (m.initial_change_pu, "initial change (first peak)"),
        RiseReference::GlobalPeak => (m.peak_opposing_change_pu, "peak"),
    };
    let standard = (fraction - 0.9).abs() < 1e-12 && reference == RiseReference::FirstPeak;
    let rise = if standard {
        m.rise_time_s
    } else {
        match series(ctx) {
            Some((t, pw, _)) => rise_on_series(
                t,
                pw,
                ctx,
                exempt_s(p.exempt_initial, ctx),
                fraction * reference_pu,
            ),
            None => {
                return Eval::unevaluable("a non-default fraction/reference needs the time series")
            }
        }
    };
    let note = match rise {
        Some(_) => format!(
            "{} % of the {ref_name} {} pu.",
            num(fraction * 100.0),
            num(reference_pu)
        ),
        None => format!(
            "Never reached {} % of the {ref_name} {} pu.",
            num(fraction * 100.0),
            num(reference_pu)
        ),
    };
    Eval::compared(rise, "s", b, note)
}

/// First `t ≥ t0 + exempt` with `d(t) ≥ level` (src/measure.rs `rise_time_s` with another level).
fn rise_on_series(t: &[f64], p: &[f64], ctx: &Context, exempt: f64, level: f64) -> Option<f64> {
    let m = ctx.m;
    let dir = if ctx.dtheta_deg < 0.0 { 1.0 } else { -1.0 };
    let k_ex = idx_at(t, m.t0_s + exempt).min(t.len() - 1);
    (k_ex..t.len())
        .find(|&k| level > 0.0 && dir * (p[k] - m.p_pre_pu) >= level)
        .map(|k| t[k] - m.t0_s)
}

/// `sustained_displacement`: `m.displaced_s` (from the rise) or `rise_time_s + displaced_s`
/// (from the jump).
fn eval_sustain(p: &SustainParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let from = p.from.unwrap_or_default();
    let value = match from {
        DisplacedFrom::Rise => m.displaced_s,
        DisplacedFrom::Jump => m.rise_time_s.zip(m.displaced_s).map(|(r, d)| r + d),
    };
    let note = match (value, from) {
        (None, _) => {
            "The response never rose to 90 % of its initial change, so it was never displaced."
                .to_string()
        }
        (Some(_), DisplacedFrom::Rise) => "Counted from the rise time.".to_string(),
        (Some(_), DisplacedFrom::Jump) => {
            "Counted from the jump (rise time + displaced time).".to_string()
        }
    };
    Eval::compared(value, "s", b, note)
}

/// `settles_to_pre`: `m.settling_time_s`; `None` (still outside at the end) is not met.
fn eval_settle(b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let note = match m.settling_time_s {
        Some(_) => String::new(),
        None => "P is still outside the settling band at the end of the trace.".to_string(),
    };
    Eval::compared(m.settling_time_s, "s", b, note)
}

/// `damping_ratio`: `m.damping_ratio`; `None` (fewer than two extrema) is met: no oscillation.
fn eval_damping(b: Option<&Bounds>, ctx: &Context) -> Eval {
    match ctx.m.damping_ratio {
        Some(z) => Eval::compared(Some(z), "ratio", b, String::new()),
        None => Eval {
            unit: "ratio",
            met: Some(true),
            note: "Fewer than two extrema after the peak: no oscillation to damp.".into(),
            ..Eval::default()
        },
    }
}

/// `no_trip`: not (|i2| < `i_min_pu` over the last `tail` while the pre-disturbance |i2| was
/// ≥ `i_min_pu`), and, with `require_return` (default), `m.returns`.
fn eval_trip(p: &TripParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let i_min = p.i_min_pu.unwrap_or(0.05);
    let tail = p.tail.and_then(|q| q.seconds(ctx.f_nom_hz)).unwrap_or(0.1);
    let require_return = p.require_return.unwrap_or(true);
    let return_ok = !require_return || m.returns;
    let mut threshold = format!("|i2| ≥ {} pu over the last {} s", num(i_min), num(tail));
    if require_return {
        threshold.push_str(" and P back near P_pre");
    }
    let Some((t, _, i2)) = series(ctx) else {
        return Eval::unevaluable("no_trip needs the |i2| series");
    };
    let n = t.len();
    let t_end = t[n - 1];
    let k_tail = idx_at(t, (t_end - tail).max(m.t0_s)).min(n - 1);
    let final_i = i2[k_tail..].iter().copied().fold(0.0, f64::max);
    let pre: Vec<f64> = (idx_at(t, m.t0_s - tail)..idx_at(t, m.t0_s))
        .map(|k| i2[k])
        .collect();
    let pre_i = if pre.is_empty() {
        f64::INFINITY
    } else {
        pre.iter().sum::<f64>() / pre.len() as f64
    };
    let tripped = final_i < i_min && pre_i >= i_min;
    Eval {
        value: Some(final_i),
        unit: "pu",
        met: Some(!tripped && return_ok),
        threshold,
        note: format!(
            "Largest |i2| over the last {} s: {} pu (pre-disturbance {} pu); P returns: {}.",
            num(tail),
            num(final_i),
            if pre.is_empty() {
                "unknown".to_string()
            } else {
                num(pre_i)
            },
            m.returns
        ),
    }
}

/// `no_momentary_cessation`: `m.min_i2_pu ≥ i_min_pu` (or `!m.momentary_cessation` without
/// `i_min_pu`); with `exempt_initial`, the minimum over `t ≥ t0 + exempt` of the series.
fn eval_cessation(p: &CessationParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let (min_i2, where_) = match p.exempt_initial.and_then(|q| q.seconds(ctx.f_nom_hz)) {
        None => (m.min_i2_pu, "after the jump".to_string()),
        Some(ex) => match series(ctx) {
            Some((t, _, i2)) => {
                let k = idx_at(t, m.t0_s + ex).min(t.len() - 1);
                (
                    i2[k..].iter().copied().fold(f64::INFINITY, f64::min),
                    format!("from t0 + {} s", num(ex)),
                )
            }
            None => return Eval::unevaluable("an exempt_initial needs the |i2| series"),
        },
    };
    let (met, threshold) = match p.i_min_pu {
        Some(x) => (min_i2 >= x, format!("min |i2| ≥ {} pu {where_}", num(x))),
        None => (
            !m.momentary_cessation,
            "min |i2| ≥ the measurement's cessation threshold".to_string(),
        ),
    };
    Eval {
        value: Some(min_i2),
        unit: "pu",
        met: Some(met),
        threshold,
        note: String::new(),
    }
}

/// `current_within_declared_limit`: `m.i2_max_pu ≤ I_max + tolerance_pu`, and with
/// `require_not_engaged` the test is not current-limited.
fn eval_limit(p: &LimitParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let i_max = ctx.i_max_declared_pu;
    if !(i_max.is_finite() && i_max > 0.0) {
        return Eval::unevaluable(format!(
            "the declared I_max {} pu is not a positive number",
            num(i_max)
        ));
    }
    let tol = p.tolerance_pu.unwrap_or(0.0);
    let require = p.require_not_engaged.unwrap_or(false);
    let within = m.i2_max_pu <= (i_max + tol) * (1.0 + GUARD);
    let engaged = require && ctx.current_limited;
    let mut threshold = format!(
        "|i2|max ≤ {} pu (declared I_max {} pu + {} pu)",
        num(i_max + tol),
        num(i_max),
        num(tol)
    );
    if require {
        threshold.push_str(" and no current limiting");
    }
    let note = if engaged {
        "The test reached the current limit."
    } else {
        ""
    };
    Eval {
        value: Some(m.i2_max_pu),
        unit: "pu",
        met: Some(within && !engaged),
        threshold,
        note: note.into(),
    }
}

/// `ocp_bound_consistency`: the data must not beat the physical bound: measured Phase-2 dip
/// ≥ bound dip − `tolerance_pu` (value: bound − measured, pu) and `m.i2_max_pu` ≤ declared
/// I_max + `i_tolerance_pu`.
fn eval_consistency(p: &ConsistencyParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let tol = p.tolerance_pu.unwrap_or(0.01);
    let itol = p.i_tolerance_pu.unwrap_or(0.01);
    let i_max = ctx.i_max_declared_pu;
    let i_known = i_max.is_finite() && i_max > 0.0;
    let i_ok = !i_known || m.i2_max_pu <= (i_max + itol) * (1.0 + GUARD);
    let shortfall = ctx.dip_bound_pu.map(|b| b - m.dip_window_pu);
    let dip_ok = shortfall.is_none_or(|s| s <= tol * (1.0 + GUARD));
    let dip_text = match ctx.dip_bound_pu {
        Some(b) => format!("measured dip ≥ bound {} pu − {} pu", num(b), num(tol)),
        None => "no Phase-2 bound (no limiting phase or not solved): dip not compared".into(),
    };
    let i_text = if i_known {
        format!(
            "|i2|max ≤ {} pu (I_max {} + {} pu)",
            num(i_max + itol),
            num(i_max),
            num(itol)
        )
    } else {
        "I_max not declared: current not compared".into()
    };
    Eval {
        value: shortfall,
        unit: "pu",
        met: Some(dip_ok && i_ok),
        threshold: format!("{dip_text}; {i_text}"),
        note: format!(
            "Value = bound dip − measured dip. Measured dip {} pu, |i2|max {} pu.",
            num(m.dip_window_pu),
            num(m.i2_max_pu)
        ),
    }
}

/// `dip_vs_ocp_bound`: `m.dip_window_pu / max(bound, floor_pu)`; not applicable without a bound.
fn eval_dip_ratio(p: &DipRatioParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let Some(bound) = ctx.dip_bound_pu else {
        return Eval::not_applicable(
            "No Phase-2 OCP bound at the declared I_max (no limiting phase or not solved).".into(),
        );
    };
    let floor = p.floor_pu.unwrap_or(0.005);
    let ratio = ctx.m.dip_window_pu / bound.max(floor);
    let note = format!(
        "Measured dip {} pu / bound dip {} pu (floor {} pu).",
        num(ctx.m.dip_window_pu),
        num(bound),
        num(floor)
    );
    Eval::compared(Some(ratio), "ratio", b, note)
}

/// `envelope`: P_poi inside the DyCoV envelope (src/envelope.rs) computed with the event at
/// the jump (t0 → 0), P0 = measured P_pre, Δθ and SCR of the test; checked from
/// `emt_delay + start_offset` after the jump to `horizon` (or the trace's end).
fn eval_envelope(cfg: &EnvelopeCfg, ctx: &Context) -> Eval {
    let Some((t, p, _)) = series(ctx) else {
        return Eval::unevaluable("the envelope needs the P_poi series");
    };
    let f = ctx.f_nom_hz;
    let r = &cfg.raw;
    let secs = |q: Option<Quantity>, default: f64| q.and_then(|q| q.seconds(f)).unwrap_or(default);
    let emt = secs(r.emt_delay, cfg.emt_default_s);
    let start = emt + secs(r.start_offset, 0.0);
    let tol = r.tol_pu.unwrap_or(0.0);
    let shifted: Vec<f64> = t.iter().map(|x| x - ctx.m.t0_s).collect();
    let t_last = shifted[shifted.len() - 1];
    let t_end = r
        .horizon
        .and_then(|q| q.seconds(f))
        .map_or(t_last, |h| h.min(t_last));
    let params = envelope_params(cfg, ctx, emt);
    let compat = match r.compat {
        Some(CompatName::Dycov0d1f7f26) => Compat::Dycov0d1f7f26,
        _ => Compat::Physical,
    };
    let env = match envelope::compute(&params, t_end, secs(r.dt, 1e-3), compat) {
        Ok(env) => env,
        Err(e) => return Eval::unevaluable(format!("envelope: {e}")),
    };
    let chk = match envelope::check(&env, &shifted, p, start, tol) {
        Ok(c) => c,
        Err(e) => return Eval::unevaluable(format!("envelope check: {e}")),
    };
    let first = chk
        .first_violation_s
        .map_or("none".to_string(), |v| format!("t0 + {} s", num(v)));
    Eval {
        value: Some(chk.worst_excursion_pu),
        unit: "pu",
        met: Some(chk.pass),
        threshold: format!(
            "every sample inside [P_down − {0} pu, P_up + {0} pu] from t0 + {1} s to t0 + {2} s ({3})",
            num(tol),
            num(start),
            num(t_end),
            compat
        ),
        note: format!(
            "Value = worst excursion outside the band. {} of {} samples outside; first violation {first}. p_peak {} pu, eps {} ({:?}).",
            chk.violations,
            chk.samples_checked,
            num(env.summary.p_peak_pu),
            num(env.summary.epsilon),
            env.summary.regime
        ),
    }
}

fn envelope_params(cfg: &EnvelopeCfg, ctx: &Context, emt_delay_s: f64) -> EnvelopeParams {
    let r = &cfg.raw;
    EnvelopeParams {
        d: r.d,
        h_s: r.h_s,
        xeff_pu: r.xeff_pu,
        scr: ctx.scr.unwrap_or(cfg.scr_default),
        dtheta_rad: ctx.dtheta_deg.to_radians(),
        p0_pu: ctx.m.p_pre_pu,
        ratio_min: r.ratio_min.unwrap_or(0.9),
        ratio_max: r.ratio_max.unwrap_or(1.1),
        margin_high: r.margin_high.unwrap_or(0.5),
        margin_low: r.margin_low.unwrap_or(0.5),
        tunnel_pn_pu: r.tunnel_pn_pu.unwrap_or(0.02),
        tunnel_variation: r.tunnel_variation.unwrap_or(0.05),
        p_min_pu: r.p_min_pu.unwrap_or(-1.0),
        p_max_pu: r.p_max_pu.unwrap_or(1.0),
        event_time_s: 0.0,
        emt_delay_s,
        wb_rad_s: r.wb_rad_s.unwrap_or(envelope::DYCOV_WB_RAD_S),
        u0_pu: r.u0_pu.unwrap_or(envelope::DEFAULT_U0_PU),
        ugr_pu: r.ugr_pu.unwrap_or(envelope::DEFAULT_UGR_PU),
    }
}

// ---------------------------------------------------------------------------------------------
// Series helpers
// ---------------------------------------------------------------------------------------------

/// The context's series when present and of equal lengths.
fn series<'a>(ctx: &Context<'a>) -> Option<(&'a [f64], &'a [f64], &'a [f64])> {
    let n = ctx.time_s.len();
    (n > 0 && ctx.p_poi_pu.len() == n && ctx.i2_pu.len() == n).then_some((
        ctx.time_s,
        ctx.p_poi_pu,
        ctx.i2_pu,
    ))
}

/// First index with `time[k] ≥ t` (as src/measure.rs).
fn idx_at(time: &[f64], t: f64) -> usize {
    time.partition_point(|&x| x < t)
}

/// |i2| ≥ `level` on consecutive samples spanning at least `min_duration_s`, after `t0_s`.
fn held_above(time_s: &[f64], i2_pu: &[f64], t0_s: f64, level: f64, min_duration_s: f64) -> bool {
    let n = time_s.len().min(i2_pu.len());
    let mut run_start: Option<usize> = None;
    for k in idx_at(&time_s[..n], t0_s)..n {
        if i2_pu[k] >= level {
            let s = *run_start.get_or_insert(k);
            if time_s[k] - time_s[s] >= min_duration_s - 1e-12 {
                return true;
            }
        } else {
            run_start = None;
        }
    }
    false
}

/// `got` is within `rel` (relative; default 1e-9) of none of `wants`: the sentence saying so.
fn mismatch(what: &str, got: Option<f64>, wants: &[f64], rel: Option<f64>) -> Option<String> {
    let g = got?;
    let rel = rel.unwrap_or(GUARD);
    let close = |w: &f64| (g - w).abs() <= rel * w.abs().max(GUARD);
    if wants.is_empty() || wants.iter().any(close) {
        return None;
    }
    let mut sorted = wants.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    let listed: Vec<String> = sorted.iter().map(|w| num(*w)).collect();
    Some(format!(
        "{what} {} is none of the pack's {} (tolerance {} %)",
        num(g),
        listed.join(", "),
        num(rel * 100.0)
    ))
}

/// A number for humans: four significant digits, trailing zeros trimmed.
fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 9) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Loading: schema check, serde errors → key paths, validation
// ---------------------------------------------------------------------------------------------

/// The `schema` key must be present and equal to [`SCHEMA`] before anything else is read
/// (a newer schema may have keys this version would call unknown).
fn check_schema(file: &str, text: &str) -> Result<(), RulesError> {
    let table: toml::Table = toml::from_str(text).map_err(|e| de_error(file, text, &e))?;
    let err = |message: String| RulesError {
        file: file.to_string(),
        key: "schema".into(),
        line: line_of_key(text, "schema"),
        message,
        hint: format!("the first line of a pack is `schema = \"{SCHEMA}\"`; see rules/README.md"),
    };
    match table.get("schema") {
        None => Err(err("missing".into())),
        Some(toml::Value::String(s)) if s == SCHEMA => Ok(()),
        Some(toml::Value::String(s)) => Err(err(format!(
            "unsupported schema version `{s}`: this gfmcheck reads `{SCHEMA}`"
        ))),
        Some(v) => Err(err(format!(
            "must be the string \"{SCHEMA}\", found {}",
            v.type_str()
        ))),
    }
}

/// A serde/TOML error as a [`RulesError`] with the key path at its span.
fn de_error(file: &str, text: &str, e: &toml::de::Error) -> RulesError {
    let message = e.message().trim().to_string();
    let (key, line) = match e.span() {
        Some(span) => (
            key_path_at(text, span.clone(), &message),
            Some(line_at(text, span.start)),
        ),
        None => (field_in_message(&message).unwrap_or_default(), None),
    };
    let hint = if message.contains("unknown field") {
        "remove or correct the key; every key is listed in rules/README.md".to_string()
    } else if message.contains("unknown variant") {
        "use one of the listed values (rules/README.md: metric catalogue, units)".to_string()
    } else {
        "see rules/README.md for the schema".to_string()
    };
    RulesError {
        file: file.to_string(),
        key,
        line,
        message,
        hint,
    }
}

fn line_at(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// The line of a top-level `key =`.
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
        .map(|i| i + 1)
}

/// The line of the `index`-th `[[name]]` header (or of `[name]` when `index` is `None`).
fn line_of_table(text: &str, name: &str, index: Option<usize>) -> Option<usize> {
    let header = match index {
        Some(_) => format!("[[{name}]]"),
        None => format!("[{name}]"),
    };
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == header)
        .nth(index.unwrap_or(0))
        .map(|(i, _)| i + 1)
}

/// `` `x` `` from "unknown field `x`" / "missing field `x`".
fn field_in_message(message: &str) -> Option<String> {
    ["unknown field `", "missing field `"].iter().find_map(|p| {
        let rest = &message[message.find(p)? + p.len()..];
        Some(rest[..rest.find('`')?].to_string())
    })
}

/// Dotted key path at a span: the enclosing table header (`criteria[2]`), the open inline
/// tables of the line, and the key itself (or the key whose value is at the span).
fn key_path_at(text: &str, span: std::ops::Range<usize>, message: &str) -> String {
    let start = span.start.min(text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line = &text[line_start..line_end];
    if line.trim_start().starts_with('[') {
        // The error is about the table itself (unknown table, missing field).
        let header = header_before(&text[..line_end]);
        let name = line.trim().trim_matches(|c| c == '[' || c == ']').trim();
        let field = field_in_message(message).filter(|f| !name.ends_with(f.as_str()));
        return join_key(&header, field);
    }
    let mut path: Vec<String> = vec![header_before(&text[..line_start])];
    path.extend(inline_keys(&text[line_start..start]));
    let spanned = text
        .get(span.clone())
        .unwrap_or("")
        .trim()
        .trim_matches('"');
    let is_key = text[span.end.min(text.len())..]
        .trim_start()
        .starts_with('=');
    if is_key {
        path.push(spanned.to_string());
    }
    let mut key = path
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join(".");
    if let Some(f) = field_in_message(message).filter(|f| !key.ends_with(f.as_str())) {
        key = join_key(&key, Some(f));
    }
    key
}

fn join_key(base: &str, field: Option<String>) -> String {
    match field {
        Some(f) if base.is_empty() => f,
        Some(f) => format!("{base}.{f}"),
        None => base.to_string(),
    }
}

/// The last table header in `before`, with array indices: `pack.sources[1]`, `criteria[0]`.
fn header_before(before: &str) -> String {
    let mut counts: HashMap<String, usize> = HashMap::new();
    let mut current = String::new();
    for line in before.lines() {
        let t = line.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let n = counts.entry(name.trim().to_string()).or_insert(0);
            current = format!("{}[{n}]", name.trim());
            *n += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            current = name.trim().to_string();
        }
    }
    current
}

/// Keys of the inline tables still open in `prefix` (a line up to the span), then the key
/// whose value starts at the end of `prefix`, if any.
fn inline_keys(prefix: &str) -> Vec<String> {
    let mut stack: Vec<String> = Vec::new();
    let (mut word, mut last_key) = (String::new(), None::<String>);
    let mut in_str = false;
    for c in prefix.chars() {
        if in_str {
            in_str = c != '"';
            continue;
        }
        match c {
            '"' => in_str = true,
            '=' => last_key = Some(std::mem::take(&mut word)),
            '{' => {
                stack.push(last_key.take().unwrap_or_default());
                word.clear();
            }
            '}' => {
                stack.pop();
                last_key = None;
                word.clear();
            }
            ',' => {
                last_key = None;
                word.clear();
            }
            c if c.is_alphanumeric() || c == '_' || c == '-' => word.push(c),
            _ => {}
        }
    }
    stack.extend(last_key);
    stack
}

/// Load-time checks of a deserialised pack; produces the typed parameters.
struct Validator<'a> {
    file: &'a str,
    text: &'a str,
}

impl Validator<'_> {
    fn err(
        &self,
        key: impl Into<String>,
        line: Option<usize>,
        message: impl Into<String>,
        hint: impl Into<String>,
    ) -> RulesError {
        RulesError {
            file: self.file.to_string(),
            key: key.into(),
            line,
            message: message.into(),
            hint: hint.into(),
        }
    }

    fn pack(&self, doc: &PackFile) -> Result<Vec<Compiled>, RulesError> {
        self.info(&doc.pack)?;
        self.network(&doc.test_network)?;
        self.operating_point(&doc.operating_point)?;
        self.cases(&doc.cases)?;
        self.measurement(&doc.measurement)?;
        self.current_limit(&doc.current_limit)?;
        let compiled = doc
            .criteria
            .iter()
            .enumerate()
            .map(|(i, c)| self.criterion(doc, i, c))
            .collect::<Result<Vec<_>, _>>()?;
        self.unique_ids(doc)?;
        self.classification(doc)?;
        self.overrides(doc)?;
        Ok(compiled)
    }

    fn info(&self, p: &PackInfo) -> Result<(), RulesError> {
        let line = line_of_table(self.text, "pack", None);
        let id_ok = !p.id.is_empty()
            && p.id
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "._-".contains(c));
        if !id_ok {
            return Err(self.err(
                "pack.id",
                line,
                format!("`{}` is not a pack id", p.id),
                "use lower-case letters, digits, '.', '_', '-'",
            ));
        }
        for (key, v) in [("pack.name", &p.name), ("pack.version", &p.version)] {
            if v.trim().is_empty() {
                return Err(self.err(key, line, "must not be empty", ""));
            }
        }
        if !(p.nominal_frequency_hz.is_finite() && p.nominal_frequency_hz > 0.0) {
            return Err(self.err(
                "pack.nominal_frequency_hz",
                line,
                format!("{} is not a frequency", p.nominal_frequency_hz),
                "e.g. 50.0 or 60.0 (Hz)",
            ));
        }
        for (i, s) in p.sources.iter().enumerate() {
            let line = line_of_table(self.text, "pack.sources", Some(i));
            if s.id.trim().is_empty() {
                return Err(self.err(
                    format!("pack.sources[{i}].id"),
                    line,
                    "must not be empty",
                    "",
                ));
            }
            if p.sources[..i].iter().any(|o| o.id == s.id) {
                return Err(self.err(
                    format!("pack.sources[{i}].id"),
                    line,
                    format!("duplicate source id `{}`", s.id),
                    "source ids must be unique",
                ));
            }
        }
        Ok(())
    }

    fn positive(&self, key: &str, line: Option<usize>, v: Option<f64>) -> Result<(), RulesError> {
        match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                Err(self.err(key, line, format!("{x} must be a finite number > 0"), ""))
            }
            _ => Ok(()),
        }
    }

    fn non_negative(
        &self,
        key: &str,
        line: Option<usize>,
        v: Option<f64>,
    ) -> Result<(), RulesError> {
        match v {
            Some(x) if !(x.is_finite() && x >= 0.0) => {
                Err(self.err(key, line, format!("{x} must be a finite number ≥ 0"), ""))
            }
            _ => Ok(()),
        }
    }

    fn range(&self, key: &str, line: Option<usize>, r: Option<Range>) -> Result<(), RulesError> {
        let Some(r) = r else { return Ok(()) };
        if r.min.iter().chain(r.max.iter()).any(|x| !x.is_finite()) {
            return Err(self.err(
                key,
                line,
                "range bounds must be finite numbers",
                "omit a bound for an open range",
            ));
        }
        if let (Some(a), Some(b)) = (r.min, r.max) {
            if a > b {
                return Err(self.err(key, line, format!("min {a} > max {b}"), ""));
            }
        }
        Ok(())
    }

    fn network(&self, n: &TestNetwork) -> Result<(), RulesError> {
        let line = line_of_table(self.text, "test_network", None);
        self.positive("test_network.scr", line, n.scr)?;
        self.positive("test_network.x_over_r", line, n.x_over_r)?;
        if let Some(t) = n.tolerance {
            self.non_negative("test_network.tolerance.scr_rel", line, t.scr_rel)?;
            self.non_negative("test_network.tolerance.x_over_r_rel", line, t.x_over_r_rel)?;
        }
        Ok(())
    }

    fn operating_point(&self, o: &OperatingPoint) -> Result<(), RulesError> {
        let line = line_of_table(self.text, "operating_point", None);
        self.range("operating_point.p_pre_pu", line, o.p_pre_pu)?;
        self.range("operating_point.q_pre_pu", line, o.q_pre_pu)?;
        self.range("operating_point.v_pre_pu", line, o.v_pre_pu)
    }

    fn cases(&self, cases: &[Case]) -> Result<(), RulesError> {
        for (i, c) in cases.iter().enumerate() {
            let (key, line) = (
                format!("cases[{i}]"),
                line_of_table(self.text, "cases", Some(i)),
            );
            if c.id.trim().is_empty() || cases[..i].iter().any(|o| o.id == c.id) {
                return Err(self.err(
                    format!("{key}.id"),
                    line,
                    format!("case id `{}` is empty or duplicate", c.id),
                    "",
                ));
            }
            let bad_jump = c
                .delta_theta_deg
                .iter()
                .find(|d| !(d.is_finite() && **d != 0.0 && d.abs() <= 180.0));
            if c.delta_theta_deg.is_empty() || bad_jump.is_some() {
                return Err(self.err(
                    format!("{key}.delta_theta_deg"),
                    line,
                    "needs non-zero jumps within ±180 deg",
                    "e.g. [-10.0, 10.0]",
                ));
            }
            if c.p_pre_pu.is_some_and(|p| !p.is_finite()) {
                return Err(self.err(
                    format!("{key}.p_pre_pu"),
                    line,
                    "must be a finite number",
                    "",
                ));
            }
            self.positive(&format!("{key}.spacing_s"), line, c.spacing_s)?;
            self.positive(&format!("{key}.scr"), line, c.scr)?;
            self.positive(&format!("{key}.x_over_r"), line, c.x_over_r)?;
        }
        Ok(())
    }

    fn measurement(&self, m: &Measurement) -> Result<(), RulesError> {
        let line = line_of_table(self.text, "measurement", None);
        if let Some([a, b]) = m.pre_window_s {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(self.err(
                    "measurement.pre_window_s",
                    line,
                    format!("[{a}, {b}] is not a window"),
                    "e.g. [-0.100, 0.0]",
                ));
            }
            if b != 0.0 {
                return Err(self.err(
                    "measurement.pre_window_s",
                    line,
                    format!("the window must end at the jump (0), not {b}"),
                    "src/measure.rs averages P_pre over [t0 − length, t0)",
                ));
            }
        }
        if let Some(f) = m.filter {
            match (f.kind, f.tau_s) {
                (FilterKind::Lowpass1, Some(t)) if t.is_finite() && t > 0.0 => {}
                (FilterKind::Lowpass1, _) => {
                    return Err(self.err(
                        "measurement.filter.tau_s",
                        line,
                        "lowpass1 needs a time constant > 0 s",
                        "e.g. filter = { kind = \"lowpass1\", tau_s = 0.001 }",
                    ));
                }
                (FilterKind::None, Some(_)) => {
                    return Err(self.err(
                        "measurement.filter.tau_s",
                        line,
                        "a time constant with kind = \"none\" has no effect",
                        "remove tau_s or use kind = \"lowpass1\"",
                    ));
                }
                (FilterKind::None, None) => {}
            }
        }
        self.non_negative("measurement.emt_delay_s", line, m.emt_delay_s)
    }

    fn current_limit(&self, c: &CurrentLimit) -> Result<(), RulesError> {
        let line = line_of_table(self.text, "current_limit", None);
        if !(c.fraction.is_finite() && c.fraction > 0.0 && c.fraction <= 2.0) {
            return Err(self.err(
                "current_limit.fraction",
                line,
                format!("{} is outside (0, 2]", c.fraction),
                "e.g. 0.98 (of the declared I_max)",
            ));
        }
        self.non_negative("current_limit.min_duration_s", line, Some(c.min_duration_s))
    }

    fn criterion(&self, doc: &PackFile, i: usize, c: &Criterion) -> Result<Compiled, RulesError> {
        let key = format!("criteria[{i}]");
        let line = line_of_table(self.text, "criteria", Some(i));
        if c.id.trim().is_empty() {
            return Err(self.err(format!("{key}.id"), line, "must not be empty", ""));
        }
        let Some(source) = doc.pack.sources.iter().find(|s| s.id == c.source) else {
            let ids: Vec<&str> = doc.pack.sources.iter().map(|s| s.id.as_str()).collect();
            return Err(self.err(
                format!("{key}.source"),
                line,
                format!("criterion `{}`: unknown source `{}`", c.id, c.source),
                format!(
                    "declare it in [[pack.sources]] (declared: {})",
                    ids.join(", ")
                ),
            ));
        };
        if c.provenance == Provenance::Verbatim && (!source.read || c.quote.trim().is_empty()) {
            return Err(self.err(
                format!("{key}.provenance"),
                line,
                format!("criterion `{}` is `verbatim` but its source `{}` was not read or it has no quote", c.id, source.id),
                "verbatim needs a source with read = true and the quoted words; otherwise use secondary, paper or interpretation",
            ));
        }
        self.range(&format!("{key}.when.p_pre_pu"), line, c.when.p_pre_pu)?;
        self.range(
            &format!("{key}.when.abs_delta_theta_deg"),
            line,
            c.when.abs_delta_theta_deg,
        )?;
        self.threshold(&key, line, c)?;
        self.params(doc, &key, line, c)
    }

    fn threshold(&self, key: &str, line: Option<usize>, c: &Criterion) -> Result<(), RulesError> {
        let metric = c.metric.as_str();
        let (dim, t) = match (c.metric.threshold_dim(), c.threshold) {
            (None, None) => return Ok(()),
            (None, Some(_)) => {
                return Err(self.err(
                    format!("{key}.threshold"),
                    line,
                    format!("metric `{metric}` takes no threshold"),
                    format!("its parameters are: {}", c.metric.param_keys()),
                ))
            }
            (Some(_), None) => {
                return Err(self.err(
                    format!("{key}.threshold"),
                    line,
                    format!("metric `{metric}` needs a threshold"),
                    "e.g. threshold = { min = { value = 0.2, unit = \"pu\" } }",
                ))
            }
            (Some(d), Some(t)) => (d, t),
        };
        if t.min.is_none() && t.max.is_none() {
            return Err(self.err(
                format!("{key}.threshold"),
                line,
                "needs `min` or `max` (or both)",
                "",
            ));
        }
        for (side, q) in [("min", t.min), ("max", t.max)] {
            let Some(q) = q else { continue };
            if !dim.units().contains(&q.unit) {
                let allowed: Vec<&str> = dim.units().iter().map(|u| u.as_str()).collect();
                return Err(self.err(
                    format!("{key}.threshold.{side}.unit"),
                    line,
                    format!("unit `{}` does not fit metric `{metric}`", q.unit.as_str()),
                    format!("use one of: {}", allowed.join(", ")),
                ));
            }
            if !q.value.is_finite() {
                return Err(self.err(
                    format!("{key}.threshold.{side}.value"),
                    line,
                    "must be a finite number",
                    "",
                ));
            }
        }
        if let (Some(a), Some(b)) = (t.min, t.max) {
            if a.unit == b.unit && a.value > b.value {
                return Err(self.err(
                    format!("{key}.threshold"),
                    line,
                    format!("min {} > max {}", a.value, b.value),
                    "",
                ));
            }
        }
        Ok(())
    }

    fn typed<T: serde::de::DeserializeOwned>(
        &self,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<T, RulesError> {
        toml::Value::Table(c.params.clone())
            .try_into::<T>()
            .map_err(|e| {
                let message = e.message().trim().to_string();
                self.err(
                    join_key(&format!("{key}.params"), field_in_message(&message)),
                    line,
                    format!("metric `{}`: {message}", c.metric.as_str()),
                    format!(
                        "parameters of `{}`: {}",
                        c.metric.as_str(),
                        c.metric.param_keys()
                    ),
                )
            })
    }

    fn time_param(
        &self,
        key: &str,
        line: Option<usize>,
        q: Option<Quantity>,
    ) -> Result<(), RulesError> {
        match q {
            Some(q) if !q.unit.is_time() => Err(self.err(
                format!("{key}.unit"),
                line,
                format!("unit `{}` is not a time", q.unit.as_str()),
                "use s, ms or cycle",
            )),
            Some(q) if !(q.value.is_finite() && q.value >= 0.0) => Err(self.err(
                format!("{key}.value"),
                line,
                "must be a finite time ≥ 0",
                "",
            )),
            _ => Ok(()),
        }
    }

    fn params(
        &self,
        doc: &PackFile,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<Compiled, RulesError> {
        let pk = format!("{key}.params");
        let nn = |name: &str, v: Option<f64>| self.non_negative(&format!("{pk}.{name}"), line, v);
        let time =
            |name: &str, q: Option<Quantity>| self.time_param(&format!("{pk}.{name}"), line, q);
        Ok(match c.metric {
            Metric::OpposingDirection => {
                let p: DirectionParams = self.typed(key, line, c)?;
                time("exempt_initial", p.exempt_initial)?;
                if let Some(r) = p
                    .excursion_tolerance_rel
                    .filter(|r| !(r.is_finite() && *r >= -1.0))
                {
                    let k = format!("{pk}.excursion_tolerance_rel");
                    return Err(self.err(
                        &k,
                        line,
                        format!("{r} must be a finite number ≥ −1 (−1: no excursion at all)"),
                        "",
                    ));
                }
                Compiled::Direction(p)
            }
            Metric::PeakOpposingChange => {
                let p: PeakParams = self.typed(key, line, c)?;
                time("window", p.window)?;
                Compiled::Peak
            }
            Metric::RiseTime => {
                let p: RiseParams = self.typed(key, line, c)?;
                if p.fraction.is_some_and(|f| !(f > 0.0 && f <= 1.0)) {
                    return Err(self.err(
                        format!("{pk}.fraction"),
                        line,
                        "must lie in (0, 1]",
                        "e.g. 0.9 for '90 % of the initial change'",
                    ));
                }
                time("exempt_initial", p.exempt_initial)?;
                Compiled::Rise(p)
            }
            Metric::SustainedDisplacement => {
                let p: SustainParams = self.typed(key, line, c)?;
                nn("band_pu", p.band_pu)?;
                Compiled::Sustain(p)
            }
            Metric::SettlesToPre => {
                let p: SettleParams = self.typed(key, line, c)?;
                nn("band_pu", p.band_pu)?;
                Compiled::Settle
            }
            Metric::DampingRatio => {
                self.typed::<NoParams>(key, line, c)?;
                Compiled::Damping
            }
            Metric::NoTrip => {
                let p: TripParams = self.typed(key, line, c)?;
                nn("i_min_pu", p.i_min_pu)?;
                time("tail", p.tail)?;
                Compiled::Trip(p)
            }
            Metric::NoMomentaryCessation => {
                let p: CessationParams = self.typed(key, line, c)?;
                nn("i_min_pu", p.i_min_pu)?;
                time("exempt_initial", p.exempt_initial)?;
                Compiled::Cessation(p)
            }
            Metric::CurrentWithinDeclaredLimit => {
                let p: LimitParams = self.typed(key, line, c)?;
                nn("tolerance_pu", p.tolerance_pu)?;
                Compiled::Limit(p)
            }
            Metric::OcpBoundConsistency => {
                let p: ConsistencyParams = self.typed(key, line, c)?;
                nn("tolerance_pu", p.tolerance_pu)?;
                nn("i_tolerance_pu", p.i_tolerance_pu)?;
                Compiled::Consistency(p)
            }
            Metric::DipVsOcpBound => {
                let p: DipRatioParams = self.typed(key, line, c)?;
                self.positive(&format!("{pk}.floor_pu"), line, p.floor_pu)?;
                Compiled::DipRatio(p)
            }
            Metric::Envelope => Compiled::Envelope(Box::new(self.envelope(doc, key, line, c)?)),
        })
    }

    fn envelope(
        &self,
        doc: &PackFile,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<EnvelopeCfg, RulesError> {
        let pk = format!("{key}.params");
        let raw: EnvelopeRaw = self.typed(key, line, c)?;
        for (name, q) in [
            ("emt_delay", raw.emt_delay),
            ("horizon", raw.horizon),
            ("start_offset", raw.start_offset),
            ("dt", raw.dt),
        ] {
            self.time_param(&format!("{pk}.{name}"), line, q)?;
        }
        let f = doc.pack.nominal_frequency_hz;
        if raw
            .dt
            .and_then(|q| q.seconds(f))
            .is_some_and(|dt| dt <= 0.0)
        {
            return Err(self.err(
                format!("{pk}.dt"),
                line,
                "the envelope time step must be > 0",
                "e.g. dt = { value = 1.0, unit = \"ms\" }",
            ));
        }
        self.non_negative(&format!("{pk}.tol_pu"), line, raw.tol_pu)?;
        let Some(scr) = doc.test_network.scr else {
            return Err(self.err(
                "test_network.scr",
                line_of_table(self.text, "test_network", None),
                format!("criterion `{}` (envelope) needs the grid SCR", c.id),
                "set [test_network].scr; the test's declared SCR (Context::scr) overrides it",
            ));
        };
        let cfg = EnvelopeCfg {
            raw,
            emt_default_s: doc
                .measurement
                .emt_delay_s
                .unwrap_or(envelope::DYCOV_EMT_DELAY_S),
            scr_default: scr,
        };
        self.envelope_sample(&pk, line, &cfg, f)?;
        Ok(cfg)
    }

    /// Runs src/envelope.rs's own validation on the pack's parameters (with a sample jump and
    /// P0 inside the power limits), so a bad D/H/limit is a load error.
    fn envelope_sample(
        &self,
        pk: &str,
        line: Option<usize>,
        cfg: &EnvelopeCfg,
        f_nom: f64,
    ) -> Result<(), RulesError> {
        let m = sample_measurements();
        let mut p = envelope_params(cfg, &sample_context(&m, f_nom), 0.0);
        p.p0_pu = 0.5 * (p.p_min_pu + p.p_max_pu);
        p.validate().map_err(|e| {
            let field = match &e {
                crate::Error::Settings { field, .. } => envelope_key(field),
                _ => "",
            };
            self.err(
                join_key(pk, (!field.is_empty()).then(|| field.to_string())),
                line,
                e.to_string(),
                "see the envelope parameters in rules/README.md",
            )
        })
    }

    fn unique_ids(&self, doc: &PackFile) -> Result<(), RulesError> {
        for (i, c) in doc.criteria.iter().enumerate() {
            if doc.criteria[..i].iter().any(|o| o.id == c.id) {
                return Err(self.err(
                    format!("criteria[{i}].id"),
                    line_of_table(self.text, "criteria", Some(i)),
                    format!("duplicate criterion id `{}`", c.id),
                    "criterion ids must be unique",
                ));
            }
        }
        Ok(())
    }

    fn classification(&self, doc: &PackFile) -> Result<(), RulesError> {
        let c = &doc.classification;
        let line = line_of_table(self.text, "classification", None);
        if let Some(t) = c
            .tolerance_rel
            .filter(|t| !(t.is_finite() && (0.0..=1.0).contains(t)))
        {
            return Err(self.err(
                "classification.tolerance_rel",
                line,
                format!("{t} is outside [0, 1]"),
                "e.g. 0.15 for 'within 15 %'",
            ));
        }
        let lists = [
            ("data_inconsistent", &c.data_inconsistent),
            ("control_deficiency", &c.control_deficiency),
            ("insufficient_margin", &c.insufficient_margin),
        ];
        for (name, ids) in lists {
            if let Some(bad) = ids
                .iter()
                .find(|id| !doc.criteria.iter().any(|cr| &cr.id == *id))
            {
                return Err(self.err(
                    format!("classification.{name}"),
                    line,
                    format!("unknown criterion id `{bad}`"),
                    "list ids of [[criteria]] entries",
                ));
            }
        }
        Ok(())
    }

    fn overrides(&self, doc: &PackFile) -> Result<(), RulesError> {
        match collect_overrides(doc, doc.pack.nominal_frequency_hz).1 {
            None => Ok(()),
            Some((i, message)) => Err(self.err(
                format!("criteria[{i}].params"),
                line_of_table(self.text, "criteria", Some(i)),
                message,
                "src/measure.rs measures each quantity once per trace: give every criterion the same value",
            )),
        }
    }
}

/// src/envelope.rs's field names (command-line spelling) → pack parameter keys.
fn envelope_key(field: &str) -> &'static str {
    match field {
        "d" => "d",
        "h" => "h_s",
        "xeff" => "xeff_pu",
        "scr" => "scr",
        "ratio-min" => "ratio_min",
        "ratio-max" => "ratio_max",
        "margin-high" => "margin_high",
        "margin-low" => "margin_low",
        "tunnel-pn" => "tunnel_pn_pu",
        "tunnel-variation" => "tunnel_variation",
        "p-min" => "p_min_pu",
        "p-max" => "p_max_pu",
        "emt-delay" => "emt_delay",
        "wb" => "wb_rad_s",
        "u0" => "u0_pu",
        "ugr" => "ugr_pu",
        _ => "",
    }
}

/// Measurements used only to validate envelope parameters at load.
fn sample_measurements() -> Measurements {
    Measurements {
        t0_s: 0.0,
        p_pre_pu: 0.0,
        initial_excursion_pu: 0.0,
        t_lim_s: None,
        p_min_window_pu: 0.0,
        dip_window_pu: 0.0,
        i2_max_pu: 0.0,
        peak_opposing_change_pu: 0.0,
        t_peak_s: 0.0,
        initial_change_pu: 0.0,
        rise_time_s: None,
        displaced_s: None,
        settling_time_s: None,
        damping_ratio: None,
        min_i2_pu: 0.0,
        momentary_cessation: false,
        returns: true,
    }
}

fn sample_context(m: &Measurements, f_nom_hz: f64) -> Context<'_> {
    Context {
        m,
        dtheta_deg: -10.0,
        p_pre_pu: 0.0,
        current_limited: false,
        f_nom_hz,
        i_max_declared_pu: 1.0,
        dip_bound_pu: None,
        geometric_dip_predicted_pu: 0.0,
        scr: None,
        time_s: &[],
        p_poi_pu: &[],
        i2_pu: &[],
    }
}

/// The pack's measurement settings at `f_nom_hz`, first value wins; the second element is the
/// first conflict found: (criterion index, message).
fn collect_overrides(doc: &PackFile, f_nom_hz: f64) -> (MeasureOverrides, Option<(usize, String)>) {
    let meas = &doc.measurement;
    let mut o = MeasureOverrides {
        pre_window_s: meas.pre_window_s.map(|[a, b]| b - a),
        filter_tau_s: meas.filter.map(|f| match f.kind {
            FilterKind::None => 0.0,
            FilterKind::Lowpass1 => f.tau_s.unwrap_or(0.0),
        }),
        t0: meas.t0,
        emt_delay_s: meas.emt_delay_s,
        ..MeasureOverrides::default()
    };
    let mut owners: HashMap<&'static str, usize> = HashMap::new();
    let mut conflict = None;
    let secs = |q: Option<Quantity>| q.and_then(|q| q.seconds(f_nom_hz));
    for (i, c) in doc.criteria.iter().enumerate() {
        let wants: Vec<(&'static str, Option<f64>)> = match c.metric {
            Metric::OpposingDirection => {
                let p = params_of::<DirectionParams>(c);
                vec![
                    ("initial_window_s", secs(p.exempt_initial)),
                    ("exempt_s", secs(p.exempt_initial)),
                ]
            }
            Metric::RiseTime => vec![("exempt_s", secs(params_of::<RiseParams>(c).exempt_initial))],
            Metric::PeakOpposingChange => {
                vec![("peak_window_s", secs(params_of::<PeakParams>(c).window))]
            }
            Metric::SustainedDisplacement => {
                vec![("displaced_band_pu", params_of::<SustainParams>(c).band_pu)]
            }
            Metric::SettlesToPre => vec![("settle_band_pu", params_of::<SettleParams>(c).band_pu)],
            Metric::NoMomentaryCessation => {
                vec![("cessation_pu", params_of::<CessationParams>(c).i_min_pu)]
            }
            _ => Vec::new(),
        };
        for (field, v) in wants {
            let Some(v) = v else { continue };
            let slot = override_slot(&mut o, field);
            match *slot {
                None => {
                    *slot = Some(v);
                    owners.insert(field, i);
                }
                Some(old) if (old - v).abs() > 1e-12 * old.abs().max(1.0) && conflict.is_none() => {
                    let first = owners
                        .get(field)
                        .map_or(String::new(), |&j| doc.criteria[j].id.clone());
                    conflict = Some((
                        i,
                        format!(
                            "criterion `{}` sets {field} = {} but criterion `{first}` set {}",
                            c.id,
                            num(v),
                            num(old)
                        ),
                    ));
                }
                Some(_) => {}
            }
        }
    }
    (o, conflict)
}

fn override_slot<'a>(o: &'a mut MeasureOverrides, field: &str) -> &'a mut Option<f64> {
    match field {
        "initial_window_s" => &mut o.initial_window_s,
        "exempt_s" => &mut o.exempt_s,
        "peak_window_s" => &mut o.peak_window_s,
        "displaced_band_pu" => &mut o.displaced_band_pu,
        "settle_band_pu" => &mut o.settle_band_pu,
        _ => &mut o.cessation_pu,
    }
}

/// A criterion's typed parameters, defaults on error (only called after validation).
fn params_of<T: serde::de::DeserializeOwned + Default>(c: &Criterion) -> T {
    toml::Value::Table(c.params.clone())
        .try_into()
        .unwrap_or_default()
}
