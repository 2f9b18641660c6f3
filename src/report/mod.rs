//! Renders a [`CheckReport`] for a reviewer (Markdown or a self-contained HTML page) or for a
//! script (JSON). It makes no decisions: the class, the reasons, the criteria outcomes and the
//! robustness come finished from [`crate::check`] and [`crate::verdict`]; this module only
//! formats numbers, lays out tables and draws the plots.
//!
//! - **JSON** is the report itself, pretty-printed (keys fixed by the struct), its floats
//!   [`crate::numfmt::tidy`] (15 significant digits, shortest round-trip: no binary noise).
//! - **Markdown** and **HTML** come from the minijinja templates `templates/report.md.j2` and
//!   `templates/report.html.j2`, embedded in the binary. Every number is formatted here, to
//!   four significant digits, before it reaches a template, so the output does not depend on
//!   the template engine's float formatting.
//! - The HTML page loads nothing: CSS is inline and the plots are inline SVG drawn by plotters
//!   (P_poi over the whole trace and over the first cycles against the OCP-optimal trajectory
//!   at the declared I_max and the pack's envelope band, |i2| against I_th and I_max, and the
//!   optimum's P_min^ph2 against I_max; see `plot`). Long series are decimated to a min/max
//!   pair per pixel column.
//!
//! Escaping: every string that came from input (channel names, paths, criterion quotes,
//! reasons) is escaped by the template engine: HTML rules for `.html.j2`, and for `.md.j2`
//! `&`, `<` and `>` become entities, `|` is backslash-escaped and line breaks become spaces,
//! so input text can neither inject markup nor break a table. The SVG is the only string
//! marked safe; it contains fixed labels and numbers formatted here, nothing from input.
//!
//! Output is deterministic: the same report gives byte-identical output in every format.

mod fmt;
mod glossary;
mod plot;
pub mod summary;
pub mod validation;
mod view;

pub use fmt::flatten_value;

use crate::check::{BoundSummary, CheckReport, Series};
use crate::error::{Error, Result};
use crate::rules::{CriterionResult, OnFail};
use crate::verdict::Class;
use fmt::*;
use minijinja::syntax::SyntaxConfig;
use minijinja::value::{Serde, Value};
use minijinja::{context, escape_formatter, AutoEscape, Environment, UndefinedBehavior};
use plot::*;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use view::*;

/// Output format of `gfmcheck check` (`--format md|html|json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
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
    render_named(report, format, None)
}

/// [`render`] for a test of a campaign: the first screen names it by `test_id` (the JSON is
/// the report's, unchanged: a campaign row carries its `test_id` itself).
pub fn render_test(report: &CheckReport, format: ReportFormat, test_id: &str) -> Result<String> {
    render_named(report, format, Some(test_id))
}

fn render_named(
    report: &CheckReport,
    format: ReportFormat,
    test_id: Option<&str>,
) -> Result<String> {
    let view = || View::new(report, test_id);
    match format {
        ReportFormat::Json => Ok(crate::numfmt::to_json_pretty(report).map_err(render_err)? + "\n"),
        ReportFormat::Md => render_template(MD_NAME, MD_SOURCE, &view(), None),
        ReportFormat::Html => {
            let plots = Plots::new(report)?;
            render_template(HTML_NAME, HTML_SOURCE, &view(), Some(plots))
        }
    }
}

const MD_NAME: &str = "report.md.j2";
const MD_SOURCE: &str = include_str!("../../templates/report.md.j2");
const HTML_NAME: &str = "report.html.j2";
const HTML_SOURCE: &str = include_str!("../../templates/report.html.j2");
/// Name of the custom auto-escape mode of the Markdown template.
const MARKDOWN: &str = "markdown";

/// The caveat of [`crate::verdict`], stated in every report.
const CAVEAT: &str =
    "The OCP bound minimises voltage-tracking error: its optimum is the best dip among \
    controllers that stay as close to an ideal voltage source as the current limit allows, not \
    among all controllers. A controller that trades voltage-source stiffness for power can dip \
    less, so a shallower dip is a finding to explain (beats_gfm_optimum), not by itself wrong \
    data.";

const MANDATE: &str = "I_mono is the overload a voltage-source inverter needs to recover \
    monotonically: the smallest current capability at which the voltage-tracking-optimal \
    controller has no Phase-2 dip (not a bound on every controller).";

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
        n if n.ends_with(".html.j2") => AutoEscape::Html,
        n if n.ends_with(".md.j2") => AutoEscape::Custom(MARKDOWN.into()),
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
        overview_svg => Value::from_safe_string(plots.overview),
        zoom_svg => Value::from_safe_string(plots.zoom),
        current_svg => Value::from_safe_string(plots.current),
        curve_svg => Value::from_safe_string(plots.curve),
    };
    template.render(ctx).map_err(render_err)
}
