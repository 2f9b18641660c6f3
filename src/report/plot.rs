//! The inline SVG plots of the HTML report (plotters):
//! - P_poi over the whole trace (overview) and over the first cycles after the jump (zoom),
//!   against the OCP-optimal trajectory at the declared I_max, with the pack's envelope band
//!   when a criterion has one and the samples outside it marked;
//! - |i2| against I_th and I_max over the zoom;
//! - the optimum's P_min^ph2 against I_max (raw, and read like the trace) with the declared
//!   I_max, I_eq and I_mono marked and the measured minimum drawn.
//!
//! Every figure keeps its legend in a column of its own right of the data (nothing is drawn
//! over a curve), draws a visible grid, and names every shaded window in the legend (saying
//! when two overlap). Each `<svg>` carries `data-plot-area="x0 y0 x1 y1"`, the pixel box of its
//! data region, for the browser test. Long series are decimated to a min/max pair per pixel
//! column. Only fixed labels and numbers formatted here reach the SVG.

use super::*;
use crate::numfmt::sig;

/// Plot size (px).
pub(super) const PLOT_W: u32 = 900;
pub(super) const PLOT_H: u32 = 360;
/// Width of the legend column right of the data (px).
pub(super) const LEGEND_W: u32 = 230;
/// Decimation: one min/max pair per column of this many columns.
pub(super) const COLUMNS: usize = 640;
/// Values beyond this magnitude are drawn at it (keeps the axis arithmetic finite).
pub(super) const Y_CLAMP: f64 = 1e300;
pub(super) const MEASURED: RGBColor = RGBColor(31, 119, 180);
pub(super) const BOUND: RGBColor = RGBColor(214, 39, 40);
pub(super) const GEOMETRIC: RGBColor = RGBColor(255, 127, 14);
pub(super) const PHASE2: RGBColor = RGBColor(44, 160, 44);
pub(super) const THRESHOLD: RGBColor = RGBColor(148, 103, 189);
pub(super) const ENVELOPE: RGBColor = RGBColor(127, 127, 127);
pub(super) const OUTSIDE: RGBColor = RGBColor(227, 0, 140);
/// Grid lines (fine and bold), visible on white.
pub(super) const GRID: RGBColor = RGBColor(236, 236, 236);
pub(super) const GRID_BOLD: RGBColor = RGBColor(200, 200, 200);
/// Most samples outside the envelope marked one by one; beyond, every k-th.
const MAX_MARKS: usize = 400;

/// The inline SVG plots (fixed labels and formatted numbers only).
#[derive(Debug, Default)]
pub(super) struct Plots {
    pub(super) overview: String,
    pub(super) zoom: String,
    pub(super) current: String,
    pub(super) curve: String,
}

impl Plots {
    pub(super) fn new(r: &CheckReport) -> Result<Self> {
        let zoom = zoom_ms(r);
        let overview = overview_ms(r, zoom);
        let windows = windows_ms(r);
        let power = |x: (f64, f64), title: String| {
            let pick = |f: fn(&Series) -> (&[f64], &[f64])| pick(r, f, x);
            let mut curves = vec![
                Curve::solid("measured P_poi", pick(|s| (&s.t_s, &s.p_poi_pu)), MEASURED),
                Curve::dashed(
                    "OCP bound P_poi at the declared I_max",
                    pick(|s| (&s.bound_t_s, &s.bound_p_poi_pu)),
                    BOUND,
                ),
            ];
            let envelope = envelope(r, x);
            if let Some(e) = &envelope {
                curves.push(Curve::dashed(
                    "envelope, nominal response",
                    e.nominal.clone(),
                    ENVELOPE,
                ));
            }
            Figure {
                title,
                y_desc: "P_poi (pu)",
                curves,
                envelope,
                levels: p_pre(r).map(|p| ("P_pre", p, BLACK)).into_iter().collect(),
                marks: Vec::new(),
                x_desc: TIME_AXIS,
                windows: &windows,
            }
            .svg(x)
        };
        let pick_i = |f: fn(&Series) -> (&[f64], &[f64])| pick(r, f, zoom);
        let current = Figure {
            title: "|i2| in the first cycles: measured vs the OCP-optimal trajectory".into(),
            y_desc: "|i2| (pu)",
            curves: vec![
                Curve::solid("measured |i2|", pick_i(|s| (&s.t_s, &s.i2_pu)), MEASURED),
                Curve::dashed(
                    "OCP bound |i2|",
                    pick_i(|s| (&s.bound_t_s, &s.bound_i2_pu)),
                    BOUND,
                ),
            ],
            envelope: None,
            levels: vec![
                ("I_th", r.conventions.i_th_pu, THRESHOLD),
                ("I_max declared", r.i_max_declared_pu, BLACK),
            ],
            marks: Vec::new(),
            x_desc: TIME_AXIS,
            windows: &windows,
        };
        Ok(Self {
            overview: power(overview, "P_poi over the whole trace".into())?,
            zoom: power(
                zoom,
                format!(
                    "P_poi in the first cycles ({} … {} ms after the jump)",
                    sig(zoom.0, 3),
                    sig(zoom.1, 3)
                ),
            )?,
            current: current.svg(zoom)?,
            curve: curve_figure(r)?,
        })
    }
}

const TIME_AXIS: &str = "time after the jump (ms)";

/// One series of a report's trace or bound, decimated over `x` (ms).
fn pick(r: &CheckReport, f: fn(&Series) -> (&[f64], &[f64]), x: (f64, f64)) -> Vec<(f64, f64)> {
    r.series.as_ref().map_or_else(Vec::new, |s| {
        let (t, y) = f(s);
        decimate(t, y, x)
    })
}

/// The first envelope band of the criteria, over `x` (ms), with its out-of-band samples.
fn envelope(r: &CheckReport, x: (f64, f64)) -> Option<Envelope> {
    let (id, b) = r
        .criteria
        .iter()
        .find_map(|c| c.band.as_ref().map(|b| (&c.id, b)))?;
    let inside = |t_s: f64| (x.0..=x.1).contains(&(t_s * 1e3));
    let band: Vec<(f64, f64, f64)> = b
        .time_s
        .iter()
        .zip(b.p_down_pu.iter().zip(&b.p_up_pu))
        .filter(|(t, _)| inside(**t))
        .map(|(&t, (&lo, &hi))| (t * 1e3, clamp(lo), clamp(hi)))
        .collect();
    let nominal = b
        .time_s
        .iter()
        .zip(&b.p_pcc_pu)
        .filter(|(t, _)| inside(**t))
        .map(|(&t, &p)| (t * 1e3, clamp(p)))
        .collect();
    let outside: Vec<(f64, f64)> = b
        .outside_t_s
        .iter()
        .zip(&b.outside_p_pu)
        .filter(|(t, p)| inside(**t) && p.is_finite())
        .map(|(&t, &p)| (t * 1e3, clamp(p)))
        .collect();
    let every = outside.len().div_ceil(MAX_MARKS).max(1);
    let outside_label = match (outside.len(), every) {
        (n, 1) => format!("{n} samples outside the band"),
        (n, k) => format!("{n} samples outside the band (every {k}th marked)"),
    };
    Some(Envelope {
        label: format!("envelope band ({id})"),
        band,
        nominal,
        outside_label,
        outside: outside.into_iter().step_by(every).collect(),
    })
}

fn clamp(v: f64) -> f64 {
    v.clamp(-Y_CLAMP, Y_CLAMP)
}

/// P_min^ph2 against I_max: the solved points of the curve, the declared I_max, I_eq and
/// I_mono, and the trace's own minimum. Empty without a curve.
fn curve_figure(r: &CheckReport) -> Result<String> {
    let pts = &r.dip_curve;
    let (Some(first), Some(last)) = (pts.first(), pts.last()) else {
        return Ok(String::new());
    };
    let p_pre = r.bound.as_ref().map_or(1.0, |b| b.p_pre_pu);
    // A dip is below P_pre after a negative jump, above it after a positive one.
    let dir = r.conditions.opposing_sign();
    let mut marks = vec![("I_max declared", r.i_max_declared_pu, BLACK)];
    marks.extend(r.i_max_equivalent_pu.map(|i| ("I_eq", i, MEASURED)));
    marks.extend(r.i_mono_pu.map(|i| ("I_mono", i, BOUND)));
    let lo = marks.iter().map(|m| m.1).fold(first.i_max_pu, f64::min);
    let hi = marks.iter().map(|m| m.1).fold(last.i_max_pu, f64::max);
    let pad = 0.05 * (hi - lo).max(0.05);
    let fig = Figure {
        title: "P_min^ph2 of the optimum against I_max".into(),
        y_desc: "P_min^ph2 (pu)",
        curves: vec![
            Curve::solid(
                "optimum read like the trace",
                pts.iter()
                    .map(|p| (p.i_max_pu, p_pre - dir * p.dip_seen_pu))
                    .collect(),
                MEASURED,
            ),
            Curve::dashed(
                "optimum, raw P_poi",
                pts.iter().map(|p| (p.i_max_pu, p.p_min_ph2_pu)).collect(),
                BOUND,
            ),
        ],
        envelope: None,
        levels: r
            .dip_measured_pu
            .map(|d| ("trace's P_pre − dip", p_pre - dir * d, PHASE2))
            .into_iter()
            .collect(),
        marks,
        x_desc: "current limit I_max (pu)",
        windows: &[],
    };
    fig.svg((lo - pad, hi + pad))
}

/// A shaded time window (ms) with its legend label.
pub(super) struct Window {
    label: String,
    from_ms: f64,
    to_ms: f64,
    color: RGBColor,
}

/// The geometric-dip window (half a cycle) and the bound's Phase-2 window, in ms; a label
/// says when the two overlap (their shades then mix).
pub(super) fn windows_ms(r: &CheckReport) -> Vec<Window> {
    let half_ms = half_cycle_s(r) * 1e3;
    let mut w = vec![Window {
        label: format!("geometric-dip window (0 … {} ms)", sig(half_ms, 3)),
        from_ms: 0.0,
        to_ms: half_ms,
        color: GEOMETRIC,
    }];
    if let Some(b) = &r.bound {
        let (a, z) = (b.window_s.0 * 1e3, b.window_s.1 * 1e3);
        let overlap = if a < half_ms && z > 0.0 {
            ", overlaps the geometric"
        } else {
            ""
        };
        w.push(Window {
            label: format!("Phase-2 window ({} … {} ms{overlap})", sig(a, 3), sig(z, 3)),
            from_ms: a,
            to_ms: z,
            color: PHASE2,
        });
    }
    w
}

/// The zoom's time axis (ms): one cycle before the jump to three cycles after it, or to the
/// end of the bound's Phase-2 window when that is later.
pub(super) fn zoom_ms(r: &CheckReport) -> (f64, f64) {
    let cycle_ms = 2.0 * half_cycle_s(r) * 1e3;
    let cycle_ms = if cycle_ms.is_finite() && cycle_ms > 0.0 {
        cycle_ms
    } else {
        20.0
    };
    let window_end = r.bound.as_ref().map_or(0.0, |b| b.window_s.1 * 1e3);
    let end = (3.0 * cycle_ms).max(window_end.min(1e9));
    (-cycle_ms, end)
}

/// The overview's time axis (ms): the whole trace (at most a tenth of the span, and at least
/// 20 ms, before the jump), never shorter than the zoom.
pub(super) fn overview_ms(r: &CheckReport, zoom: (f64, f64)) -> (f64, f64) {
    let times = r.series.as_ref().map_or(&[][..], |s| &s.t_s[..]);
    let finite = || times.iter().copied().filter(|t| t.is_finite());
    let (Some(first), Some(last)) = (finite().reduce(f64::min), finite().reduce(f64::max)) else {
        return zoom;
    };
    let end = (last * 1e3).clamp(zoom.1, 1e12);
    let start = (first * 1e3).max(-(0.1 * end).max(20.0)).min(zoom.0);
    (start, end)
}

/// [`crate::series::decimate`] to [`COLUMNS`] columns, values clamped to [`Y_CLAMP`].
pub(super) fn decimate(t_s: &[f64], y: &[f64], x: (f64, f64)) -> Vec<(f64, f64)> {
    crate::series::decimate(t_s, y, x, COLUMNS)
        .into_iter()
        .map(|(t, v)| (t, clamp(v)))
        .collect()
}

/// A chart's frame: caption, axes with their labels (three significant digits), grid.
pub(super) struct Frame<'a> {
    pub(super) title: &'a str,
    pub(super) x_desc: &'a str,
    pub(super) y_desc: &'a str,
}

/// The chart type of every plot (f64 axes).
pub(super) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A drawing error of the backend `DB`.
pub(super) type Drawn<T, DB> =
    std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

impl Frame<'_> {
    /// Draws the frame on `area` over `x` × `y` and returns the chart to draw into.
    pub(super) fn chart<'b, DB: DrawingBackend>(
        &self,
        area: &'b DrawingArea<DB, Shift>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> Drawn<Chart<'b, DB>, DB> {
        let mut chart = ChartBuilder::on(area)
            .caption(self.title, ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .x_label_formatter(&|v| sig(*v, 3))
            .y_label_formatter(&|v| sig(*v, 3))
            .light_line_style(GRID)
            .bold_line_style(GRID_BOLD)
            .draw()?;
        Ok(chart)
    }
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub(super) enum Glyph {
    /// A solid line of this width.
    Line(RGBColor, u32),
    /// A dashed line of this width.
    Dashed(RGBColor, u32),
    /// A shaded area.
    Area(RGBColor),
    /// A sample marker.
    Cross(RGBColor),
}

/// One legend entry.
pub(super) struct Entry {
    pub(super) label: String,
    pub(super) glyph: Glyph,
}

/// Characters per legend line before it wraps.
const LEGEND_CHARS: usize = 30;

/// Draws `entries` top-down in the legend column `area` (outside the data).
pub(super) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Drawn<(), DB> {
    let mut y = 36;
    for e in entries {
        let (a, b) = ((6, y), (30, y));
        match e.glyph {
            Glyph::Line(c, w) => area.draw(&PathElement::new([a, b], c.stroke_width(w)))?,
            Glyph::Dashed(c, w) => {
                for k in 0..3 {
                    let x = 6 + 9 * k;
                    area.draw(&PathElement::new([(x, y), (x + 6, y)], c.stroke_width(w)))?;
                }
            }
            Glyph::Area(c) => area.draw(&Rectangle::new(
                [(6, y - 6), (30, y + 6)],
                c.mix(0.3).filled(),
            ))?,
            Glyph::Cross(c) => area.draw(&Cross::new((18, y), 4, c.stroke_width(2)))?,
        }
        for line in wrap(&e.label) {
            area.draw(&Text::new(line, (36, y - 7), ("sans-serif", 12)))?;
            y += 15;
        }
        y += 7;
    }
    Ok(())
}

/// `label` broken at spaces into lines of at most [`LEGEND_CHARS`] characters.
fn wrap(label: &str) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in label.split(' ') {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= LEGEND_CHARS => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// Draws a figure of [`PLOT_W`] × [`PLOT_H`] as an inline `<svg>` element (no XML namespace:
/// it lives in HTML). `draw` returns the pixel box of the data region, written as the
/// element's `data-plot-area`.
pub(super) fn svg_of(
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Drawn<PlotArea, SVGBackend<'static>>,
) -> Result<String> {
    let mut svg = String::new();
    let area = {
        let root = SVGBackend::with_string(&mut svg, (PLOT_W, PLOT_H)).into_drawing_area();
        root.fill(&WHITE).map_err(render_err)?;
        let area = draw(&root).map_err(render_err)?;
        root.present().map_err(render_err)?;
        area
    };
    let attrs = format!(
        " role=\"img\" data-plot-area=\"{} {} {} {}\"",
        area.0.start, area.1.start, area.0.end, area.1.end
    );
    Ok(svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", &attrs, 1))
}

/// The pixel ranges (x, y) of a chart's data region.
pub(super) type PlotArea = (std::ops::Range<i32>, std::ops::Range<i32>);

/// A line of a figure.
struct Curve {
    label: &'static str,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    dashed: bool,
}

impl Curve {
    fn solid(label: &'static str, pts: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label,
            pts,
            color,
            dashed: false,
        }
    }
    fn dashed(label: &'static str, pts: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            dashed: true,
            ..Self::solid(label, pts, color)
        }
    }
}

/// An envelope band over the plotted range (ms), its nominal curve and the samples outside.
struct Envelope {
    label: String,
    band: Vec<(f64, f64, f64)>,
    nominal: Vec<(f64, f64)>,
    outside_label: String,
    outside: Vec<(f64, f64)>,
}

/// One plot: curves (the first, measured, on top), an optional envelope band, horizontal
/// levels, vertical marks and shaded windows; the legend in its own column.
struct Figure<'a> {
    title: String,
    y_desc: &'static str,
    curves: Vec<Curve>,
    envelope: Option<Envelope>,
    levels: Vec<(&'static str, f64, RGBColor)>,
    /// Vertical markers `(label, x, colour)`.
    marks: Vec<(&'static str, f64, RGBColor)>,
    x_desc: &'static str,
    windows: &'a [Window],
}

impl Figure<'_> {
    /// The y range covering every drawn value, padded by 8 %.
    fn y_range(&self) -> (f64, f64) {
        let band = self
            .envelope
            .iter()
            .flat_map(|e| e.band.iter().flat_map(|b| [b.1, b.2]));
        let values = self
            .curves
            .iter()
            .flat_map(|c| c.pts.iter().map(|p| p.1))
            .chain(band)
            .chain(self.levels.iter().map(|l| l.1));
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .map(clamp)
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

    fn svg(&self, x: (f64, f64)) -> Result<String> {
        svg_of(|root| self.draw(root, x))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        x: (f64, f64),
    ) -> Drawn<PlotArea, DB> {
        let y = self.y_range();
        let (plot, legend) = root.split_horizontally(PLOT_W - LEGEND_W);
        let frame = Frame {
            title: &self.title,
            x_desc: self.x_desc,
            y_desc: self.y_desc,
        };
        let mut chart = frame.chart(&plot, x, y)?;
        let mut entries = Vec::new();
        for w in self.windows {
            let (a, b) = (w.from_ms.max(x.0), w.to_ms.min(x.1));
            if a < b {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, y.0), (b, y.1)],
                    w.color.mix(0.15).filled(),
                )))?;
                entries.push(Entry {
                    label: w.label.clone(),
                    glyph: Glyph::Area(w.color),
                });
            }
        }
        if let Some(e) = self.envelope.as_ref().filter(|e| e.band.len() > 1) {
            let outline = e.band.iter().map(|b| (b.0, b.2));
            let back = e.band.iter().rev().map(|b| (b.0, b.1));
            chart.draw_series(std::iter::once(Polygon::new(
                outline.chain(back).collect::<Vec<_>>(),
                ENVELOPE.mix(0.25).filled(),
            )))?;
            entries.push(Entry {
                label: e.label.clone(),
                glyph: Glyph::Area(ENVELOPE),
            });
        }
        for &(label, level, color) in &self.levels {
            chart.draw_series(LineSeries::new(
                [(x.0, clamp(level)), (x.1, clamp(level))],
                color.stroke_width(1),
            ))?;
            entries.push(Entry {
                label: label.into(),
                glyph: Glyph::Line(color, 1),
            });
        }
        for &(label, at, color) in &self.marks {
            chart.draw_series(DashedLineSeries::new(
                [(at, y.0), (at, y.1)],
                3,
                3,
                color.stroke_width(1),
            ))?;
            entries.push(Entry {
                label: label.into(),
                glyph: Glyph::Dashed(color, 1),
            });
        }
        // Reversed, so that the first curve (the measured one) is drawn on top.
        for c in self.curves.iter().rev().filter(|c| !c.pts.is_empty()) {
            let style = c.color.stroke_width(2);
            if c.dashed {
                chart.draw_series(DashedLineSeries::new(c.pts.iter().copied(), 6, 4, style))?;
            } else {
                chart.draw_series(LineSeries::new(c.pts.iter().copied(), style))?;
            }
        }
        for c in self.curves.iter().filter(|c| !c.pts.is_empty()) {
            entries.push(Entry {
                label: c.label.into(),
                glyph: match c.dashed {
                    true => Glyph::Dashed(c.color, 2),
                    false => Glyph::Line(c.color, 2),
                },
            });
        }
        if let Some(e) = self.envelope.as_ref().filter(|e| !e.outside.is_empty()) {
            chart.draw_series(
                e.outside
                    .iter()
                    .map(|&p| Cross::new(p, 3, OUTSIDE.stroke_width(1))),
            )?;
            entries.push(Entry {
                label: e.outside_label.clone(),
                glyph: Glyph::Cross(OUTSIDE),
            });
        }
        draw_legend(&legend, &entries)?;
        Ok(chart.plotting_area().get_pixel_range())
    }
}
