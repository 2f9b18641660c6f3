//! The inline SVG plots of the HTML report (plotters): P_poi against the OCP-optimal
//! trajectory at the declared I_max, and |i2| against I_th and I_max, with the geometric and
//! Phase-2 windows shaded; and the optimum's P_min^ph2 against I_max (raw, and read like the
//! trace) with the declared I_max, I_eq and I_mono marked and the measured minimum drawn.
//! Long series are decimated to a min/max pair per pixel column. Only fixed labels and
//! numbers formatted here reach the SVG.

use super::*;
use crate::numfmt::sig;

/// Plot size (px).
pub(super) const PLOT_W: u32 = 760;
pub(super) const PLOT_H: u32 = 340;
/// Decimation: one min/max pair per column of this many columns.
pub(super) const COLUMNS: usize = 700;
/// Values beyond this magnitude are drawn at it (keeps the axis arithmetic finite).
pub(super) const Y_CLAMP: f64 = 1e300;
pub(super) const MEASURED: RGBColor = RGBColor(31, 119, 180);
pub(super) const BOUND: RGBColor = RGBColor(214, 39, 40);
pub(super) const GEOMETRIC: RGBColor = RGBColor(255, 127, 14);
pub(super) const PHASE2: RGBColor = RGBColor(44, 160, 44);
pub(super) const THRESHOLD: RGBColor = RGBColor(148, 103, 189);

/// The two inline SVG plots (fixed labels and formatted numbers only).
#[derive(Debug, Default)]
pub(super) struct Plots {
    pub(super) power: String,
    pub(super) current: String,
    pub(super) curve: String,
}

impl Plots {
    pub(super) fn new(r: &CheckReport) -> Result<Self> {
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
            marks: Vec::new(),
            x_desc: TIME_AXIS,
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
            marks: Vec::new(),
            x_desc: TIME_AXIS,
            windows: &windows,
        };
        Ok(Self {
            power: power.svg(x)?,
            current: current.svg(x)?,
            curve: curve_figure(r)?,
        })
    }
}

const TIME_AXIS: &str = "time after the jump (ms)";

/// P_min^ph2 against I_max: the solved points of the curve, the declared I_max, I_eq and
/// I_mono, and the trace's own minimum. Empty without a curve.
fn curve_figure(r: &CheckReport) -> Result<String> {
    let pts = &r.dip_curve;
    let (Some(first), Some(last)) = (pts.first(), pts.last()) else {
        return Ok(String::new());
    };
    let p_pre = r.bound.as_ref().map_or(1.0, |b| b.p_pre_pu);
    let mut marks = vec![("I_max declared", r.i_max_declared_pu, BLACK)];
    marks.extend(r.i_max_equivalent_pu.map(|i| ("I_eq", i, MEASURED)));
    marks.extend(r.i_mono_pu.map(|i| ("I_mono", i, BOUND)));
    let lo = marks.iter().map(|m| m.1).fold(first.i_max_pu, f64::min);
    let hi = marks.iter().map(|m| m.1).fold(last.i_max_pu, f64::max);
    let pad = 0.05 * (hi - lo).max(0.05);
    let fig = Figure {
        title: "P_min^ph2 of the optimum against I_max",
        y_desc: "P_min^ph2 (pu)",
        measured: (
            "optimum read like the trace",
            pts.iter()
                .map(|p| (p.i_max_pu, p_pre - p.dip_seen_pu))
                .collect(),
        ),
        bound: (
            "optimum, raw P_poi",
            pts.iter().map(|p| (p.i_max_pu, p.p_min_ph2_pu)).collect(),
        ),
        levels: r
            .dip_measured_pu
            .map(|d| ("trace's P_pre − dip", p_pre - d, PHASE2))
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
    label: &'static str,
    from_ms: f64,
    to_ms: f64,
    color: RGBColor,
}

/// The geometric-dip window (half a cycle) and the bound's Phase-2 window, in ms.
pub(super) fn windows_ms(r: &CheckReport) -> Vec<Window> {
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
pub(super) fn x_range_ms(r: &CheckReport) -> (f64, f64) {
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

/// [`crate::series::decimate`] to [`COLUMNS`] columns, values clamped to [`Y_CLAMP`].
pub(super) fn decimate(t_s: &[f64], y: &[f64], x: (f64, f64)) -> Vec<(f64, f64)> {
    crate::series::decimate(t_s, y, x, COLUMNS)
        .into_iter()
        .map(|(t, v)| (t, v.clamp(-Y_CLAMP, Y_CLAMP)))
        .collect()
}

/// A chart's frame: caption, axes with their labels (three significant digits), grid.
pub(super) struct Frame<'a> {
    pub(super) title: &'a str,
    pub(super) x_desc: &'a str,
    pub(super) y_desc: &'a str,
    /// Colour of the fine grid lines.
    pub(super) grid: RGBColor,
}

/// The chart type of every plot (f64 axes).
pub(super) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

impl Frame<'_> {
    /// Draws the frame on `area` over `x` × `y` and returns the chart to draw into.
    pub(super) fn chart<'b, DB: DrawingBackend>(
        &self,
        area: &'b DrawingArea<DB, Shift>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> std::result::Result<Chart<'b, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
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
            .light_line_style(self.grid)
            .draw()?;
        Ok(chart)
    }
}

/// One plot: measured solid, bound dashed, horizontal levels, shaded windows.
pub(super) struct Figure<'a> {
    title: &'static str,
    y_desc: &'static str,
    measured: (&'static str, Vec<(f64, f64)>),
    bound: (&'static str, Vec<(f64, f64)>),
    levels: Vec<(&'static str, f64, RGBColor)>,
    /// Vertical markers `(label, x, colour)`.
    marks: Vec<(&'static str, f64, RGBColor)>,
    x_desc: &'static str,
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
        let frame = Frame {
            title: self.title,
            x_desc: self.x_desc,
            y_desc: self.y_desc,
            grid: WHITE,
        };
        let mut chart = frame.chart(root, x, y)?;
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
        for &(label, at, color) in &self.marks {
            chart
                .draw_series(DashedLineSeries::new(
                    [(at, y.0), (at, y.1)],
                    3,
                    3,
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
