//! Grid-code rule packs (`schema = "gfmcheck.rulepack/1"`) and their evaluator.
//!
//! A rule pack is one TOML file per code or test (`rules/*.toml`, documented key by key in
//! `rules/README.md`). It states the test it describes (network, operating point, jump
//! sequence), how to measure (`[measurement]`, `[current_limit]`) and a list of
//! `[[criteria]]`. Each criterion names a metric from a **closed catalogue** ([`Metric`]),
//! a threshold with a unit ([`Unit`]), when it applies ([`When`]), what a miss means
//! ([`OnFail`]) and how the threshold is traced to its source ([`SourceStatus`], source,
//! locator, quote).
//! Unknown keys, metrics, units or schema versions are load errors ([`InputError`], naming the
//! file, the key and the line), never silently ignored.
//!
//! Inputs: pack text (a file, or a pack shipped inside the binary: [`builtin()`]) and, for
//! [`RulePack::evaluate`], a [`Context`]: the [`Measurements`] of one trace (src/measure.rs,
//! whose definitions every metric uses), the declared test and the OCP bound's dip.
//! Output: one [`CriterionResult`] per criterion, in pack order, with the source status printed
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
//! # Ok::<(), gfmcheck::InputError>(())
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

mod builtin;
mod cases;
mod eval;
mod load;
mod metric;
mod overrides;
mod quantity;
mod ripple;
mod schema;
mod validate;

pub use builtin::{builtin, builtin_list, retired};
pub use cases::{CaseCheck, CaseItem, DeclaredTest, ItemResult};
pub use eval::{Context, CriterionResult, EnvelopeBand, Outcome};
pub use metric::Metric;
pub use overrides::MeasureOverrides;
pub use quantity::{Quantity, Range, Threshold, Unit};
pub use schema::*;

use crate::error::{InputError, Location};
use crate::numfmt::short as num;
use crate::series::{held_above, idx_at};
use eval::*;
use load::*;
use metric::*;
use overrides::*;
#[cfg(test)]
pub(crate) use validate::sample_measurements;
use validate::*;

/// Relative guard on threshold and range comparisons (so `0.02 pu/deg × 10°` meets `0.2 pu`).
const GUARD: f64 = 1e-9;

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
    pub fn load(path: &Path) -> Result<RulePack, InputError> {
        let file = path.display().to_string();
        let loaded = crate::trace::source::load(path).map_err(|e| InputError {
            fix: format!(
                "{}; or give a built-in id ({})",
                e.fix,
                builtin_list().join(", ")
            ),
            ..e
        })?;
        let text = String::from_utf8(loaded.bytes).map_err(|e| {
            InputError::new(
                &file,
                Some(crate::error::Location::Byte(
                    e.utf8_error().valid_up_to() as u64
                )),
                "not UTF-8 text",
                "a rule pack is TOML text in UTF-8",
            )
        })?;
        RulePack::from_toml(&file, &text)
    }

    /// Parses and validates pack `text`; `name` is used in errors.
    pub fn from_toml(name: &str, text: &str) -> Result<RulePack, InputError> {
        let spans = Spans::parse(text);
        check_schema(name, text, &spans)?;
        let doc: PackFile = toml::from_str(text).map_err(|e| de_error(name, &spans, &e))?;
        let compiled = Validator {
            file: name,
            spans: &spans,
        }
        .pack(&doc)?;
        Ok(RulePack {
            file: name.to_string(),
            doc,
            compiled,
        })
    }

    /// A path if it exists, otherwise a built-in id (`two-tier` or `two-tier.toml`): what
    /// `--rules` accepts.
    pub fn resolve(arg: &str) -> Result<RulePack, InputError> {
        let path = Path::new(arg);
        if path.exists() {
            return RulePack::load(path);
        }
        let id = arg.strip_suffix(".toml").unwrap_or(arg);
        match builtin(id) {
            Some((file, text)) => RulePack::from_toml(&format!("{file} (built-in)"), text),
            None => Err(InputError::new(
                arg,
                None,
                match retired(id) {
                    Some(why) => format!("this built-in pack was retired: {why}"),
                    None => "no such file, and no built-in rule pack has this id".into(),
                },
                format!("built-in packs: {}", builtin_list().join(", ")),
            )),
        }
    }

    /// The default pack ([`DEFAULT_PACK`]).
    pub fn default_pack() -> Result<RulePack, InputError> {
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

    /// Relative tolerance of the measured geometric (Proposition-1) dip against its
    /// prediction, for `physical_limitation` (`[classification].tolerance_rel`, default
    /// 0.15). The Phase-2 dip is compared in current (`[consistency] i_eq_pu`).
    pub fn tolerance_rel(&self) -> f64 {
        self.doc.classification.tolerance_rel.unwrap_or(0.15)
    }

    /// The `[consistency]` tolerances (defaults filled in).
    pub fn consistency(&self) -> ConsistencyTolerances {
        self.doc.consistency
    }

    /// Whether a criterion compares |i2| with the ideal voltage source's (`current_response`):
    /// only then does the caller compute [`Context::ideal_i2_pu`].
    pub fn uses_ideal_current(&self) -> bool {
        self.compiled
            .iter()
            .any(|k| matches!(k, Compiled::CurrentResponse(_)))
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

    /// Whether the test reached the declared current limit, by the pack's `[current_limit]`
    /// rule: |i2| ≥ `fraction`·`i_max_declared_pu` for at least `min_duration_s` after
    /// `m.t0_s`. Reaching the limiter threshold I_th alone is not reaching the limit.
    /// `None` when the trace has no current or I_max is not a positive number.
    pub fn current_limited(
        &self,
        m: &Measurements,
        i_max_declared_pu: f64,
        time_s: &[f64],
        i2_pu: &[f64],
    ) -> Option<bool> {
        let cl = self.doc.current_limit;
        let known = !i2_pu.is_empty()
            && i2_pu.len() == time_s.len()
            && i_max_declared_pu.is_finite()
            && i_max_declared_pu > 0.0;
        known.then(|| {
            held_above(
                time_s,
                i2_pu,
                m.t0_s,
                cl.fraction * i_max_declared_pu,
                cl.min_duration_s,
            )
        })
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
    /// `control_deficiency`, `insufficient_margin`; `None` when no class matches. The verdict
    /// (src/verdict.rs) reads the same mapping from [`CriterionResult::maps_to`].
    pub fn classify(&self, results: &[CriterionResult]) -> Option<&'static str> {
        const ORDER: [&str; 3] = [
            "data_inconsistent",
            "control_deficiency",
            "insufficient_margin",
        ];
        ORDER.into_iter().find(|class| {
            results
                .iter()
                .any(|r| r.decides() && r.maps_to == Some(*class))
        })
    }

    fn evaluate_one(&self, c: &Criterion, k: &Compiled, ctx: &Context) -> CriterionResult {
        let bounds = c.threshold.map(|t| Bounds::resolve(&t, ctx));
        let (result, eval) = match c.when.excludes(ctx) {
            Some(why) => (Outcome::NotApplicable, Eval::not_applicable(why)),
            None => {
                let mut e = evaluate_metric(k, bounds.as_ref(), ctx);
                // Applicability unknown (the current-limit state): a pass stands, since the
                // criterion either applies or does not count; a miss may not count.
                if let (Met::No, Some(why)) = (e.met, c.when.undecided(ctx)) {
                    e.met = Met::Undecided;
                    e.note = format!("Not met, but it {why}. {}", e.note);
                }
                let r = match e.met {
                    Met::Nothing => Outcome::NotApplicable,
                    Met::Yes => Outcome::Pass,
                    Met::No => c.on_fail().outcome(),
                    Met::Undecided => Outcome::Inconclusive,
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
            metric: c.metric,
            result,
            value: eval.value,
            value_unit: eval.unit.to_string(),
            threshold,
            status: c.status,
            source: c.source.clone(),
            source_title: self
                .source(&c.source)
                .map(|s| s.title.clone())
                .unwrap_or_default(),
            locator: c.locator.clone(),
            quote: c.quote.clone(),
            note,
            severity: c.on_fail(),
            maps_to: self.doc.classification.class_of(&c.id),
            trace_too_short: eval.short && result == Outcome::Inconclusive,
            band: eval.band,
        }
    }
}
