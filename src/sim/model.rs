//! Model files (`models/*.toml`, schema `gfmcheck.model/1`): which controller, its
//! parameters, the inner loops and the LC filter used when the test conditions declare
//! none. The three built-in models are those files, compiled in; a vendor file names its
//! `kind` and overrides any subset of its keys (the rest keep the built-in values). This
//! module parses, validates and builds a runnable [`Source`]; it integrates nothing.

use super::circuit::{steady_state, Network};
use super::droop::{Droop, DroopParams};
use super::hybrid::{Hybrid, HybridParams};
use super::stage::{Inner, Stage};
use super::vsm::{Vsm, VsmParams};
use super::{Record, SimSettings, Source};
use crate::conditions::{LcFilter, TestConditions};
use crate::error::{Error, InputError, Result};
use crate::plant::Plant;
use serde::{Deserialize, Serialize};

/// Schema id of model files.
pub const SCHEMA: &str = "gfmcheck.model/1";

/// The built-in model files by kind.
const BUILTIN: [(&str, &str); 3] = [
    ("droop", include_str!("../../models/droop.toml")),
    ("vsm", include_str!("../../models/vsm.toml")),
    ("hybrid", include_str!("../../models/hybrid.toml")),
];

/// A model: its controller's parameters, the inner loops and the default LC filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// Schema id.
    pub schema: String,
    /// `droop`, `vsm` or `hybrid`.
    pub kind: String,
    /// Human name for reports.
    pub name: String,
    /// LC filter used when the test conditions declare none.
    pub filter: LcFilter,
    /// Inner-loop settings.
    pub inner: Inner,
    /// Droop parameters (kind `droop`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub droop: Option<DroopParams>,
    /// VSM parameters (kind `vsm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vsm: Option<VsmParams>,
    /// Hybrid parameters (kind `hybrid`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hybrid: Option<HybridParams>,
}

/// The built-in kinds.
pub fn kinds() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(k, _)| *k)
}

fn builtin_text(kind: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(k, _)| *k == kind).map(|(_, t)| *t)
}

/// Recursively overlays `top` onto `base`.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

impl Model {
    /// A built-in model (`droop`, `vsm`, `hybrid`) or a model file's path.
    pub fn resolve(arg: &str) -> Result<Self> {
        if let Some(text) = builtin_text(arg) {
            return Ok(Self::parse(&format!("builtin:{arg}"), text)?);
        }
        let path = std::path::Path::new(arg);
        if path.extension().is_none_or(|e| e != "toml") && !path.exists() {
            return Err(InputError::new(
                arg,
                None,
                "is neither a built-in model nor a model file",
                format!(
                    "use one of {} or a path to a .toml model file",
                    kinds().collect::<Vec<_>>().join(", ")
                ),
            )
            .into());
        }
        let bytes = crate::trace::read_file(path)?;
        let text = String::from_utf8(bytes).map_err(|_| {
            InputError::new(
                arg,
                None,
                "is not UTF-8 text",
                "save the model file as UTF-8",
            )
        })?;
        Ok(Self::parse(arg, &text)?)
    }

    /// Parses a model file: its `kind`'s built-in file with this file's keys on top.
    pub fn parse(file: &str, text: &str) -> std::result::Result<Self, InputError> {
        let spans = crate::toml_spans::Spans::parse(text);
        let top: toml::Table = toml::from_str(text)
            .map_err(|e| spans.error(file, &e, "see the model schema in docs/models.md"))?;
        let kind = top.get("kind").and_then(|k| k.as_str()).ok_or_else(|| {
            InputError::new(
                file,
                None,
                "has no `kind`",
                format!(
                    "add kind = one of {}",
                    kinds().collect::<Vec<_>>().join(", ")
                ),
            )
            .at_key("kind")
        })?;
        let base_text = builtin_text(kind).ok_or_else(|| {
            InputError::new(
                file,
                spans.line("kind").map(crate::error::Location::Line),
                format!(
                    "kind `{}` is not a model gfmcheck has",
                    crate::error::sanitize(kind)
                ),
                format!("use one of {}", kinds().collect::<Vec<_>>().join(", ")),
            )
            .at_key("kind")
        })?;
        if let Some(other) = kinds().find(|k| *k != kind && top.contains_key(*k)) {
            return Err(InputError::new(
                file,
                spans.line(other).map(crate::error::Location::Line),
                format!("a `[{other}]` table in a model of kind `{kind}`"),
                "remove the table or change `kind`",
            )
            .at_key(other));
        }
        let mut merged: toml::Table = toml::from_str(base_text).expect("built-in model parses");
        overlay(&mut merged, top);
        let model: Model =
            toml::Value::Table(merged)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let key = crate::toml_spans::field_in_message(e.message()).unwrap_or_default();
                    let line = spans.line(&key).map(crate::error::Location::Line);
                    InputError::new(
                        file,
                        line,
                        e.message().to_string(),
                        "see the model schema in docs/models.md",
                    )
                    .at_key(key)
                })?;
        model.validate(file, &spans)?;
        Ok(model)
    }

    fn validate(
        &self,
        file: &str,
        spans: &crate::toml_spans::Spans,
    ) -> std::result::Result<(), InputError> {
        let bad = |key: String, msg: String, fix: &str| {
            let line = spans.line(&key).map(crate::error::Location::Line);
            InputError::new(file, line, msg, fix).at_key(key)
        };
        if self.schema != SCHEMA {
            return Err(bad(
                "schema".into(),
                format!(
                    "schema `{}` is not one this version reads",
                    crate::error::sanitize(&self.schema)
                ),
                "use schema = \"gfmcheck.model/1\"",
            ));
        }
        let value =
            serde_json::to_value(self).map_err(|e| bad(String::new(), e.to_string(), ""))?;
        let mut numbers = Vec::new();
        collect_numbers(&value, String::new(), &mut numbers);
        for (key, v) in &numbers {
            if !v.is_finite() {
                return Err(bad(
                    key.clone(),
                    format!("{v} is not a finite number"),
                    "give a finite number",
                ));
            }
        }
        for (key, v) in numbers {
            let name = key.rsplit('.').next().unwrap_or("");
            if POSITIVE.contains(&name) && v <= 0.0 {
                return Err(bad(
                    key,
                    format!("must be > 0 (is {v})"),
                    "give a positive value",
                ));
            }
            if NONNEGATIVE.contains(&name) && v < 0.0 {
                return Err(bad(
                    key,
                    format!("must be ≥ 0 (is {v})"),
                    "give a value ≥ 0",
                ));
            }
        }
        Ok(())
    }

    /// The virtual (source) impedance `(Rv, Xv)` behind which the model's EMF acts (pu).
    pub fn source_impedance(&self) -> (f64, f64) {
        match (self.droop, self.vsm, self.hybrid) {
            (Some(p), _, _) => (p.rv_pu, p.xv_pu),
            (_, Some(p), _) => (p.rv_pu, p.xv_pu),
            (_, _, Some(p)) => (p.rv_pu, p.xv_pu),
            _ => (0.0, 0.0),
        }
    }

    /// The model as it runs at `i_max_pu`, with every parameter that follows the run's I_max
    /// (the VSM's `imax_ss_follows_i_max`) pinned to that value: the same controller at any
    /// other clamp, as `validate`'s unlimited reference needs. Unchanged for a model without
    /// such a parameter.
    pub fn pinned_at(&self, i_max_pu: f64) -> Model {
        let mut m = self.clone();
        if let Some(p) = m.vsm.as_mut().filter(|p| p.imax_ss_follows_i_max) {
            p.imax_ss_pu = i_max_pu;
            p.imax_ss_follows_i_max = false;
        }
        m
    }

    /// The conditions the model runs on: the declared ones, with the model's LC filter when
    /// they declare none (the reference models drive a bridge behind an LC filter).
    pub fn conditions(&self, c: &TestConditions) -> TestConditions {
        let mut c = c.clone();
        c.filter = c.filter.or(Some(self.filter));
        c
    }

    /// The conditions a run's trace declares: those it ran on, with the model's virtual
    /// impedance as the source impedance (so `check` predicts its longer geometric dip).
    pub fn declared(&self, c: &TestConditions) -> TestConditions {
        let mut c = self.conditions(c);
        (c.source_r_pu, c.source_x_pu) = self.source_impedance();
        c
    }

    /// The controller for `plant` at current limit `i_max_pu`, initialised on the plant's
    /// steady state, and the full initial state (network first).
    pub fn build(&self, plant: &Plant, i_max_pu: f64) -> Result<(Box<dyn Source>, Vec<f64>)> {
        let filter = plant.conditions.filter.ok_or_else(|| Error::Settings {
            field: "filter",
            value: 0.0,
            reason:
                "the reference models need an LC filter; build the plant from Model::conditions"
                    .into(),
        })?;
        if !(i_max_pu.is_finite() && i_max_pu > 0.0) {
            return Err(Error::Settings {
                field: "i_max_pu",
                value: i_max_pu,
                reason: "must be a number of pu > 0".into(),
            });
        }
        let net0 = steady_state(plant);
        let m0 = Network::new(plant).meas(&net0, plant.steady.vc_pu);
        if m0.i2.norm() >= i_max_pu {
            return Err(Error::Settings {
                field: "i_max_pu",
                value: i_max_pu,
                reason: format!(
                    "the pre-jump current {:.4} pu already reaches it",
                    m0.i2.norm()
                ),
            });
        }
        let w = plant.omega_b_rad_s;
        let stage = |rv_pu, xv_pu| Stage {
            rv_pu,
            xv_pu,
            i_max_pu,
            inner: self.inner,
            filter,
            omega_b_rad_s: w,
        };
        let (src, x): (Box<dyn Source>, Vec<f64>) = match (self.droop, self.vsm, self.hybrid) {
            (Some(p), _, _) => {
                let (c, x) = Droop::new(p, stage(p.rv_pu, p.xv_pu), w, &m0)?;
                (Box::new(c), x)
            }
            (_, Some(p), _) => {
                let (c, x) = Vsm::new(p, stage(p.rv_pu, p.xv_pu), w, &m0)?;
                (Box::new(c), x)
            }
            (_, _, Some(p)) => {
                let (c, x) = Hybrid::new(p, stage(p.rv_pu, p.xv_pu), w, &m0)?;
                (Box::new(c), x)
            }
            _ => unreachable!("a parsed model has its kind's table"),
        };
        Ok((src, net0.into_iter().chain(x).collect()))
    }

    /// Builds the plant for `conditions` and runs the model at `i_max_pu`.
    pub fn simulate(
        &self,
        conditions: &TestConditions,
        i_max_pu: f64,
        s: &SimSettings,
    ) -> Result<(Plant, Record)> {
        let plant = Plant::new(&self.conditions(conditions))?;
        let (src, x0) = self.build(&plant, i_max_pu)?;
        let rec = super::run(&plant, src.as_ref(), &x0, s)?;
        Ok((plant, rec))
    }
}

/// Keys that must be > 0 wherever they appear.
const POSITIVE: [&str; 10] = [
    "l1_pu",
    "cf_pu",
    "current_tau_s",
    "xv_pu",
    "mp",
    "h_s",
    "imax_ss_pu",
    "kf",
    "vmin_pu",
    "wd_rad_s",
];

/// Keys that must be ≥ 0 wherever they appear (lags, gains, resistances, magnitudes).
const NONNEGATIVE: [&str; 34] = [
    "r1_pu",
    "rf_pu",
    "rv_pu",
    "damping_rd_pu",
    "tpf_s",
    "tqf_s",
    "tvf_s",
    "tif_s",
    "tp_s",
    "twm_s",
    "tvsm_s",
    "kp",
    "ki",
    "dw_max_pu",
    "v_freeze_pu",
    "mq",
    "kpv",
    "kiv",
    "kppmax",
    "kipmax",
    "kpqmax",
    "kiqmax",
    "d1",
    "d2",
    "ki_lim",
    "ke",
    "kpe",
    "kie",
    "de_max_pu",
    "dp_gfm_max_pu",
    "deadband_pu",
    "kqv",
    "emax_pu",
    "emin_pu",
];

fn collect_numbers(v: &serde_json::Value, at: String, out: &mut Vec<(String, f64)>) {
    match v {
        serde_json::Value::Number(n) => out.push((at, n.as_f64().unwrap_or(f64::NAN))),
        serde_json::Value::Null => out.push((at, f64::NAN)),
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let key = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                collect_numbers(x, key, out);
            }
        }
        _ => {}
    }
}
