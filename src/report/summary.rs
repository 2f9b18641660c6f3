//! Renders a campaign [`Summary`] as Markdown (`templates/summary.md.j2`) or one
//! self-contained HTML page (`templates/summary.html.j2`: inline CSS, a few lines of inline
//! script that sort the table, one inline SVG overlay of P_poi per plant). Numbers are
//! formatted here (four significant digits; I_mono and I_eq to three decimals, as the classes
//! compare them with a 0.02 pu tolerance); input text is escaped by the templates.

use super::*;
use crate::audit::summary::{Line, Summary, SEVERITY};

const SUMMARY_MD: &str = "summary.md.j2";
const SUMMARY_MD_SOURCE: &str = include_str!("../../templates/summary.md.j2");
const SUMMARY_HTML: &str = "summary.html.j2";
const SUMMARY_HTML_SOURCE: &str = include_str!("../../templates/summary.html.j2");

/// Renders `s` as Markdown or HTML (JSON is the rows themselves: `results.jsonl`).
pub fn render(s: &Summary, format: ReportFormat) -> Result<String> {
    let (name, source) = match format {
        ReportFormat::Html => (SUMMARY_HTML, SUMMARY_HTML_SOURCE),
        _ => (SUMMARY_MD, SUMMARY_MD_SOURCE),
    };
    let overlays: Vec<String> = match format {
        ReportFormat::Html => s
            .plants
            .iter()
            .map(|p| overlay_svg(&p.tests.iter().map(|&i| &s.lines[i]).collect::<Vec<_>>()))
            .collect::<Result<_>>()?,
        _ => vec![String::new(); s.plants.len()],
    };
    let env = environment()?;
    let template = env
        .template_from_named_str(name, source)
        .map_err(render_err)?;
    let ctx = context! {
        s => Value::from(Serde(view(s))),
        overlays => overlays.into_iter().map(Value::from_safe_string).collect::<Vec<_>>(),
        caveat => CAVEAT,
    };
    template.render(ctx).map_err(render_err)
}

fn fixed3(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.3}"))
}

/// Sort key of a number cell (an empty key sorts last).
fn key(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:e}"))
}

fn line_view(l: &Line) -> serde_json::Value {
    serde_json::json!({
        "id": l.id, "plant": l.plant, "class": l.class, "severity": l.severity,
        "dtheta": qty(l.dtheta_deg, "°"), "dtheta_key": key(l.dtheta_deg),
        "p_pre": qty(l.p_pre_pu, ""), "p_pre_key": key(l.p_pre_pu),
        "scr": qty(l.scr, ""), "scr_key": key(l.scr),
        "xr": qty(l.xr, ""), "xr_key": key(l.xr),
        "i_max": fixed3(l.i_max_declared_pu), "i_max_key": key(l.i_max_declared_pu),
        "i_mono": fixed3(l.i_mono_pu), "i_mono_key": key(l.i_mono_pu),
        "i_eq": fixed3(l.i_eq_pu), "i_eq_key": key(l.i_eq_pu),
        "margin": fixed3(l.margin_pu), "margin_key": key(l.margin_pu),
        "reason": l.reason, "report": l.report,
    })
}

fn view(s: &Summary) -> serde_json::Value {
    let plants: Vec<serde_json::Value> = s
        .plants
        .iter()
        .map(|p| {
            let matrix: Vec<serde_json::Value> = p
                .matrix
                .iter()
                .map(|m| {
                    let cells: Vec<Vec<serde_json::Value>> = m
                        .cells
                        .iter()
                        .map(|c| {
                            c.iter()
                                .map(|&i| serde_json::json!({"id": s.lines[i].id, "class": s.lines[i].class, "report": s.lines[i].report}))
                                .collect()
                        })
                        .collect();
                    serde_json::json!({"p_pre": qty(m.p_pre_pu, "pu"), "scr": qty(m.scr, ""), "cells": cells})
                })
                .collect();
            serde_json::json!({
                "name": if p.name.is_empty() { "(no plant)".to_string() } else { p.name.clone() },
                "dtheta": p.dtheta_deg.iter().map(|d| qty(*d, "°")).collect::<Vec<_>>(),
                "matrix": matrix,
                "tests": p.tests.len(),
            })
        })
        .collect();
    serde_json::json!({
        "tests": s.tests,
        "counts": s.counts.iter().map(|(c, n)| serde_json::json!({"class": c, "n": n})).collect::<Vec<_>>(),
        "lines": s.lines.iter().map(line_view).collect::<Vec<_>>(),
        "plants": plants,
    })
}

/// Colour of a class in the overlay (the badge colours of the reports).
fn class_color(class: &str) -> RGBColor {
    match class {
        "compliant" => RGBColor(46, 125, 50),
        "physical_limitation" => RGBColor(21, 101, 192),
        "insufficient_margin" => RGBColor(239, 108, 0),
        "control_deficiency" => RGBColor(198, 40, 40),
        "data_inconsistent" => RGBColor(106, 27, 154),
        _ => RGBColor(97, 97, 97),
    }
}

/// P_poi of every test of a plant, one line each coloured by its class, the legend (one
/// entry per class present) in its own column beside the data.
fn overlay_svg(lines: &[&Line]) -> Result<String> {
    let drawn: Vec<&&Line> = lines.iter().filter(|l| !l.overlay.is_empty()).collect();
    if drawn.is_empty() {
        return Ok(String::new());
    }
    let pts = drawn.iter().flat_map(|l| l.overlay.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(t, p) in pts {
        x0 = x0.min(t);
        x1 = x1.max(t);
        y0 = y0.min(p.clamp(-Y_CLAMP, Y_CLAMP));
        y1 = y1.max(p.clamp(-Y_CLAMP, Y_CLAMP));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = if y1 > y0 { 0.08 * (y1 - y0) } else { 0.05 };
    let (y0, y1) = (y0 - pad, y1 + pad);
    svg_of(|root| draw_overlay(root, &drawn, (x0, x1), (y0, y1)))
}

fn draw_overlay<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    drawn: &[&&Line],
    x: (f64, f64),
    y: (f64, f64),
) -> Drawn<PlotArea, DB> {
    let (plot, legend) = root.split_horizontally(PLOT_W - LEGEND_W);
    let frame = Frame {
        title: "P_poi of every test of the plant",
        x_desc: "time after the jump (ms)",
        y_desc: "P_poi (pu)",
    };
    let mut chart = frame.chart(&plot, x, y)?;
    // Worst last, so that a finding is drawn over the compliant tests.
    for l in drawn.iter().rev() {
        let c = class_color(&l.class);
        chart.draw_series(LineSeries::new(
            l.overlay
                .iter()
                .map(|&(t, p)| (t, p.clamp(-Y_CLAMP, Y_CLAMP))),
            c.mix(0.8).stroke_width(1),
        ))?;
    }
    let entries: Vec<Entry> = SEVERITY
        .iter()
        .filter(|s| drawn.iter().any(|l| l.class == **s))
        .map(|class| Entry {
            label: class.replace('_', " "),
            glyph: Glyph::Line(class_color(class), 3),
        })
        .collect();
    draw_legend(&legend, &entries)?;
    Ok(chart.plotting_area().get_pixel_range())
}
