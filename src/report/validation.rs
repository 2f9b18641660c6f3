//! Renders a [`Validation`] (the reference models against the bound) as one self-contained
//! HTML page (`templates/validation.html.j2`: the table beside the paper's, the notes, and
//! per model one inline SVG of P_poi after the jump for several I_max, the Phase-2 window
//! shaded) and the kept trajectories as long-format CSV. Numbers are formatted here; names
//! from model files are escaped by the template.

use super::*;
use crate::sim::validate::{ModelResult, Validation};

const VALIDATION_HTML: &str = "validation.html.j2";
const VALIDATION_HTML_SOURCE: &str = include_str!("../../templates/validation.html.j2");

/// Line colours of the I_max curves, in order.
const PALETTE: [RGBColor; 6] = [
    RGBColor(198, 40, 40),
    RGBColor(239, 108, 0),
    RGBColor(46, 125, 50),
    RGBColor(21, 101, 192),
    RGBColor(106, 27, 154),
    RGBColor(97, 97, 97),
];

fn fixed3(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.3}"))
}

fn pct(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:+.1} %"))
}

fn model_view(m: &ModelResult, v: &Validation) -> serde_json::Value {
    let paper_gap = m
        .paper_i_mono_pu
        .map(|p| (p - v.paper_bound_pu) / v.paper_bound_pu * 100.0);
    let runs: Vec<serde_json::Value> = m
        .runs
        .iter()
        .map(|r| {
            serde_json::json!({
                "i_max": format!("{:.3}", r.i_max_pu),
                "dip": r.dip_pu.map_or("—".into(), |d| format!("{d:.4}")),
                "monotonic": if r.monotonic { "yes" } else { "no" },
                "p_min": fixed3(r.p_min_pu),
                "p_rec": fixed3(r.p_at_recovery_pu),
                "recovered": if r.recovered { "yes" } else { "no" },
                "i2_max": fixed3(r.i2_max_pu),
                "error": r.error.clone().unwrap_or_default(),
            })
        })
        .collect();
    serde_json::json!({
        "model": m.model, "name": m.name, "status": m.status,
        "i_mono": fixed3(m.i_mono_pu), "gap": pct(m.gap_pct),
        "paper": fixed3(m.paper_i_mono_pu), "paper_gap": pct(paper_gap),
        "runs": runs,
    })
}

/// The validation page.
pub fn html(v: &Validation) -> Result<String> {
    let plots: Vec<Value> = v
        .models
        .iter()
        .map(|m| figure(m, v).map(Value::from_safe_string))
        .collect::<Result<_>>()?;
    let env = environment()?;
    let template = env
        .template_from_named_str(VALIDATION_HTML, VALIDATION_HTML_SOURCE)
        .map_err(render_err)?;
    let c = &v.conditions;
    let ctx = context! {
        conditions => format!(
            "Δθ = {}°, SCR {}, X/R {}, L2 {} pu, P_pre {} pu, Q_pre {} pu",
            num(c.dtheta_rad.to_degrees()), num(c.scr), num(c.xr), num(c.l2_pu),
            num(c.p_pre_pu), num(c.q_pre_pu)
        ),
        filter => v.filter_ms.map_or("none (raw)".into(), |m| format!("first-order, τ = {} ms", num(m))),
        window => v.window_ms.map_or("—".into(), |(a, b)| format!("{}–{} ms after the jump", num(a), num(b))),
        bound => fixed3(v.bound_i_mono_pu),
        bound_raw => fixed3(v.bound_i_mono_raw_pu),
        paper_bound => fixed3(Some(v.paper_bound_pu)),
        models => Value::from(Serde(v.models.iter().map(|m| model_view(m, v)).collect::<Vec<_>>())),
        plots => plots,
        notes => v.notes.clone(),
        caveat => v.caveat,
    };
    template.render(ctx).map_err(render_err)
}

/// The kept trajectories as CSV: `model,i_max_pu,t_ms,p_poi_pu` (quoting by the csv crate).
pub fn trajectories_csv(v: &Validation) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["model", "i_max_pu", "t_ms", "p_poi_pu"])
        .map_err(render_err)?;
    for m in &v.models {
        for t in &m.trajectories {
            for (x, p) in t.t_ms.iter().zip(&t.p_poi_pu) {
                let i = t.i_max_pu.to_string();
                w.write_record([m.model.as_str(), &i, &x.to_string(), &p.to_string()])
                    .map_err(render_err)?;
            }
        }
    }
    String::from_utf8(w.into_inner().map_err(render_err)?).map_err(render_err)
}

fn figure(m: &ModelResult, v: &Validation) -> Result<String> {
    if m.trajectories.is_empty() {
        return Ok(String::new());
    }
    let x = (-5.0, 100.0);
    // `decimate` takes seconds and the x range in ms, and returns ms.
    let series: Vec<Vec<(f64, f64)>> = m
        .trajectories
        .iter()
        .map(|t| {
            let t_s: Vec<f64> = t.t_ms.iter().map(|x| x * 1e-3).collect();
            decimate(&t_s, &t.p_poi_pu, x)
        })
        .collect();
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(_, p) in series.iter().flatten() {
        y0 = y0.min(p.clamp(-Y_CLAMP, Y_CLAMP));
        y1 = y1.max(p.clamp(-Y_CLAMP, Y_CLAMP));
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        (y0, y1) = (y0 - 0.5, y0 + 0.5);
    }
    let pad = 0.06 * (y1 - y0);
    let title = format!("P_poi of {} (filtered as the bound is read)", m.name);
    svg_of(|root| {
        let (plot, legend) = root.split_horizontally(PLOT_W - LEGEND_W);
        let frame = Frame {
            title: &title,
            x_desc: "time after the jump (ms)",
            y_desc: "P_poi (pu)",
        };
        let mut chart = frame.chart(&plot, x, (y0 - pad, y1 + pad))?;
        let mut entries = Vec::new();
        if let Some((a, b)) = v.window_ms {
            chart.draw_series([Rectangle::new(
                [(a, y0 - pad), (b, y1 + pad)],
                PHASE2.mix(0.12).filled(),
            )])?;
            entries.push(Entry {
                label: format!("bound's Phase-2 window {}–{} ms", num(a), num(b)),
                glyph: Glyph::Area(PHASE2),
            });
        }
        for (k, (t, pts)) in m.trajectories.iter().zip(&series).enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?;
            entries.push(Entry {
                label: format!("I_max = {} pu", num(t.i_max_pu)),
                glyph: Glyph::Line(c, 3),
            });
        }
        draw_legend(&legend, &entries)?;
        Ok(chart.plotting_area().get_pixel_range())
    })
}
