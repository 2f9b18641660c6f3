//! The conditions file of `gfmcheck check`: what the vendor declares about one test, in TOML
//! (`schema = "gfmcheck.conditions/1"`). Unknown keys are errors. Every field is optional
//! here; command-line flags override the file, and whatever neither gives takes the library
//! default (the paper's base case, [`crate::bound::BoundSettings::default`]).
//!
//! ```toml
//! schema = "gfmcheck.conditions/1"
//! [test]
//! dtheta_deg = -25.0      # jump of the infinite bus (deg)
//! jump_time_s = 0.5       # or map an angle channel and let it be detected
//! i_max_pu = 1.5          # declared terminal current capability
//! i_th_pu = 1.2           # limiter engagement threshold
//! [network]
//! scr = 3.0
//! xr = 6.0
//! l2_pu = 0.15
//! r2_pu = 0.025           # default L2/(X/R)
//! zg = "reactance"        # or "magnitude"
//! f_nom_hz = 60.0
//! filter = { l1_pu = 0.1, r1_pu = 0.0, cf_pu = 0.05, rf_pu = 0.0 }   # optional LC filter
//! [operating_point]
//! p_pre_pu = 1.0
//! q_pre_pu = 0.0
//! pq_ref = "poi"          # "grid", "terminal"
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
//! ```
//!
//! This module parses and validates the file; it does not read traces or solve anything.

use crate::bound::{BoundSettings, RefOrigin, WindowStart};
use crate::conditions::{GridImpedance, LcFilter, PqReference, TestConditions};
use crate::mapping::{MappingSpec, SignConvention};
use crate::trace::{Format, ReadOptions};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The schema string this version reads.
pub const SCHEMA: &str = "gfmcheck.conditions/1";

/// A parsed conditions file.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Declaration {
    /// Must be [`SCHEMA`].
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
}

/// `[test]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TestSection {
    /// Phase jump (deg).
    pub dtheta_deg: Option<f64>,
    /// Jump instant in trace time (s).
    pub jump_time_s: Option<f64>,
    /// Declared terminal current capability I_max (pu).
    pub i_max_pu: Option<f64>,
    /// Limiter engagement threshold I_th (pu).
    pub i_th_pu: Option<f64>,
}

/// `[network]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NetworkSection {
    /// Short-circuit ratio.
    pub scr: Option<f64>,
    /// X/R of the grid impedance.
    pub xr: Option<f64>,
    /// Transformer reactance (pu).
    pub l2_pu: Option<f64>,
    /// Transformer resistance (pu).
    pub r2_pu: Option<f64>,
    /// SCR convention.
    pub zg: Option<GridImpedanceName>,
    /// Nominal frequency (Hz).
    pub f_nom_hz: Option<f64>,
    /// LC filter.
    pub filter: Option<FilterSection>,
}

/// SCR convention names in the file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GridImpedanceName {
    /// `Lg = 1/SCR`.
    Reactance,
    /// `|Zg| = 1/SCR`.
    Magnitude,
}

/// `[network.filter]`.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FilterSection {
    /// L1 (pu).
    pub l1_pu: f64,
    /// R1 (pu).
    #[serde(default)]
    pub r1_pu: f64,
    /// Cf (pu).
    pub cf_pu: f64,
    /// Rf (pu).
    #[serde(default)]
    pub rf_pu: f64,
}

/// `[operating_point]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatingPointSection {
    /// P_pre (pu).
    pub p_pre_pu: Option<f64>,
    /// Q_pre (pu).
    pub q_pre_pu: Option<f64>,
    /// Where P_pre/Q_pre are referenced.
    pub pq_ref: Option<PqRefName>,
}

/// Reference-point names in the file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PqRefName {
    /// POI.
    Poi,
    /// Infinite bus.
    Grid,
    /// Terminal.
    Terminal,
}

/// `[trace]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TraceSection {
    /// Channel mapping `key = "expression"`.
    #[serde(default)]
    pub map: BTreeMap<String, String>,
    /// Power unit when the file states none.
    pub p_unit: Option<String>,
    /// Current unit when the file states none.
    pub i_unit: Option<String>,
    /// Power base (MW).
    pub p_base_mw: Option<f64>,
    /// Current base (kA).
    pub i_base_ka: Option<f64>,
    /// The current base is a peak.
    pub peak_base: Option<bool>,
    /// A magnitude channel holds peaks.
    pub i_values_peak: Option<bool>,
    /// `generator` or `load`.
    pub sign: Option<SignName>,
    /// Low-pass applied by gfmcheck (ms).
    pub filter_ms: Option<f64>,
    /// The vendor already filtered.
    pub vendor_filtered: Option<bool>,
    /// Input format override.
    pub input_format: Option<FormatName>,
    /// MCAP time field.
    pub mcap_time_field: Option<String>,
    /// Keep the last of repeated time stamps.
    pub dedupe_time: Option<bool>,
}

/// Sign-convention names in the file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SignName {
    /// Positive = export.
    Generator,
    /// Positive = import.
    Load,
}

/// Input-format names in the file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FormatName {
    /// CSV.
    Csv,
    /// PSCAD.
    Pscad,
    /// COMTRADE.
    Comtrade,
    /// MCAP.
    Mcap,
}

/// `[bound]`: the bound commands' convention flags.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoundSection {
    /// `--rate-anchor`.
    pub rate_anchor: Option<bool>,
    /// `--window-start`: `tlim`, `recovery`, `ideal_recovery`.
    pub window_start: Option<WindowStartName>,
    /// `--window-tail` (s).
    pub window_tail_s: Option<f64>,
    /// `--ref-origin`: `tlim`, `jump`.
    pub ref_origin: Option<RefOriginName>,
    /// `--step` (s).
    pub step_s: Option<f64>,
    /// `--grading` (s).
    pub grading_s: Option<f64>,
    /// `--horizon` (s).
    pub horizon_s: Option<f64>,
    /// `--v-max` (pu).
    pub v_max_pu: Option<f64>,
    /// `--w-t`.
    pub w_t: Option<f64>,
    /// `--w-r`.
    pub w_r: Option<f64>,
    /// `--tau-sync` (s).
    pub tau_sync_s: Option<f64>,
    /// `--q-radial`.
    pub q_radial: Option<f64>,
    /// `--q-tangential`.
    pub q_tangential: Option<f64>,
    /// `--dip-tol` (pu).
    pub dip_tol_pu: Option<f64>,
}

/// Window-start names in the file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WindowStartName {
    /// At t_lim.
    Tlim,
    /// At the trajectory's recovery.
    Recovery,
    /// At the frozen-voltage recovery.
    IdealRecovery,
}

/// Reference-origin names in the file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RefOriginName {
    /// At t_lim.
    Tlim,
    /// At the jump.
    Jump,
}

/// A conditions file that could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {message} (fix: {hint})")]
pub struct DeclarationError {
    /// The file.
    pub file: String,
    /// What is wrong (with the key or line when known).
    pub message: String,
    /// What to do.
    pub hint: String,
}

fn set<T: Copy>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}

impl Declaration {
    /// Parses `text` of the file `file`.
    pub fn parse(file: &str, text: &str) -> Result<Self, DeclarationError> {
        let d: Declaration = toml::from_str(text).map_err(|e| DeclarationError {
            file: file.into(),
            message: e.to_string().trim().replace('\n', " "),
            hint: "see the schema in `gfmcheck check --help` and docs/conditions.md; unknown keys are errors".into(),
        })?;
        match d.schema.as_deref() {
            None | Some(SCHEMA) => Ok(d),
            Some(other) => Err(DeclarationError {
                file: file.into(),
                message: format!(
                    "schema '{}' is not supported",
                    crate::trace::sanitize(other)
                ),
                hint: format!("use schema = \"{SCHEMA}\""),
            }),
        }
    }

    /// Applies the file onto test conditions.
    pub fn apply_conditions(&self, c: &mut TestConditions) {
        if let Some(d) = self.test.dtheta_deg {
            c.dtheta_rad = d.to_radians();
        }
        let n = &self.network;
        set(&mut c.scr, n.scr);
        set(&mut c.xr, n.xr);
        set(&mut c.l2_pu, n.l2_pu);
        c.r2_pu = n.r2_pu.or(c.r2_pu);
        set(&mut c.f_nom_hz, n.f_nom_hz);
        if let Some(z) = n.zg {
            c.zg = match z {
                GridImpedanceName::Reactance => GridImpedance::Reactance,
                GridImpedanceName::Magnitude => GridImpedance::Magnitude,
            };
        }
        if let Some(f) = n.filter {
            c.filter = Some(LcFilter {
                l1_pu: f.l1_pu,
                r1_pu: f.r1_pu,
                cf_pu: f.cf_pu,
                rf_pu: f.rf_pu,
            });
        }
        let o = &self.operating_point;
        set(&mut c.p_pre_pu, o.p_pre_pu);
        set(&mut c.q_pre_pu, o.q_pre_pu);
        if let Some(r) = o.pq_ref {
            c.pq_ref = match r {
                PqRefName::Poi => PqReference::Poi,
                PqRefName::Grid => PqReference::Grid,
                PqRefName::Terminal => PqReference::Terminal,
            };
        }
    }

    /// Applies the file onto bound settings (I_th and the `[bound]` overrides).
    pub fn apply_bound(&self, s: &mut BoundSettings) {
        set(&mut s.i_th_pu, self.test.i_th_pu);
        let b = &self.bound;
        set(&mut s.rate_anchor, b.rate_anchor);
        if let Some(w) = b.window_start {
            s.window_start = match w {
                WindowStartName::Tlim => WindowStart::Tlim,
                WindowStartName::Recovery => WindowStart::Recovery,
                WindowStartName::IdealRecovery => WindowStart::IdealRecovery,
            };
        }
        if let Some(r) = b.ref_origin {
            s.ref_origin = match r {
                RefOriginName::Tlim => RefOrigin::Tlim,
                RefOriginName::Jump => RefOrigin::Jump,
            };
        }
        set(&mut s.window_tail_s, b.window_tail_s);
        set(&mut s.step_s, b.step_s);
        set(&mut s.grading_s, b.grading_s);
        s.horizon_s = b.horizon_s.or(s.horizon_s);
        set(&mut s.v_max_pu, b.v_max_pu);
        set(&mut s.w_t, b.w_t);
        set(&mut s.w_r, b.w_r);
        set(&mut s.tau_sync_s, b.tau_sync_s);
        set(&mut s.q_radial, b.q_radial);
        set(&mut s.q_tangential, b.q_tangential);
        set(&mut s.dip_tol_pu, b.dip_tol_pu);
    }

    /// Applies the file onto the reader options.
    pub fn apply_read(&self, o: &mut ReadOptions) {
        let t = &self.trace;
        if let Some(f) = t.input_format {
            o.format = Some(match f {
                FormatName::Csv => Format::Csv,
                FormatName::Pscad => Format::Pscad,
                FormatName::Comtrade => Format::Comtrade,
                FormatName::Mcap => Format::Mcap,
            });
        }
        o.mcap_time_field = t.mcap_time_field.clone().or(o.mcap_time_field.take());
        set(&mut o.dedupe_time, t.dedupe_time);
    }

    /// Applies the file onto the channel mapping.
    pub fn apply_mapping(&self, m: &mut MappingSpec) {
        let t = &self.trace;
        for (k, v) in &t.map {
            m.map.push((k.clone(), v.clone()));
        }
        m.p_unit = t.p_unit.clone().or(m.p_unit.take());
        m.i_unit = t.i_unit.clone().or(m.i_unit.take());
        m.p_base_mw = t.p_base_mw.or(m.p_base_mw);
        m.i_base_ka = t.i_base_ka.or(m.i_base_ka);
        set(&mut m.peak_base, t.peak_base);
        set(&mut m.i_values_peak, t.i_values_peak);
        if let Some(s) = t.sign {
            m.sign = match s {
                SignName::Generator => SignConvention::Generator,
                SignName::Load => SignConvention::Load,
            };
        }
        m.filter_ms = t.filter_ms.or(m.filter_ms);
        set(&mut m.vendor_filtered, t.vendor_filtered);
        m.jump_time_s = self.test.jump_time_s.or(m.jump_time_s);
    }
}
