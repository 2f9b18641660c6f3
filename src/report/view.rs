//! The view: everything the templates print, as finished strings (labels, meanings, rows of
//! key numbers, criteria, robustness, bound and traceability). No decisions: it words what
//! [`crate::check`] decided.

use super::*;
use crate::mono::status_or_unsolved;
use crate::numfmt::short;

/// A labelled value with an optional note.
#[derive(Debug, Serialize)]
pub(super) struct Row {
    name: String,
    value: String,
    note: String,
}

impl Row {
    fn new(name: &str, value: String, note: &str) -> Self {
        Self {
            name: name.into(),
            value,
            note: note.into(),
        }
    }
}

/// How the trace's P_poi (and the optimum read like it) was seen: `(filtered, τ = 1 ms)` or
/// `(raw)`.
pub(super) fn seen(r: &CheckReport) -> String {
    match r.filter_ms {
        Some(t) => format!("(filtered, first-order τ = {} ms)", short(t)),
        None => "(raw, unfiltered)".into(),
    }
}

/// One criterion, formatted.
#[derive(Debug, Serialize)]
pub(super) struct CriterionView {
    id: String,
    metric: String,
    result: String,
    /// Severity `info`: shown, never part of a verdict.
    info: bool,
    value: String,
    threshold: String,
    /// How the threshold is traced (`verbatim` … `unverified`).
    status: String,
    /// The threshold was not read in the code's own text (`secondary`, `unverified`).
    untraced: bool,
    /// The class this result gives by the pack's mapping, when it counts for the verdict.
    maps_to: String,
    source: String,
    source_title: String,
    locator: String,
    quote: String,
    note: String,
}

/// One measurement: its label, value with unit, the anchor of its definition and the
/// definition.
#[derive(Debug, Serialize)]
pub(super) struct MeasurementView {
    label: String,
    value: String,
    key: String,
    definition: &'static str,
}

/// One robustness variation, formatted.
#[derive(Debug, Serialize)]
pub(super) struct VariationView {
    variation: String,
    physical: bool,
    class: &'static str,
    i_mono: String,
    i_mono_used: String,
    same_class: bool,
}

/// One declaration cross-check, formatted.
#[derive(Debug, Serialize)]
pub(super) struct ConsistencyView {
    check: &'static str,
    outcome: String,
    /// CSS class of the outcome.
    outcome_class: &'static str,
    declared: String,
    measured: String,
    tolerance: String,
    note: String,
}

/// One input file and its SHA-256.
#[derive(Debug, Serialize)]
pub(super) struct InputView {
    path: String,
    sha256: String,
}

/// Traceability, formatted.
#[derive(Debug, Serialize)]
pub(super) struct TraceView {
    gfmcheck_version: String,
    git_commit: String,
    inputs: Vec<InputView>,
    pack_id: String,
    pack_version: String,
    pack_source: String,
    solver_status: String,
    solver_iterations: String,
}

/// Everything the templates print. Input-derived strings stay plain (never marked safe).
#[derive(Debug, Serialize)]
pub(super) struct View {
    schema_version: &'static str,
    /// Which run this is: file, test, the declared jump and network, I_max, pack.
    identity: Vec<Row>,
    class: &'static str,
    class_label: &'static str,
    class_meaning: &'static str,
    reasons: Vec<String>,
    i_max: String,
    i_mono: String,
    mandate: String,
    i_eq: String,
    i_mono_measured: String,
    margin: String,
    band: String,
    i_mono_note: String,
    operating_point: String,
    consistency: Vec<ConsistencyView>,
    findings: Vec<String>,
    exit_code: u8,
    exit_meaning: &'static str,
    caveat: &'static str,
    key_numbers: Vec<Row>,
    plot_notes: Vec<String>,
    criteria: Vec<CriterionView>,
    /// The declared test against the pack's case list: one sentence, then item by item.
    case_summary: String,
    case_items: Vec<crate::rules::CaseItem>,
    class_stable: bool,
    variations: Vec<VariationView>,
    conditions: Vec<Row>,
    conventions: Vec<Row>,
    proposition1: Vec<Row>,
    bound: Vec<Row>,
    bound_notes: Vec<String>,
    measurements: Vec<MeasurementView>,
    provenance: Vec<String>,
    trace_warnings: Vec<String>,
    trace: TraceView,
}

impl View {
    pub(super) fn new(r: &CheckReport, test_id: Option<&str>) -> Self {
        Self {
            schema_version: r.schema_version,
            identity: identity(r, test_id),
            class: r.class.as_str(),
            class_label: class_label(r.class),
            class_meaning: class_meaning(r.class),
            reasons: r.reasons.clone(),
            i_max: qty(Some(r.i_max_declared_pu), "pu"),
            i_mono: i_mono(r),
            mandate: mandate(r),
            i_eq: i_eq(r),
            i_mono_measured: qty(r.i_mono_measured_pu, "pu"),
            margin: qty(r.margin_pu, "pu"),
            band: band(r),
            i_mono_note: I_MONO_NOTE.into(),
            operating_point: r.operating_point.clone(),
            consistency: r.consistency.iter().map(consistency_view).collect(),
            findings: r.findings.iter().map(|f| f.text.clone()).collect(),
            exit_code: r.exit_code(),
            exit_meaning: exit_meaning(r.exit_code()),
            caveat: CAVEAT,
            key_numbers: key_numbers(r),
            plot_notes: plot_notes(r),
            criteria: r.criteria.iter().map(criterion_view).collect(),
            case_summary: case_summary(&r.case_check),
            case_items: r.case_check.items.clone(),
            class_stable: r.robustness.class_stable,
            variations: r
                .robustness
                .variations
                .iter()
                .map(|v| variation_view(v, r.class))
                .collect(),
            conditions: flattened(&r.conditions),
            conventions: conventions(r),
            proposition1: flattened(&r.proposition1),
            bound: r.bound.as_ref().map_or_else(Vec::new, bound_rows),
            bound_notes: r.bound.as_ref().map_or_else(Vec::new, |b| b.notes.clone()),
            measurements: r
                .measurements
                .as_ref()
                .map_or_else(Vec::new, measurement_rows),
            provenance: r.provenance.clone(),
            trace_warnings: r.trace_warnings.clone(),
            trace: trace_view(r),
        }
    }
}

/// The run's identity: trace file, test, Δθ, SCR, X/R, P_pre, declared I_max, pack.
fn identity(r: &CheckReport, test_id: Option<&str>) -> Vec<Row> {
    let c = &r.conditions;
    let t = &r.traceability;
    let file = t.inputs.first().map_or("—", |f| f.0.as_str());
    let stem = std::path::Path::new(file)
        .file_stem()
        .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned());
    vec![
        Row::new("trace", file.to_string(), ""),
        Row::new(
            "test",
            test_id.map_or(stem, str::to_string),
            match test_id {
                Some(_) => "campaign test id",
                None => "the trace's file name",
            },
        ),
        Row::new("Δθ", format!("{} °", short(c.dtheta_rad.to_degrees())), ""),
        Row::new("SCR", short(c.scr), ""),
        Row::new("X/R", short(c.xr), ""),
        Row::new(
            "P_pre declared",
            format!("{} pu", short(c.p_pre_pu)),
            &format!("measured {}", qty(r.p_pre_pu, "pu")),
        ),
        Row::new(
            "I_max declared",
            format!("{} pu", short(r.i_max_declared_pu)),
            "",
        ),
        Row::new(
            "rule pack",
            format!("{} {}", t.pack_id, t.pack_version),
            &t.pack_source,
        ),
    ]
}

/// The measurements with their labels and units (times in ms), in reading order (every field
/// has a definition: `glossary`'s test).
fn measurement_rows(m: &crate::measure::Measurements) -> Vec<MeasurementView> {
    use super::glossary::Shown;
    let Ok(serde_json::Value::Object(v)) = serde_json::to_value(m) else {
        return Vec::new();
    };
    super::glossary::MEASUREMENTS
        .iter()
        .filter_map(|d| v.get(d.key).map(|x| (d, x)))
        .map(|(d, x)| MeasurementView {
            label: d.label.to_string(),
            value: match (d.shown, x) {
                (_, serde_json::Value::Null) => "—".into(),
                (Shown::Pu, x) => qty(x.as_f64(), "pu"),
                (Shown::Ms, x) => x.as_f64().map_or_else(|| leaf(x), ms),
                (Shown::Ratio, x) => qty(x.as_f64(), ""),
                (Shown::Count, x) => x.as_u64().map_or_else(|| leaf(x), |n| n.to_string()),
                (Shown::Flag, x) => match x.as_bool() {
                    Some(true) => "yes".into(),
                    Some(false) => "no".into(),
                    None => leaf(x),
                },
            },
            key: d.key.to_string(),
            definition: d.definition,
        })
        .collect()
}

/// One sentence on the declared test against the pack's case list.
fn case_summary(c: &crate::rules::CaseCheck) -> String {
    let step = c
        .step
        .map_or(String::new(), |k| format!(", jump {k} of its sequence"));
    match (&c.case, c.matches) {
        (Some(id), true) => format!("The declared test is the pack's case `{id}`{step}."),
        (Some(id), false) => format!(
            "The declared test is none of the pack's cases; the closest is `{id}`, compared below. A test under other conditions cannot show compliance with the pack."
        ),
        (None, true) => "The declared test matches the pack's network and operating point (the pack lists no cases).".into(),
        (None, false) => "The declared test departs from the pack's network or operating point (the pack lists no cases).".into(),
    }
}

pub(super) fn class_label(c: Class) -> &'static str {
    match c {
        Class::DataInconsistent => "Data inconsistent",
        Class::Inconclusive => "Inconclusive",
        Class::ControlDeficiency => "Control deficiency",
        Class::InsufficientMargin => "Insufficient margin",
        Class::PhysicalLimitation => "Physical limitation",
        Class::Compliant => "Compliant",
    }
}

/// One sentence per class (the class definitions of [`crate::verdict`], for a reader).
pub(super) fn class_meaning(c: Class) -> &'static str {
    match c {
        Class::DataInconsistent => {
            "The trace contradicts the declaration (a named cross-check failed): fix the \
             declaration or the data before any finding is drawn."
        }
        Class::Inconclusive => {
            "No verdict could be formed: the bound or the measurements could not be computed, \
             or the trace is too short or too coarse for the pack."
        }
        Class::ControlDeficiency => {
            "The response dips like an optimal voltage-source inverter with less current than \
             declared, or does not recover: the control, not the current limit, is at fault."
        }
        Class::InsufficientMargin => {
            "The dip is the one a voltage-source inverter limited at the declared I_max, below \
             I_mono, must show: more current capability removes it."
        }
        Class::PhysicalLimitation => {
            "Only the Proposition-1 geometric dip fails a criterion: physics, not control; the \
             criterion should exempt the initial sub-cycle transient."
        }
        Class::Compliant => "No Phase-2 dip and every applicable criterion passes.",
    }
}

/// What the process exit code of `gfmcheck check` means ([`CheckReport::exit_code`]).
pub(super) fn exit_meaning(code: u8) -> &'static str {
    match code {
        0 => "no finding against the unit: the class is compliant with no failed criterion, or a physical limitation (its only misses are the Proposition-1 geometric dip, physics, not control)",
        3 => "inconclusive: no verdict could be formed",
        _ => "a finding: the class or a failed criterion needs the reviewer's attention",
    }
}

/// I_mono with its unit, or `none (<search status>)`.
pub(super) fn i_mono(r: &CheckReport) -> String {
    match r.i_mono_pu {
        Some(m) => qty(Some(m), "pu"),
        None => format!("none ({})", status_or_unsolved(r.i_mono_status)),
    }
}

/// I_max declared against I_mono, in one sentence.
pub(super) fn mandate(r: &CheckReport) -> String {
    let i_max = num(r.i_max_declared_pu);
    match r.i_mono_pu {
        Some(m) => {
            let side = if r.i_max_declared_pu >= m {
                "at or above"
            } else {
                "below"
            };
            let ratio = num(m / r.i_max_declared_pu);
            format!(
                "{MANDATE} Here I_mono = {} pu; the declared I_max = {i_max} pu is {side} it \
                 (I_mono / I_max = {ratio}).",
                num(m)
            )
        }
        None => format!(
            "{MANDATE} Here the search found none (status {}); the declared I_max = {i_max} pu.",
            status_or_unsolved(r.i_mono_status)
        ),
    }
}

/// The equivalent current with its tolerance, or why there is none.
pub(super) fn i_eq(r: &CheckReport) -> String {
    use crate::equivalent::EquivalentStatus as S;
    match &r.equivalent {
        Some(e) => match (e.status, e.i_max_equivalent_pu) {
            (S::Found, Some(i)) => format!("{} ± {} pu", num(i), num(e.tolerance_pu)),
            (S::BelowIth, Some(i)) => format!("below I_th = {} pu", num(i)),
            (S::AtLeastMono, Some(i)) => format!("≥ {} pu (no Phase-2 dip)", num(i)),
            _ => "— (no curve to invert)".into(),
        },
        None => "— (no current-limiting phase)".into(),
    }
}

/// I_mono's band over the physical robustness variations, in one line.
pub(super) fn band(r: &CheckReport) -> String {
    let b = &r.robustness.band;
    match (b.i_mono_pu, b.low_pu, b.high_pu) {
        (Some(m), Some(lo), Some(hi)) => format!(
            "I_mono {} pu ({}–{}){}; class stable: {}",
            num(m),
            num(lo),
            num(hi),
            b.most_sensitive
                .as_ref()
                .map_or(String::new(), |v| format!(", moved most by {v}")),
            if r.robustness.class_stable {
                "yes"
            } else {
                "no"
            }
        ),
        _ => format!(
            "I_mono {}; class stable: {}",
            i_mono(r),
            if r.robustness.class_stable {
                "yes"
            } else {
                "no"
            }
        ),
    }
}

/// Why the measured I_mono differs from the paper's.
const I_MONO_NOTE: &str = "The paper's I_mono reads the raw optimal P_poi; the measured one \
    reads it as the test does (through the declared filter, at the trace's samples), which \
    smooths a small dip away sooner, so it is never above the paper's. The class uses the \
    measured one when the trace is filtered.";

pub(super) fn consistency_view(c: &crate::check::Consistency) -> ConsistencyView {
    // Times in ms, as everywhere in the report.
    let (unit, scale) = match c.unit {
        "samples" => ("", 1.0),
        "s" => ("ms", 1e3),
        u => (u, 1.0),
    };
    let value = |x: Option<f64>| {
        x.map_or("—".into(), |x| {
            format!("{} {unit}", short(x * scale))
                .trim_end()
                .to_string()
        })
    };
    ConsistencyView {
        check: c.check.as_str(),
        outcome: c.outcome.as_str().replace('_', " "),
        outcome_class: c.outcome.as_str(),
        declared: value(c.declared),
        measured: value(c.measured),
        tolerance: value(c.tolerance),
        note: c.note.clone(),
    }
}

pub(super) fn key_numbers(r: &CheckReport) -> Vec<Row> {
    vec![
        Row::new(
            "I_max declared",
            qty(Some(r.i_max_declared_pu), "pu"),
            "terminal current capability",
        ),
        Row::new(
            "I_mono",
            i_mono(r),
            "the overload a voltage-source inverter needs to recover monotonically (raw P_poi)",
        ),
        Row::new(
            "I_mono, measured",
            qty(r.i_mono_measured_pu, "pu"),
            "the same, read through the declared filter at the trace's samples",
        ),
        Row::new(
            "I_eq",
            i_eq(r),
            "the I_max at which the optimum, read like the trace, dips as deep",
        ),
        Row::new(
            "margin I_mono − I_max",
            qty(r.margin_pu, "pu"),
            "on the I_mono the class uses; positive: below the mandate",
        ),
        Row::new(
            "Phase-2 dip, measured",
            qty(r.dip_measured_pu, "pu"),
            &format!("P_pre − min P_poi in the Phase-2 window {}", seen(r)),
        ),
        Row::new(
            "Phase-2 dip, bound (read like the trace)",
            qty(r.dip_bound_pu, "pu"),
            &format!(
                "OCP optimum at the declared I_max {}: compare with the measured dip (its raw P_min^ph2 is in the bound table)",
                seen(r)
            ),
        ),
        Row::new(
            "Geometric dip, measured",
            qty(r.geometric_dip_measured_pu, "pu"),
            "non-opposing excursion in the first half cycle",
        ),
        Row::new(
            "Geometric dip, predicted",
            qty(Some(r.geometric_dip_predicted_pu), "pu"),
            "Proposition 1 after the declared filter",
        ),
        Row::new(
            "P_pre, measured",
            qty(r.p_pre_pu, "pu"),
            "mean P_poi before the jump",
        ),
    ]
}

pub(super) fn criterion_view(c: &CriterionResult) -> CriterionView {
    CriterionView {
        id: c.id.clone(),
        // The metric in words (its key with spaces: `rise time`, `settles to pre`).
        metric: c.metric.as_str().replace('_', " "),
        result: c.result.as_str().into(),
        info: c.severity == OnFail::Info,
        value: qty(c.value, &c.value_unit),
        threshold: c.threshold.clone(),
        status: c.status.as_str().into(),
        untraced: matches!(
            c.status,
            crate::rules::SourceStatus::Secondary | crate::rules::SourceStatus::Unverified
        ),
        maps_to: if c.decides() {
            c.maps_to.unwrap_or_default().into()
        } else {
            String::new()
        },
        source: c.source.clone(),
        source_title: c.source_title.clone(),
        locator: c.locator.clone(),
        quote: c.quote.clone(),
        note: c.note.clone(),
    }
}

pub(super) fn variation_view(v: &crate::check::Variation, class: Class) -> VariationView {
    VariationView {
        variation: v.variation.clone(),
        physical: v.physical,
        class: v.class.as_str(),
        i_mono: qty(v.i_mono_pu, "pu"),
        i_mono_used: qty(v.i_mono_used_pu, "pu"),
        same_class: v.class == class,
    }
}

/// Every field of a serde struct as `name = value` rows (nested objects with dotted names).
pub(super) fn flattened<T: Serialize>(value: &T) -> Vec<Row> {
    let mut rows = Vec::new();
    match serde_json::to_value(value) {
        Ok(v) => {
            for (key, leaf_value) in flatten_value(&v) {
                let note = match leaf_value.as_f64() {
                    Some(rad) if key.ends_with("_rad") => format!("{} °", num(rad.to_degrees())),
                    _ => String::new(),
                };
                rows.push(Row::new(&key, leaf(&leaf_value), &note));
            }
        }
        Err(e) => rows.push(Row::new("error", e.to_string(), "")),
    }
    rows
}

pub(super) fn leaf(v: &serde_json::Value) -> String {
    use serde_json::Value as J;
    match v {
        J::Null => "—".into(),
        J::String(s) => s.clone(),
        J::Number(n) => n.as_f64().map_or_else(|| n.to_string(), num),
        J::Array(a) => a.iter().map(leaf).collect::<Vec<_>>().join(", "),
        other => other.to_string(),
    }
}

pub(super) fn conventions(r: &CheckReport) -> Vec<Row> {
    let mut rows = flattened(&r.conventions);
    rows.push(Row::new(
        "horizon used",
        ms(r.conventions.horizon()),
        "T (horizon_s, or 3·τ_sync when unset)",
    ));
    rows.push(Row::new(
        "initial (geometric-dip) window",
        ms(half_cycle_s(r)),
        "half a cycle, 0.5 / f_nom",
    ));
    rows
}

pub(super) fn bound_rows(b: &BoundSummary) -> Vec<Row> {
    vec![
        Row::new("status", b.status.to_string(), ""),
        Row::new(
            "solver status",
            b.solver_status
                .map_or_else(|| "—".into(), |s| s.to_string()),
            "Clarabel",
        ),
        Row::new(
            "iterations",
            b.iterations.map_or_else(|| "—".into(), |i| i.to_string()),
            "",
        ),
        Row::new(
            "t_lim, bound",
            b.t_lim_s.map_or_else(|| "—".into(), ms),
            "limiter engagement of the bound's frozen response (the trace's own is among the measurements)",
        ),
        Row::new(
            "P_pre (bound)",
            qty(Some(b.p_pre_pu), "pu"),
            "P_poi(0−) of the declared conditions",
        ),
        Row::new(
            "P_min^ph2, bound (raw)",
            qty(b.p_min_ph2_pu, "pu"),
            "minimum of the optimum's unfiltered P_poi in the Phase-2 window at the declared I_max; the dip read like the trace is in the key numbers",
        ),
        Row::new(
            "Phase-2 window",
            format!("{} … {}", ms(b.window_s.0), ms(b.window_s.1)),
            "after the jump",
        ),
    ]
}

pub(super) fn trace_view(r: &CheckReport) -> TraceView {
    let t = &r.traceability;
    TraceView {
        gfmcheck_version: t.gfmcheck_version.clone(),
        git_commit: t.git_commit.clone(),
        inputs: t
            .inputs
            .iter()
            .map(|(path, sha256)| InputView {
                path: path.clone(),
                sha256: sha256.clone(),
            })
            .collect(),
        pack_id: t.pack_id.clone(),
        pack_version: t.pack_version.clone(),
        pack_source: t.pack_source.clone(),
        solver_status: t
            .solver_status
            .map_or_else(|| "—".into(), |s| s.to_string()),
        solver_iterations: t
            .solver_iterations
            .map_or_else(|| "—".into(), |i| i.to_string()),
    }
}

/// Half a nominal cycle (s): the initial window in which the geometric dip is measured.
pub(super) fn half_cycle_s(r: &CheckReport) -> f64 {
    0.5 / r.conditions.f_nom_hz
}

/// What the plots show, in words (the windows and lines with their values).
pub(super) fn plot_notes(r: &CheckReport) -> Vec<String> {
    let mut notes = vec![format!(
        "Geometric-dip window: 0 … {} after the jump (half a cycle).",
        ms(half_cycle_s(r))
    )];
    match &r.bound {
        Some(b) => notes.push(format!(
            "Phase-2 window: {} … {} (the bound's P_min window){}.",
            ms(b.window_s.0),
            ms(b.window_s.1),
            r.measurements
                .as_ref()
                .map_or_else(String::new, |m| format!(
                    "; the trace's Phase-2 dip is read from {}",
                    ms(m.phase2_from_s)
                ))
        )),
        None => notes.push("Phase-2 window: none (the bound was not computed).".into()),
    }
    notes.push(format!(
        "P_pre line: {}; I_th = {}; I_max = {}.",
        qty(p_pre(r), "pu"),
        qty(Some(r.conventions.i_th_pu), "pu"),
        qty(Some(r.i_max_declared_pu), "pu")
    ));
    if r.series.as_ref().is_none_or(|s| s.bound_t_s.is_empty()) {
        notes.push(
            "No bound trajectory to draw (no limiting phase, or the bound was not computed)."
                .into(),
        );
    }
    notes
}

/// The P_pre line of the plot: measured, else the bound's.
pub(super) fn p_pre(r: &CheckReport) -> Option<f64> {
    r.p_pre_pu.or(r.bound.as_ref().map(|b| b.p_pre_pu))
}

// ---------------------------------------------------------------------------------------------
// Plots
