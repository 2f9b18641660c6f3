//! What the vendor declares about one test, as overrides over the library defaults: the
//! conditions file of `gfmcheck check` (TOML, `schema = "gfmcheck.conditions/1"`) and the
//! command-line flags are the same types. Each section below is one group of settings,
//! written once: serde reads it from the file, and with the `cli` feature clap derives its
//! flags from the same fields (the doc comments are the flags' help). Each group has one
//! `apply` that writes the fields it holds onto the library's settings, so "file, then flags,
//! then defaults" is: defaults, `apply(file)`, `apply(flags)` ([`Declaration::apply`]).
//! Unknown keys are errors naming the key and its line.
//!
//! ```toml
//! schema = "gfmcheck.conditions/1"
//! [test]
//! dtheta_deg = -25.0      # jump of the infinite bus (deg)
//! jump_time_s = 0.5       # or map an angle channel and let it be detected
//! i_max_pu = 1.5          # declared terminal current capability
//! i_th_pu = 1.2           # limiter engagement threshold
//! measurement_point = "poi"   # where P and |i2| were measured ("pom", "gep", "terminal")
//! [network]
//! scr = 3.0
//! xr = 6.0
//! l2_pu = 0.15
//! r2_pu = 0.025           # default L2/(X/R)
//! zg = "reactance"        # or "magnitude"
//! f_nom_hz = 60.0
//! filter = { l1_pu = 0.1, r1_pu = 0.0, cf_pu = 0.05, rf_pu = 0.0 }   # optional LC filter
//! source_x_pu = 0.15      # inverter source (virtual) reactance: geometric dip only; default 0
//! source_r_pu = 0.03
//! [operating_point]
//! p_pre_pu = 1.0
//! q_pre_pu = 0.0
//! pq_ref = "poi"          # "grid", "terminal"; or separately:
//! p_ref = "poi"           # where P_pre is referenced
//! q_ref = "grid"          # where Q_pre is referenced
//! [trace]
//! map = { p_poi = "P_POI_MW", i2 = "I_POI_kA" }
//! p_unit = "MW"           # when the file states none
//! p_base_mw = 100.0
//! i_base_ka = 0.25        # rated RMS current
//! peak_base = false
//! i_values_peak = false
//! sign = "generator"      # or "load"
//! filter_ms = 1.0         # first-order low-pass applied by gfmcheck
//! vendor_filtered = false
//! input_format = "csv"    # override detection
//! mcap_time_field = "t"
//! dedupe_time = false
//! [bound]                 # convention overrides, as the bound commands' flags
//! window_start = "ideal_recovery"
//! rate_anchor = true
//! [unit]                  # the unit's own parameters for an envelope pack (RTE DyCoV)
//! d = 152.0
//! h = 2.0                 # s
//! xeff_pu = 0.25
//! phase_jump_power_pu = 0.3   # declared Active Phase Jump Power (NESO pack)
//! ```
//!
//! This module parses and applies declarations; it does not read traces or solve anything.

use crate::bound::{BoundSettings, RefOrigin, WindowStart};
use crate::conditions::{GridImpedance, LcFilter, PqReference, TestConditions};
use crate::error::{sanitize, InputError, Location};
use crate::mapping::{MappingSpec, SignConvention};
use crate::toml_spans::Spans;
use crate::trace::{Format, ReadOptions};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The schema string this version reads.
pub const SCHEMA: &str = "gfmcheck.conditions/1";

/// A declaration: the conditions file, or the flags, or both merged by applying one after the
/// other.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Declaration {
    /// Must be [`SCHEMA`] when present.
    pub schema: Option<String>,
    /// The test itself.
    #[serde(default)]
    pub test: TestSection,
    /// The test network.
    #[serde(default)]
    pub network: NetworkSection,
    /// The pre-disturbance operating point.
    #[serde(default)]
    pub operating_point: OperatingPointSection,
    /// How to read and map the trace.
    #[serde(default)]
    pub trace: TraceSection,
    /// Bound convention overrides.
    #[serde(default)]
    pub bound: BoundSection,
    /// The unit's own parameters for envelope packs (RTE DyCoV).
    #[serde(default)]
    pub unit: UnitSection,
}

/// `[unit]`: the unit's own swing-equation parameters for a pack's envelope criterion (RTE
/// DyCoV: Producer.ini `[GFM Parameters]`); given, they replace the pack's example values, so
/// the band is the unit's.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(
    feature = "cli",
    command(next_help_heading = "Unit parameters (envelope and NESO packs)")
)]
#[serde(deny_unknown_fields)]
pub struct UnitSection {
    /// Damping D of the unit's reference swing equation (pu), for envelope packs [default: the pack's]
    #[cfg_attr(
        feature = "cli",
        arg(id = "unit_d", long = "unit-d", value_name = "PU")
    )]
    pub d: Option<f64>,
    /// Inertia constant H of the unit (s), for envelope packs [default: the pack's]
    #[cfg_attr(feature = "cli", arg(id = "unit_h", long = "unit-h", value_name = "S"))]
    #[serde(rename = "h")]
    pub h_s: Option<f64>,
    /// Effective reactance Xeff of the unit (pu), for envelope packs [default: the pack's]
    #[cfg_attr(
        feature = "cli",
        arg(id = "unit_xeff", long = "unit-xeff", value_name = "PU")
    )]
    pub xeff_pu: Option<f64>,
    /// The unit's declared Active Phase Jump Power for the test's jump (pu), for packs that
    /// compare with it (NESO GB grid forming)
    #[cfg_attr(
        feature = "cli",
        arg(
            id = "unit_phase_jump_power",
            long = "unit-phase-jump-power",
            value_name = "PU"
        )
    )]
    pub phase_jump_power_pu: Option<f64>,
}

impl UnitSection {
    /// Fields given here win over `other`'s (flags over the file).
    pub fn or(self, other: Self) -> Self {
        Self {
            d: self.d.or(other.d),
            h_s: self.h_s.or(other.h_s),
            xeff_pu: self.xeff_pu.or(other.xeff_pu),
            phase_jump_power_pu: self.phase_jump_power_pu.or(other.phase_jump_power_pu),
        }
    }
}

/// `[test]`: the jump and the declared current capability.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(feature = "cli", command(next_help_heading = "Test conditions"))]
#[serde(deny_unknown_fields)]
pub struct TestSection {
    /// Phase jump of the infinite bus (degrees; negative = grid angle steps back) [default: -25]
    #[cfg_attr(
        feature = "cli",
        arg(long = "dtheta", value_name = "DEG", allow_hyphen_values = true)
    )]
    pub dtheta_deg: Option<f64>,
    /// Jump instant in trace time (s) (`check --jump-time`).
    #[cfg_attr(feature = "cli", arg(skip))]
    pub jump_time_s: Option<f64>,
    /// Declared terminal current capability I_max (pu) (`check --i-max`).
    #[cfg_attr(feature = "cli", arg(skip))]
    pub i_max_pu: Option<f64>,
    /// Limiter engagement threshold I_th (pu) [default: 1.2]
    #[cfg_attr(feature = "cli", arg(long = "i-th", value_name = "PU"))]
    pub i_th_pu: Option<f64>,
    /// Where the trace's P and |i2| were measured, checked against the pack's case list
    /// [default: not declared]
    #[cfg_attr(feature = "cli", arg(long = "measurement-point", value_enum))]
    pub measurement_point: Option<crate::conditions::MeasurementPoint>,
}

/// `[network]`: the test network (defaults: the paper's base case).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(feature = "cli", command(next_help_heading = "Test conditions"))]
#[serde(deny_unknown_fields)]
pub struct NetworkSection {
    /// Short-circuit ratio at the POI [default: 3]
    #[cfg_attr(feature = "cli", arg(long))]
    pub scr: Option<f64>,
    /// X/R ratio of the grid impedance [default: 6]
    #[cfg_attr(feature = "cli", arg(long))]
    pub xr: Option<f64>,
    /// Transformer (MVT+GSU) reactance L2 (pu) [default: 0.15]
    #[cfg_attr(feature = "cli", arg(long = "l2", value_name = "PU"))]
    pub l2_pu: Option<f64>,
    /// Transformer resistance R2 (pu) [default: L2/(X/R)]
    #[cfg_attr(feature = "cli", arg(long = "r2", value_name = "PU"))]
    pub r2_pu: Option<f64>,
    /// SCR to grid impedance: `reactance` Lg = 1/SCR (paper), `magnitude` |Zg| = 1/SCR [default: reactance]
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub zg: Option<GridImpedance>,
    /// Nominal frequency (Hz) [default: 60]
    #[cfg_attr(feature = "cli", arg(long = "f-nom", value_name = "HZ"))]
    pub f_nom_hz: Option<f64>,
    /// Optional inverter LC filter.
    #[cfg_attr(feature = "cli", command(flatten))]
    pub filter: Option<FilterSection>,
    /// The inverter's effective source reactance behind which its internal voltage is frozen
    /// in the first cycle (pu); only predicts the geometric dip [default: 0, a stiff terminal]
    #[cfg_attr(feature = "cli", arg(long = "source-x", value_name = "PU"))]
    pub source_x_pu: Option<f64>,
    /// Resistance of that source impedance (pu) [default: 0]
    #[cfg_attr(feature = "cli", arg(long = "source-r", value_name = "PU"))]
    pub source_r_pu: Option<f64>,
}

/// `[network] filter = { … }`: the optional LC filter (needs L1 and Cf).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct FilterSection {
    /// LC filter: inverter-side choke reactance L1 (pu); needs --cf
    #[cfg_attr(
        feature = "cli",
        arg(long = "l1", value_name = "PU", requires = "cf_pu")
    )]
    #[serde(deserialize_with = "present")]
    pub l1_pu: Option<f64>,
    /// LC filter: choke resistance R1 (pu) [default: 0]
    #[cfg_attr(
        feature = "cli",
        arg(long = "r1", value_name = "PU", requires = "l1_pu")
    )]
    pub r1_pu: Option<f64>,
    /// LC filter: capacitor susceptance Cf (pu); needs --l1
    #[cfg_attr(
        feature = "cli",
        arg(long = "cf", value_name = "PU", requires = "l1_pu")
    )]
    #[serde(deserialize_with = "present")]
    pub cf_pu: Option<f64>,
    /// LC filter: capacitor ESR Rf (pu) [default: 0]
    #[cfg_attr(
        feature = "cli",
        arg(long = "rf", value_name = "PU", requires = "l1_pu")
    )]
    pub rf_pu: Option<f64>,
}

/// `[operating_point]`: the pre-disturbance operating point.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(feature = "cli", command(next_help_heading = "Test conditions"))]
#[serde(deny_unknown_fields)]
pub struct OperatingPointSection {
    /// Pre-disturbance active power (pu, generator convention) [default: 1]
    #[cfg_attr(
        feature = "cli",
        arg(long = "p-pre", value_name = "PU", allow_hyphen_values = true)
    )]
    pub p_pre_pu: Option<f64>,
    /// Pre-disturbance reactive power (pu, generator convention) [default: 0]
    #[cfg_attr(
        feature = "cli",
        arg(long = "q-pre", value_name = "PU", allow_hyphen_values = true)
    )]
    pub q_pre_pu: Option<f64>,
    /// Where P_pre and Q_pre are referenced: shorthand for --p-ref and --q-ref [default: poi]
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub pq_ref: Option<PqReference>,
    /// Where P_pre is referenced (overrides --pq-ref) [default: poi]
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub p_ref: Option<PqReference>,
    /// Where Q_pre is referenced (overrides --pq-ref) [default: poi]
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub q_ref: Option<PqReference>,
}

/// `[trace]`: how to read and map the trace.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(
    feature = "cli",
    command(next_help_heading = "Measurement: trace reading and channel mapping")
)]
#[serde(deny_unknown_fields)]
pub struct TraceSection {
    /// Channel mapping `key = "expression"` (`check --map KEY=EXPR`).
    #[cfg_attr(feature = "cli", arg(skip))]
    #[serde(default)]
    pub map: BTreeMap<String, String>,
    /// Power unit when the file states none (MW, kW, W, pu)
    #[cfg_attr(feature = "cli", arg(long))]
    pub p_unit: Option<String>,
    /// Current unit when the file states none (kA, A, pu)
    #[cfg_attr(feature = "cli", arg(long))]
    pub i_unit: Option<String>,
    /// Power base (MW)
    #[cfg_attr(feature = "cli", arg(long, value_name = "MW"))]
    pub p_base_mw: Option<f64>,
    /// Current base, rated RMS unless --peak-base (kA)
    #[cfg_attr(feature = "cli", arg(long, value_name = "KA"))]
    pub i_base_ka: Option<f64>,
    /// The current base is a peak value
    #[cfg_attr(feature = "cli", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    pub peak_base: Option<bool>,
    /// A current-magnitude channel holds peak values
    #[cfg_attr(feature = "cli", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    pub i_values_peak: Option<bool>,
    /// Sign convention of the file's power
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub sign: Option<SignConvention>,
    /// First-order low-pass applied to P_poi and |i2| (ms)
    #[cfg_attr(feature = "cli", arg(long, value_name = "MS"))]
    pub filter_ms: Option<f64>,
    /// The vendor already filtered the data
    #[cfg_attr(feature = "cli", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    pub vendor_filtered: Option<bool>,
    /// The trace has no current channel (a power-only submission): run what needs only P_poi
    #[cfg_attr(feature = "cli", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    pub no_current: Option<bool>,
    /// Reader settings (also what `inspect` takes).
    #[cfg_attr(feature = "cli", command(flatten))]
    #[serde(flatten)]
    pub read: ReadSection,
}

/// The reader part of `[trace]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(
    feature = "cli",
    command(next_help_heading = "Measurement: trace reading and channel mapping")
)]
pub struct ReadSection {
    /// Input format, overriding detection from extension and magic bytes
    #[cfg_attr(feature = "cli", arg(long, value_enum, value_name = "FORMAT"))]
    pub input_format: Option<Format>,
    /// MCAP: message field holding simulation time in seconds (default: log_time)
    #[cfg_attr(feature = "cli", arg(long, value_name = "FIELD"))]
    pub mcap_time_field: Option<String>,
    /// On repeated time stamps keep the last sample instead of failing
    #[cfg_attr(feature = "cli", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    pub dedupe_time: Option<bool>,
    /// Keep only this channel (repeatable; e.g. an MCAP `/topic.field`); the others are not
    /// retained in memory
    #[cfg_attr(feature = "cli", arg(long, value_name = "CHANNEL"))]
    #[serde(default)]
    pub keep: Vec<String>,
}

/// `[bound]`: conventions and weights of the bound (defaults and reasons:
/// [`BoundSettings`] and docs/paper-reproduction.md).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[cfg_attr(feature = "cli", command(next_help_heading = "Bound conventions"))]
#[serde(deny_unknown_fields)]
pub struct BoundSection {
    /// Price the step from vc(0+) to the first Phase-2 voltage in the rate term [default: on]
    #[cfg_attr(feature = "cli", arg(long, value_name = "on|off", value_parser = clap::builder::BoolishValueParser::new()))]
    pub rate_anchor: Option<bool>,
    /// Seconds excluded at the end of the horizon from the P_min window [default: 0.01]
    #[cfg_attr(feature = "cli", arg(long = "window-tail", value_name = "S"))]
    pub window_tail_s: Option<f64>,
    /// Start of the P_min window [default: ideal-recovery]
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub window_start: Option<WindowStart>,
    /// Time origin of the voltage reference vc_ref [default: tlim]
    #[cfg_attr(feature = "cli", arg(long, value_enum))]
    pub ref_origin: Option<RefOrigin>,
    /// Finest discretisation step, at t_lim (s) [default: 5e-5]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "step",
            help_heading = "Advanced solver settings",
            value_name = "S"
        )
    )]
    pub step_s: Option<f64>,
    /// Grading length: the step has doubled this long after t_lim (s) [default: 0.005]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "grading",
            help_heading = "Advanced solver settings",
            value_name = "S"
        )
    )]
    pub grading_s: Option<f64>,
    /// OCP horizon T (s) [default: 3·tau-sync]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "horizon",
            help_heading = "Advanced solver settings",
            value_name = "S"
        )
    )]
    pub horizon_s: Option<f64>,
    /// Terminal-voltage limit V_max (pu) [default: 1.3]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "v-max",
            help_heading = "Advanced solver settings",
            value_name = "PU"
        )
    )]
    pub v_max_pu: Option<f64>,
    /// Terminal-penalty weight w_T [default: 10]
    #[cfg_attr(feature = "cli", arg(long, help_heading = "Advanced solver settings"))]
    pub w_t: Option<f64>,
    /// Rate-regulariser weight w_r (s²) [default: 1e-4]
    #[cfg_attr(feature = "cli", arg(long, help_heading = "Advanced solver settings"))]
    pub w_r: Option<f64>,
    /// Re-synchronisation time constant τ_sync (s) [default: 0.02]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "tau-sync",
            help_heading = "Advanced solver settings",
            value_name = "S"
        )
    )]
    pub tau_sync_s: Option<f64>,
    /// Radial (magnitude) weight of Q_T [default: 1]
    #[cfg_attr(feature = "cli", arg(long, help_heading = "Advanced solver settings"))]
    pub q_radial: Option<f64>,
    /// Tangential (angle, per rad²) weight of Q_T [default: 0.5]
    #[cfg_attr(feature = "cli", arg(long, help_heading = "Advanced solver settings"))]
    pub q_tangential: Option<f64>,
    /// A Phase-2 excursion below P_pre by more than this is a dip (pu) [default: 1e-4]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "dip-tol",
            help_heading = "Advanced solver settings",
            value_name = "PU"
        )
    )]
    pub dip_tol_pu: Option<f64>,
    /// A monotone rise of the trace's P_poi (and of the optimum read like it) at the Phase-2
    /// window's start, back at P_pre within this long, is the geometric dip's tail, not a
    /// Phase-2 dip (s) [default: 1e-4]
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "geometric-tail",
            help_heading = "Advanced solver settings",
            value_name = "S"
        )
    )]
    pub geometric_tail_s: Option<f64>,
}

/// A key that must be present although its type is optional (the flag's is).
fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    f64::deserialize(d).map(Some)
}

/// Writes `v` into `slot` when given: how every override is applied.
pub(crate) fn set<T>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}

impl TestSection {
    /// The jump onto the conditions (degrees converted here) and I_th onto the bound.
    pub fn apply(&self, c: &mut TestConditions, s: &mut BoundSettings) {
        set(&mut c.dtheta_rad, self.dtheta_deg.map(f64::to_radians));
        set(&mut s.i_th_pu, self.i_th_pu);
    }
}

impl NetworkSection {
    /// The network onto the conditions.
    pub fn apply(&self, c: &mut TestConditions) {
        set(&mut c.scr, self.scr);
        set(&mut c.xr, self.xr);
        set(&mut c.l2_pu, self.l2_pu);
        c.r2_pu = self.r2_pu.or(c.r2_pu);
        set(&mut c.zg, self.zg);
        set(&mut c.f_nom_hz, self.f_nom_hz);
        set(&mut c.source_x_pu, self.source_x_pu);
        set(&mut c.source_r_pu, self.source_r_pu);
        // Both are present: clap `requires` them of each other, serde requires them in a file.
        if let Some((f, l1_pu, cf_pu)) = self.filter.and_then(|f| Some((f, f.l1_pu?, f.cf_pu?))) {
            c.filter = Some(LcFilter {
                l1_pu,
                r1_pu: f.r1_pu.unwrap_or(0.0),
                cf_pu,
                rf_pu: f.rf_pu.unwrap_or(0.0),
            });
        }
    }
}

impl OperatingPointSection {
    /// The operating point onto the conditions.
    pub fn apply(&self, c: &mut TestConditions) {
        set(&mut c.p_pre_pu, self.p_pre_pu);
        set(&mut c.q_pre_pu, self.q_pre_pu);
        set(&mut c.p_ref, self.p_ref.or(self.pq_ref));
        set(&mut c.q_ref, self.q_ref.or(self.pq_ref));
    }
}

impl ReadSection {
    /// The reader settings onto the options.
    pub fn apply(&self, o: &mut ReadOptions) {
        o.format = self.input_format.or(o.format);
        o.mcap_time_field = self.mcap_time_field.clone().or(o.mcap_time_field.take());
        set(&mut o.dedupe_time, self.dedupe_time);
        if !self.keep.is_empty() {
            o.keep = Some(self.keep.clone());
        }
    }
}

impl TraceSection {
    /// The mapping settings onto the spec (the jump instant comes from `[test]`).
    pub fn apply(&self, m: &mut MappingSpec) {
        m.map
            .extend(self.map.iter().map(|(k, v)| (k.clone(), v.clone())));
        m.p_unit = self.p_unit.clone().or(m.p_unit.take());
        m.i_unit = self.i_unit.clone().or(m.i_unit.take());
        m.p_base_mw = self.p_base_mw.or(m.p_base_mw);
        m.i_base_ka = self.i_base_ka.or(m.i_base_ka);
        set(&mut m.peak_base, self.peak_base);
        set(&mut m.i_values_peak, self.i_values_peak);
        set(&mut m.sign, self.sign);
        m.filter_ms = self.filter_ms.or(m.filter_ms);
        set(&mut m.vendor_filtered, self.vendor_filtered);
        set(&mut m.no_current, self.no_current);
    }
}

impl BoundSection {
    /// The conventions onto the bound settings.
    pub fn apply(&self, s: &mut BoundSettings) {
        set(&mut s.rate_anchor, self.rate_anchor);
        set(&mut s.window_tail_s, self.window_tail_s);
        set(&mut s.window_start, self.window_start);
        set(&mut s.ref_origin, self.ref_origin);
        set(&mut s.step_s, self.step_s);
        set(&mut s.grading_s, self.grading_s);
        s.horizon_s = self.horizon_s.or(s.horizon_s);
        set(&mut s.v_max_pu, self.v_max_pu);
        set(&mut s.w_t, self.w_t);
        set(&mut s.w_r, self.w_r);
        set(&mut s.tau_sync_s, self.tau_sync_s);
        set(&mut s.q_radial, self.q_radial);
        set(&mut s.q_tangential, self.q_tangential);
        set(&mut s.dip_tol_pu, self.dip_tol_pu);
        set(&mut s.geometric_tail_s, self.geometric_tail_s);
    }
}

/// The library settings a declaration resolves to.
#[derive(Debug, Clone, Default)]
pub struct Resolved {
    /// Declared test conditions.
    pub conditions: TestConditions,
    /// Bound settings (I_th and conventions).
    pub bound: BoundSettings,
    /// Reader options.
    pub read: ReadOptions,
    /// Channel mapping.
    pub mapping: MappingSpec,
}

impl Declaration {
    /// Parses `text` of the file `file`; errors name the key and its line.
    pub fn parse(file: &str, text: &str) -> Result<Self, InputError> {
        let spans = Spans::parse(text);
        let d: Declaration = toml::from_str(text).map_err(|e| {
            spans.error(
                file,
                &e,
                "see the schema in docs/conditions.md; unknown keys are errors",
            )
        })?;
        match d.schema.as_deref() {
            None | Some(SCHEMA) => Ok(d),
            Some(other) => Err(InputError::new(
                file,
                spans.line("schema").map(Location::Line),
                format!("schema '{}' is not supported", sanitize(other)),
                format!("use schema = \"{SCHEMA}\""),
            )
            .at_key("schema")),
        }
    }

    /// Writes every field this declaration gives onto `r` (others are left as they are).
    pub fn apply(&self, r: &mut Resolved) {
        self.test.apply(&mut r.conditions, &mut r.bound);
        self.network.apply(&mut r.conditions);
        self.operating_point.apply(&mut r.conditions);
        self.bound.apply(&mut r.bound);
        self.trace.read.apply(&mut r.read);
        self.trace.apply(&mut r.mapping);
        r.mapping.jump_time_s = self.test.jump_time_s.or(r.mapping.jump_time_s);
    }

    /// Defaults, then each declaration in order (later ones win: the file, then the flags).
    pub fn resolve<'a>(layers: impl IntoIterator<Item = &'a Declaration>) -> Resolved {
        let mut r = Resolved {
            conditions: TestConditions::new(),
            ..Resolved::default()
        };
        for d in layers {
            d.apply(&mut r);
        }
        r
    }
}
