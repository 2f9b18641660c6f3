//! Renders a [`CheckReport`] for a reviewer (Markdown or a self-contained HTML page) or for a
//! script (JSON). It makes no decisions: the class, the reasons, the criteria outcomes and the
//! robustness come finished from [`crate::check`] and [`crate::verdict`]; this module only
//! formats numbers, lays out tables and draws two plots.
//!
//! - **JSON** is `serde_json::to_string_pretty` of the report itself (keys fixed by the struct).
//! - **Markdown** and **HTML** come from the minijinja templates `templates/report.md.j2` and
//!   `templates/report.html.j2`, embedded in the binary. Every number is formatted here, to
//!   four significant digits, before it reaches a template, so the output does not depend on
//!   the template engine's float formatting.
//! - The HTML page loads nothing: CSS is inline and the plots are inline SVG drawn by plotters
//!   (P_poi against the OCP-optimal trajectory at the declared I_max, and |i2| against I_th and
//!   I_max). Long series are decimated to a min/max pair per pixel column.
//!
//! Escaping: every string that came from input (channel names, paths, criterion quotes,
//! reasons) is escaped by the template engine: HTML rules for `.html.j2`, and for `.md.j2`
//! `&`, `<` and `>` become entities, `|` is backslash-escaped and line breaks become spaces,
//! so input text can neither inject markup nor break a table. The SVG is the only string
//! marked safe; it contains fixed labels and numbers formatted here, nothing from input.
//!
//! Output is deterministic: the same report gives byte-identical output in every format.

use crate::check::{BoundSummary, CheckReport, Series};
use crate::error::{Error, Result};
use crate::rules::{CriterionResult, OnFail};
use crate::verdict::Class;
use minijinja::syntax::SyntaxConfig;
use minijinja::value::{Serde, Value};
use minijinja::{context, escape_formatter, AutoEscape, Environment, UndefinedBehavior};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;

/// Output format of `gfmcheck check` (`--format md|html|json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReportFormat {
    /// Markdown for a review document.
    Md,
    /// One self-contained HTML file (inline CSS and SVG, no network).
    Html,
    /// The report struct as pretty-printed JSON.
    Json,
}

/// Renders `report` in `format`. Errors (a template or plot failure: a bug, never user input)
/// are [`Error::Render`].
pub fn render(report: &CheckReport, format: ReportFormat) -> Result<String> {
    match format {
        ReportFormat::Json => Ok(serde_json::to_string_pretty(report).map_err(render_err)? + "\n"),
        ReportFormat::Md => render_template(MD_NAME, MD_SOURCE, &View::new(report), None),
        ReportFormat::Html => {
            let plots = Plots::new(report)?;
            render_template(HTML_NAME, HTML_SOURCE, &View::new(report), Some(plots))
        }
    }
}

const MD_NAME: &str = "report.md.j2";
const MD_SOURCE: &str = include_str!("../templates/report.md.j2");
const HTML_NAME: &str = "report.html.j2";
const HTML_SOURCE: &str = include_str!("../templates/report.html.j2");
/// Name of the custom auto-escape mode of the Markdown template.
const MARKDOWN: &str = "markdown";

/// The caveat of [`crate::verdict`], stated in every report.
const CAVEAT: &str =
    "The OCP bound minimises voltage-tracking error: its P_min is the best dip among \
    controllers with that grid-forming objective, not among all controllers. A measured dip \
    shallower than the bound is therefore flagged as inconsistent with the declaration, not \
    proven impossible.";

const MANDATE: &str = "I_mono is the test's implied overload mandate: the smallest current \
    capability at which the voltage-tracking-optimal controller has no Phase-2 dip.";

fn render_err(e: impl std::fmt::Display) -> Error {
    Error::Render(e.to_string())
}

fn environment() -> Result<Environment<'static>> {
    let mut env = Environment::new();
    env.set_undefined_behavior(UndefinedBehavior::Strict);
    let syntax = SyntaxConfig::builder()
        .trim_blocks(true)
        .lstrip_blocks(true)
        .keep_trailing_newline(true)
        .build();
    env.set_syntax(syntax.map_err(render_err)?);
    env.set_auto_escape_callback(|name| match name {
        HTML_NAME => AutoEscape::Html,
        MD_NAME => AutoEscape::Custom(MARKDOWN.into()),
        _ => AutoEscape::None,
    });
    env.set_formatter(|out, state, value| match state.auto_escape() {
        AutoEscape::Custom(name) if name == MARKDOWN && !value.is_safe() => {
            let text = value
                .as_str()
                .map_or_else(|| value.to_string(), str::to_string);
            out.write_str(&md_escape(&text))
                .map_err(minijinja::Error::from)
        }
        _ => escape_formatter(out, state, value),
    });
    Ok(env)
}

fn render_template(
    name: &str,
    source: &'static str,
    view: &View,
    plots: Option<Plots>,
) -> Result<String> {
    let env = environment()?;
    let template = env
        .template_from_named_str(name, source)
        .map_err(render_err)?;
    let plots = plots.unwrap_or_default();
    let ctx = context! {
        r => Value::from(Serde(view)),
        power_svg => Value::from_safe_string(plots.power),
        current_svg => Value::from_safe_string(plots.current),
    };
    template.render(ctx).map_err(render_err)
}

/// Markdown escaping of input text: HTML entities for `&`, `<`, `>`; `\|` for table cells;
/// line breaks become spaces.
fn md_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '|' => out.push_str("\\|"),
            '\r' | '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Numbers

/// `x` to `digits` significant digits: fixed notation for `1e-4 ≤ |x| < 1e6`, scientific
/// otherwise; `NaN`, `inf` and `−inf` spelled out.
fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "NaN".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1);
    let sci = format!("{:.*e}", digits - 1, x);
    let exp: i32 = sci
        .rsplit('e')
        .next()
        .and_then(|e| e.parse().ok())
        .unwrap_or(0);
    if !(-4..6).contains(&exp) {
        return sci;
    }
    let decimals = (digits as i32 - 1 - exp).max(0) as usize;
    format!("{x:.decimals$}")
}

/// Four significant digits.
fn num(x: f64) -> String {
    sig(x, 4)
}

/// `x` with its unit, or an em dash when absent.
fn qty(x: Option<f64>, unit: &str) -> String {
    match x {
        Some(x) if unit.is_empty() => num(x),
        Some(x) => format!("{} {unit}", num(x)),
        None => "—".into(),
    }
}

/// A time in seconds shown in milliseconds.
fn ms(t_s: f64) -> String {
    format!("{} ms", num(t_s * 1e3))
}

// ---------------------------------------------------------------------------------------------
// The view: everything the templates print, as strings

/// A labelled value with an optional note.
#[derive(Debug, Serialize)]
struct Row {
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

/// One criterion, formatted.
#[derive(Debug, Serialize)]
struct CriterionView {
    id: String,
    metric: String,
    result: String,
    /// Severity `info`: shown, never part of a verdict.
    info: bool,
    value: String,
    threshold: String,
    provenance: String,
    source: String,
    source_title: String,
    locator: String,
    quote: String,
    note: String,
}

/// One robustness variation, formatted.
#[derive(Debug, Serialize)]
struct VariationView {
    variation: String,
    class: &'static str,
    i_mono: String,
    same_class: bool,
}

/// One input file and its SHA-256.
#[derive(Debug, Serialize)]
struct InputView {
    path: String,
    sha256: String,
}

/// Traceability, formatted.
#[derive(Debug, Serialize)]
struct TraceView {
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
struct View {
    schema_version: &'static str,
    class: &'static str,
    class_label: &'static str,
    class_meaning: &'static str,
    reasons: Vec<String>,
    i_max: String,
    i_mono: String,
    mandate: String,
    exit_code: u8,
    exit_meaning: &'static str,
    caveat: &'static str,
    key_numbers: Vec<Row>,
    plot_notes: Vec<String>,
    criteria: Vec<CriterionView>,
    class_stable: bool,
    variations: Vec<VariationView>,
    conditions: Vec<Row>,
    conventions: Vec<Row>,
    proposition1: Vec<Row>,
    bound: Vec<Row>,
    bound_notes: Vec<String>,
    measurements: Vec<Row>,
    provenance: Vec<String>,
    trace_warnings: Vec<String>,
    trace: TraceView,
}

impl View {
    fn new(r: &CheckReport) -> Self {
        Self {
            schema_version: r.schema_version,
            class: r.class.as_str(),
            class_label: class_label(r.class),
            class_meaning: class_meaning(r.class),
            reasons: r.reasons.clone(),
            i_max: qty(Some(r.i_max_declared_pu), "pu"),
            i_mono: i_mono(r),
            mandate: mandate(r),
            exit_code: r.exit_code(),
            exit_meaning: exit_meaning(r.exit_code()),
            caveat: CAVEAT,
            key_numbers: key_numbers(r),
            plot_notes: plot_notes(r),
            criteria: r.criteria.iter().map(criterion_view).collect(),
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
            measurements: r.measurements.as_ref().map_or_else(Vec::new, flattened),
            provenance: r.provenance.clone(),
            trace_warnings: r.trace_warnings.clone(),
            trace: trace_view(r),
        }
    }
}

fn class_label(c: Class) -> &'static str {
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
fn class_meaning(c: Class) -> &'static str {
    match c {
        Class::DataInconsistent => {
            "The measurements beat the physical bound at the declared I_max, or exceed the \
             declared current: the declaration or the data is wrong."
        }
        Class::Inconclusive => {
            "No verdict could be formed: the bound or the measurements could not be computed."
        }
        Class::ControlDeficiency => {
            "The response is worse than the best voltage-tracking controller allows at the \
             declared I_max, or does not recover: the control, not the physics, is at fault."
        }
        Class::InsufficientMargin => {
            "The dip is the physical one of a current limit below I_mono: only more current \
             capability removes it."
        }
        Class::PhysicalLimitation => {
            "Only the Proposition-1 geometric dip fails a criterion: physics, not control; the \
             criterion should exempt the initial sub-cycle transient."
        }
        Class::Compliant => "No Phase-2 dip and every applicable criterion passes.",
    }
}

/// What the process exit code of `gfmcheck check` means ([`CheckReport::exit_code`]).
fn exit_meaning(code: u8) -> &'static str {
    match code {
        0 => "no finding: no criterion failed and the class is compliant or a physical limitation",
        3 => "inconclusive: no verdict could be formed",
        _ => "a finding: the class or a failed criterion needs the reviewer's attention",
    }
}

/// I_mono with its unit, or `none (<search status>)`.
fn i_mono(r: &CheckReport) -> String {
    match r.i_mono_pu {
        Some(m) => qty(Some(m), "pu"),
        None => format!("none ({})", r.i_mono_status),
    }
}

/// I_max declared against I_mono, in one sentence.
fn mandate(r: &CheckReport) -> String {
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
            r.i_mono_status
        ),
    }
}

fn key_numbers(r: &CheckReport) -> Vec<Row> {
    vec![
        Row::new(
            "I_max declared",
            qty(Some(r.i_max_declared_pu), "pu"),
            "terminal current capability",
        ),
        Row::new("I_mono", i_mono(r), "the test's implied overload mandate"),
        Row::new(
            "Phase-2 dip, measured",
            qty(r.dip_measured_pu, "pu"),
            "P_pre − min P_poi in the Phase-2 window",
        ),
        Row::new(
            "Phase-2 dip, bound",
            qty(r.dip_bound_pu, "pu"),
            "OCP optimum at the declared I_max",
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

fn criterion_view(c: &CriterionResult) -> CriterionView {
    CriterionView {
        id: c.id.clone(),
        metric: c.metric.clone(),
        result: c.result.as_str().into(),
        info: c.severity == OnFail::Info,
        value: qty(c.value, &c.value_unit),
        threshold: c.threshold.clone(),
        provenance: c.provenance.as_str().into(),
        source: c.source.clone(),
        source_title: c.source_title.clone(),
        locator: c.locator.clone(),
        quote: c.quote.clone(),
        note: c.note.clone(),
    }
}

fn variation_view(v: &crate::check::Variation, class: Class) -> VariationView {
    VariationView {
        variation: v.variation.clone(),
        class: v.class.as_str(),
        i_mono: qty(v.i_mono_pu, "pu"),
        same_class: v.class == class,
    }
}

/// Every field of a serde struct as `name = value` rows (nested objects with dotted names).
fn flattened<T: Serialize>(value: &T) -> Vec<Row> {
    let mut rows = Vec::new();
    match serde_json::to_value(value) {
        Ok(v) => {
            for (key, leaf_value) in crate::table::flatten_value(&v) {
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

fn leaf(v: &serde_json::Value) -> String {
    use serde_json::Value as J;
    match v {
        J::Null => "—".into(),
        J::String(s) => s.clone(),
        J::Number(n) => n.as_f64().map_or_else(|| n.to_string(), num),
        J::Array(a) => a.iter().map(leaf).collect::<Vec<_>>().join(", "),
        other => other.to_string(),
    }
}

fn conventions(r: &CheckReport) -> Vec<Row> {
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

fn bound_rows(b: &BoundSummary) -> Vec<Row> {
    vec![
        Row::new("status", b.status.clone(), ""),
        Row::new(
            "solver status",
            b.solver_status.clone().unwrap_or_else(|| "—".into()),
            "Clarabel",
        ),
        Row::new(
            "iterations",
            b.iterations.map_or_else(|| "—".into(), |i| i.to_string()),
            "",
        ),
        Row::new(
            "t_lim",
            b.t_lim_s.map_or_else(|| "—".into(), ms),
            "limiter engagement of the frozen response",
        ),
        Row::new(
            "P_pre (bound)",
            qty(Some(b.p_pre_pu), "pu"),
            "P_poi(0−) of the declared conditions",
        ),
        Row::new(
            "P_min^ph2",
            qty(b.p_min_ph2_pu, "pu"),
            "at the declared I_max",
        ),
        Row::new(
            "Phase-2 window",
            format!("{} … {}", ms(b.window_s.0), ms(b.window_s.1)),
            "after the jump",
        ),
    ]
}

fn trace_view(r: &CheckReport) -> TraceView {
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
        solver_status: t.solver_status.clone().unwrap_or_else(|| "—".into()),
        solver_iterations: t
            .solver_iterations
            .map_or_else(|| "—".into(), |i| i.to_string()),
    }
}

/// Half a nominal cycle (s): the initial window in which the geometric dip is measured.
fn half_cycle_s(r: &CheckReport) -> f64 {
    0.5 / r.conditions.f_nom_hz
}

/// What the plots show, in words (the windows and lines with their values).
fn plot_notes(r: &CheckReport) -> Vec<String> {
    let mut notes = vec![format!(
        "Geometric-dip window: 0 … {} after the jump (half a cycle).",
        ms(half_cycle_s(r))
    )];
    match &r.bound {
        Some(b) => notes.push(format!(
            "Phase-2 window: {} … {} (the bound's P_min window).",
            ms(b.window_s.0),
            ms(b.window_s.1)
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
fn p_pre(r: &CheckReport) -> Option<f64> {
    r.p_pre_pu.or(r.bound.as_ref().map(|b| b.p_pre_pu))
}

// ---------------------------------------------------------------------------------------------
// Plots

/// Plot size (px).
const PLOT_W: u32 = 760;
const PLOT_H: u32 = 340;
/// Decimation: one min/max pair per column of this many columns.
const COLUMNS: usize = 700;
/// Values beyond this magnitude are drawn at it (keeps the axis arithmetic finite).
const Y_CLAMP: f64 = 1e300;
const MEASURED: RGBColor = RGBColor(31, 119, 180);
const BOUND: RGBColor = RGBColor(214, 39, 40);
const GEOMETRIC: RGBColor = RGBColor(255, 127, 14);
const PHASE2: RGBColor = RGBColor(44, 160, 44);
const THRESHOLD: RGBColor = RGBColor(148, 103, 189);

/// The two inline SVG plots (fixed labels and formatted numbers only).
#[derive(Debug, Default)]
struct Plots {
    power: String,
    current: String,
}

impl Plots {
    fn new(r: &CheckReport) -> Result<Self> {
        let x = x_range_ms(r);
        let pick = |f: fn(&Series) -> (&[f64], &[f64])| {
            r.series.as_ref().map_or_else(Vec::new, |s| {
                let (t, y) = f(s);
                decimate(t, y, x)
            })
        };
        let windows = windows_ms(r);
        let p_pre = p_pre(r);
        let power = Figure {
            title: "P_poi: measured vs the OCP-optimal trajectory at the declared I_max",
            y_desc: "P_poi (pu)",
            measured: ("measured P_poi", pick(|s| (&s.t_s, &s.p_poi_pu))),
            bound: (
                "OCP bound P_poi",
                pick(|s| (&s.bound_t_s, &s.bound_p_poi_pu)),
            ),
            levels: p_pre.map(|p| ("P_pre", p, BLACK)).into_iter().collect(),
            windows: &windows,
        };
        let current = Figure {
            title: "|i2|: measured vs the OCP-optimal trajectory, with I_th and I_max",
            y_desc: "|i2| (pu)",
            measured: ("measured |i2|", pick(|s| (&s.t_s, &s.i2_pu))),
            bound: ("OCP bound |i2|", pick(|s| (&s.bound_t_s, &s.bound_i2_pu))),
            levels: vec![
                ("I_th", r.conventions.i_th_pu, THRESHOLD),
                ("I_max declared", r.i_max_declared_pu, BLACK),
            ],
            windows: &windows,
        };
        Ok(Self {
            power: power.svg(x)?,
            current: current.svg(x)?,
        })
    }
}

/// A shaded time window (ms) with its legend label.
struct Window {
    label: &'static str,
    from_ms: f64,
    to_ms: f64,
    color: RGBColor,
}

/// The geometric-dip window (half a cycle) and the bound's Phase-2 window, in ms.
fn windows_ms(r: &CheckReport) -> Vec<Window> {
    let mut w = vec![Window {
        label: "geometric-dip window",
        from_ms: 0.0,
        to_ms: half_cycle_s(r) * 1e3,
        color: GEOMETRIC,
    }];
    if let Some(b) = &r.bound {
        w.push(Window {
            label: "Phase-2 window",
            from_ms: b.window_s.0 * 1e3,
            to_ms: b.window_s.1 * 1e3,
            color: PHASE2,
        });
    }
    w
}

/// Time axis (ms): 20 ms before the jump to the end of the bound horizon plus a quarter.
fn x_range_ms(r: &CheckReport) -> (f64, f64) {
    let bound_end = r.series.as_ref().and_then(|s| s.bound_t_s.last().copied());
    let window_end = r.bound.as_ref().map(|b| b.window_s.1);
    let horizon_end =
        r.bound.as_ref().and_then(|b| b.t_lim_s).unwrap_or(0.0) + r.conventions.horizon();
    let end_ms = [bound_end, window_end, Some(horizon_end)]
        .into_iter()
        .flatten()
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max)
        .min(1e9)
        * 1e3;
    let end_ms = if end_ms > 0.0 { end_ms } else { 100.0 };
    (-20.0, end_ms + (0.25 * end_ms).max(10.0))
}

/// Min/max decimation: for each of [`COLUMNS`] columns of `x` (ms), the smallest and the
/// largest finite sample, in time order. Samples outside `x` and non-finite ones are dropped.
fn decimate(t_s: &[f64], y: &[f64], x: (f64, f64)) -> Vec<(f64, f64)> {
    let mut cols: Vec<Option<[(usize, f64, f64); 2]>> = vec![None; COLUMNS];
    let width = x.1 - x.0;
    for (k, (&t, &v)) in t_s.iter().zip(y).enumerate() {
        let t_ms = t * 1e3;
        if !(t_ms.is_finite() && v.is_finite()) || t_ms < x.0 || t_ms > x.1 {
            continue;
        }
        let v = v.clamp(-Y_CLAMP, Y_CLAMP);
        let c = (((t_ms - x.0) / width * COLUMNS as f64) as usize).min(COLUMNS - 1);
        let slot = cols[c].get_or_insert([(k, t_ms, v), (k, t_ms, v)]);
        if v < slot[0].2 {
            slot[0] = (k, t_ms, v);
        }
        if v > slot[1].2 {
            slot[1] = (k, t_ms, v);
        }
    }
    let mut out = Vec::with_capacity(2 * COLUMNS);
    for [lo, hi] in cols.into_iter().flatten() {
        let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
        out.push((a.1, a.2));
        if b.0 != a.0 {
            out.push((b.1, b.2));
        }
    }
    out
}

/// One plot: measured solid, bound dashed, horizontal levels, shaded windows.
struct Figure<'a> {
    title: &'static str,
    y_desc: &'static str,
    measured: (&'static str, Vec<(f64, f64)>),
    bound: (&'static str, Vec<(f64, f64)>),
    levels: Vec<(&'static str, f64, RGBColor)>,
    windows: &'a [Window],
}

impl Figure<'_> {
    /// The y range covering every drawn value, padded by 8 %.
    fn y_range(&self) -> (f64, f64) {
        let values = self
            .measured
            .1
            .iter()
            .chain(&self.bound.1)
            .map(|p| p.1)
            .chain(self.levels.iter().map(|l| l.1));
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .map(|v| v.clamp(-Y_CLAMP, Y_CLAMP))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        if lo > hi {
            return (0.0, 1.0);
        }
        let pad = if hi > lo {
            0.08 * (hi - lo)
        } else {
            (0.05 * hi.abs()).max(0.05)
        };
        (lo - pad, hi + pad)
    }

    /// Draws the figure as an inline `<svg>` element (no XML namespace: it lives in HTML).
    fn svg(&self, x: (f64, f64)) -> Result<String> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (PLOT_W, PLOT_H)).into_drawing_area();
            self.draw(&root, x).map_err(render_err)?;
            root.present().map_err(render_err)?;
        }
        Ok(svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", " role=\"img\"", 1))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        x: (f64, f64),
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let y = self.y_range();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        chart
            .configure_mesh()
            .x_desc("time after the jump (ms)")
            .y_desc(self.y_desc)
            .x_label_formatter(&|v| sig(*v, 3))
            .y_label_formatter(&|v| sig(*v, 3))
            .light_line_style(WHITE)
            .draw()?;
        for w in self.windows {
            let (a, b) = (w.from_ms.max(x.0), w.to_ms.min(x.1));
            if a < b {
                let color = w.color;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(a, y.0), (b, y.1)],
                        color.mix(0.15).filled(),
                    )))?
                    .label(w.label)
                    .legend(move |(px, py)| {
                        Rectangle::new([(px, py - 5), (px + 16, py + 5)], color.mix(0.3).filled())
                    });
            }
        }
        for &(label, level, color) in &self.levels {
            let level = level.clamp(-Y_CLAMP, Y_CLAMP);
            chart
                .draw_series(LineSeries::new(
                    [(x.0, level), (x.1, level)],
                    color.stroke_width(1),
                ))?
                .label(label)
                .legend(move |(px, py)| {
                    PathElement::new([(px, py), (px + 16, py)], color.stroke_width(1))
                });
        }
        if !self.measured.1.is_empty() {
            chart
                .draw_series(LineSeries::new(
                    self.measured.1.iter().copied(),
                    MEASURED.stroke_width(2),
                ))?
                .label(self.measured.0)
                .legend(|(px, py)| {
                    PathElement::new([(px, py), (px + 16, py)], MEASURED.stroke_width(2))
                });
        }
        if !self.bound.1.is_empty() {
            chart
                .draw_series(DashedLineSeries::new(
                    self.bound.1.iter().copied(),
                    6,
                    4,
                    BOUND.stroke_width(2),
                ))?
                .label(self.bound.0)
                .legend(|(px, py)| {
                    PathElement::new([(px, py), (px + 16, py)], BOUND.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}
