//! Evaluation of one criterion on one test: the [`Context`] (measurements and declared test),
//! the metric readings against their thresholds, and the [`CriterionResult`] with its
//! source status. No verdict is drawn here.

use super::*;

// ---------------------------------------------------------------------------------------------
// Evaluation inputs and outputs
// ---------------------------------------------------------------------------------------------

/// Everything a criterion is evaluated against: one trace's measurements and the declared
/// test. The series are the mapped trace (empty slices are allowed: metrics that need them
/// then report that they could not be evaluated).
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// Measurements of the trace (src/measure.rs), made with [`RulePack::measurement_overrides`]
    /// applied to the `MeasureSpec`.
    pub m: &'a Measurements,
    /// Declared jump (deg, signed).
    pub dtheta_deg: f64,
    /// Declared pre-disturbance P (pu); what [`When::p_pre_pu`] tests.
    pub p_pre_pu: f64,
    /// The test reached the declared current limit I_max (see [`RulePack::current_limited`]);
    /// `None` when the trace has no current: criteria keyed on it are then `inconclusive`.
    pub current_limited: Option<bool>,
    /// Nominal frequency of the test (Hz); `cycle = 1/f_nom_hz`.
    pub f_nom_hz: f64,
    /// Declared terminal current limit I_max (pu).
    pub i_max_declared_pu: f64,
    /// OCP bound's Phase-2 dip depth at the declared I_max (pu); `None`: no limiting phase or
    /// not solved.
    pub dip_bound_pu: Option<f64>,
    /// Proposition-1 predicted non-opposing step at the POI (pu, ≥ 0).
    pub geometric_dip_predicted_pu: f64,
    /// Declared SCR of the test network; the envelope metric falls back to `[test_network].scr`.
    pub scr: Option<f64>,
    /// Time of the mapped trace (s).
    pub time_s: &'a [f64],
    /// P_poi (pu).
    pub p_poi_pu: &'a [f64],
    /// |i2| (pu); empty for a power-only trace.
    pub i2_pu: &'a [f64],
    /// |i2| of the ideal (unconstrained) voltage source of the declared plant at the trace's
    /// samples (pu; the pre-jump value before t0), the "calculated current"; may be empty.
    pub ideal_i2_pu: &'a [f64],
    /// The unit's declared parameters (envelope D, H, Xeff; Phase Jump Power).
    pub unit: crate::declaration::UnitSection,
}

/// Result of one criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Met.
    Pass,
    /// Not met, `on_fail = "fail"`.
    Fail,
    /// Not met, `on_fail = "warn"` or `"info"`.
    Warn,
    /// The criterion's `when` does not match the test (or its metric has nothing to compare).
    NotApplicable,
    /// The criterion applies but the submission cannot decide it: the trace ends before the
    /// criterion's window, a declared value it needs is missing, or a series is absent.
    /// Never a pass: a test with an inconclusive criterion is not `compliant`.
    Inconclusive,
}

impl Outcome {
    /// The outcome as printed.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Warn => "warn",
            Outcome::NotApplicable => "not_applicable",
            Outcome::Inconclusive => "inconclusive",
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One criterion evaluated on one test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CriterionResult {
    /// Criterion id.
    pub id: String,
    /// Metric.
    pub metric: Metric,
    /// Outcome.
    pub result: Outcome,
    /// Measured value, in `value_unit`; `None` when there is none (not measured, or the
    /// criterion does not apply).
    pub value: Option<f64>,
    /// Unit of `value` (`pu`, `s`, `ratio` or empty).
    pub value_unit: String,
    /// The threshold as applied, with units, e.g. `≥ 0.5 pu (0.02 pu/deg × 25°)`.
    pub threshold: String,
    /// How the threshold is traced to its source.
    pub status: SourceStatus,
    /// Source id.
    pub source: String,
    /// Source title.
    pub source_title: String,
    /// Locator in the source.
    pub locator: String,
    /// Quote from the source.
    pub quote: String,
    /// How the value was obtained, why it does not apply, and the criterion's own note.
    pub note: String,
    /// The criterion's effective `on_fail` (`info`: never part of a verdict).
    pub severity: OnFail,
    /// The verdict class the pack's `[classification]` maps a miss of this criterion to.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub maps_to: Option<&'static str>,
    /// `inconclusive` because the trace ends before the criterion's window (a longer trace
    /// could decide it).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub trace_too_short: bool,
    /// For an envelope criterion, the band it compared against.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band: Option<EnvelopeBand>,
}

impl CriterionResult {
    /// A miss that counts for the verdict: `fail`, or `warn` that is not `info`.
    pub fn decides(&self) -> bool {
        self.severity != OnFail::Info && matches!(self.result, Outcome::Fail | Outcome::Warn)
    }

    /// Whether a miss of this criterion would decide the class (severity `fail`, or a `warn`
    /// the pack maps to a class): only such a criterion, left undecided, leaves the class
    /// undecided.
    pub fn miss_would_decide(&self) -> bool {
        match self.severity {
            OnFail::Fail => true,
            OnFail::Warn => self.maps_to.is_some(),
            OnFail::Info => false,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Metric evaluation
// ---------------------------------------------------------------------------------------------

/// Whether a metric's reading meets its criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(super) enum Met {
    /// Nothing to compare: not applicable.
    #[default]
    Nothing,
    Yes,
    No,
    /// The submission cannot decide it (see [`Outcome::Inconclusive`]).
    Undecided,
}

impl From<bool> for Met {
    fn from(b: bool) -> Met {
        if b {
            Met::Yes
        } else {
            Met::No
        }
    }
}

/// A metric's reading on one test.
#[derive(Debug, Clone, Default)]
pub(super) struct Eval {
    pub(super) value: Option<f64>,
    pub(super) unit: &'static str,
    pub(super) met: Met,
    /// Threshold text when the metric builds its own (metrics without a `threshold`).
    pub(super) threshold: String,
    pub(super) note: String,
    /// The band an envelope criterion compared against.
    pub(super) band: Option<EnvelopeBand>,
    /// Undecided because the trace ends before the criterion's window.
    pub(super) short: bool,
}

/// The envelope band one criterion used, on its own time axis (s after the jump), so that a
/// reviewer can reproduce it with `gfmcheck envelope` (same parameters, event at 0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeBand {
    /// Semantics (`physical` or `dycov-0d1f7f26`).
    pub compat: Compat,
    /// Time after the jump (s).
    pub time_s: Vec<f64>,
    /// Nominal response (pu).
    pub p_pcc_pu: Vec<f64>,
    /// Lower edge (pu).
    pub p_down_pu: Vec<f64>,
    /// Upper edge (pu).
    pub p_up_pu: Vec<f64>,
    /// Time after the jump (s) of each checked sample outside the band.
    pub outside_t_s: Vec<f64>,
    /// P_poi (pu) of each checked sample outside the band.
    pub outside_p_pu: Vec<f64>,
}

impl Eval {
    pub(super) fn not_applicable(why: String) -> Eval {
        let period = if why.ends_with('.') { "" } else { "." };
        Eval {
            note: format!("{why}{period}"),
            ..Eval::default()
        }
    }

    /// The metric could not be evaluated: `inconclusive`, never a pass.
    pub(super) fn unevaluable(why: impl fmt::Display) -> Eval {
        Eval {
            met: Met::Undecided,
            note: format!("not evaluated: {why}."),
            ..Eval::default()
        }
    }

    /// The trace ends before the window the metric needs: `inconclusive`, marked as such.
    pub(super) fn too_short(why: impl fmt::Display) -> Eval {
        Eval {
            short: true,
            ..Eval::unevaluable(why)
        }
    }

    /// A miss that a longer trace could turn into a pass: `inconclusive` when the trace ends
    /// before `needed_s` after the jump (the criterion's window), otherwise unchanged.
    pub(super) fn within_trace(mut self, ctx: &Context, needed_s: Option<f64>) -> Eval {
        let end = ctx.time_s.last().map(|t| t - ctx.m.t0_s);
        if let (Met::No, Some(need), Some(end)) = (self.met, needed_s, end) {
            if end < need * (1.0 - GUARD) {
                self.met = Met::Undecided;
                self.short = true;
                self.note = format!(
                    "{} Inconclusive: the trace ends {} s after the jump, before the criterion's window ({} s).",
                    self.note.trim_end(),
                    num(end),
                    num(need)
                )
                .trim_start()
                .to_string();
            }
        }
        self
    }

    pub(super) fn compared(
        value: Option<f64>,
        unit: &'static str,
        bounds: Option<&Bounds>,
        note: String,
    ) -> Eval {
        let met = match (value, bounds) {
            (Some(v), Some(b)) => b.contains(v),
            _ => false,
        };
        Eval {
            value,
            unit,
            met: met.into(),
            threshold: String::new(),
            note,
            band: None,
            short: false,
        }
    }
}

/// A threshold resolved for one test: base-unit bounds and their text.
#[derive(Debug, Clone)]
pub(super) struct Bounds {
    pub(super) min: Option<(f64, String)>,
    pub(super) max: Option<(f64, String)>,
}

impl Bounds {
    pub(super) fn resolve(t: &Threshold, ctx: &Context) -> Bounds {
        Bounds {
            min: t.min.map(|q| resolve_quantity(&q, ctx)),
            max: t.max.map(|q| resolve_quantity(&q, ctx)),
        }
    }

    pub(super) fn contains(&self, v: f64) -> bool {
        Range {
            min: self.min.as_ref().map(|m| m.0),
            max: self.max.as_ref().map(|m| m.0),
        }
        .contains(v)
    }

    pub(super) fn text(&self) -> String {
        let parts: Vec<String> = [("≥", &self.min), ("≤", &self.max)]
            .into_iter()
            .filter_map(|(op, b)| b.as_ref().map(|(_, t)| format!("{op} {t}")))
            .collect();
        parts.join(" and ")
    }
}

/// A quantity in its base unit (pu, s, ratio, deg) and its human text.
pub(super) fn resolve_quantity(q: &Quantity, ctx: &Context) -> (f64, String) {
    let v = q.value;
    match q.unit {
        Unit::Pu => (v, format!("{} pu", num(v))),
        Unit::PuPerDeg => {
            let abs = ctx.dtheta_deg.abs();
            (
                v * abs,
                format!("{} pu ({} pu/deg × {}°)", num(v * abs), num(v), num(abs)),
            )
        }
        Unit::Deg => (v, format!("{}°", num(v))),
        Unit::S => (v, format!("{} s", num(v))),
        Unit::Ms => (v * 1e-3, format!("{} s ({} ms)", num(v * 1e-3), num(v))),
        Unit::Cycle => {
            let s = v / ctx.f_nom_hz;
            let plural = if v == 1.0 { "cycle" } else { "cycles" };
            (
                s,
                format!(
                    "{} s ({} {plural} at {} Hz)",
                    num(s),
                    num(v),
                    num(ctx.f_nom_hz)
                ),
            )
        }
        Unit::Ratio => (v, num(v)),
    }
}

pub(super) fn evaluate_metric(k: &Compiled, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let needs_current = matches!(
        k,
        Compiled::Trip(_)
            | Compiled::Cessation(_)
            | Compiled::Limit(_)
            | Compiled::CurrentResponse(_)
            | Compiled::LimitDuration(_)
    );
    let (Some(i2_max), Some(min_i2)) = (ctx.m.i2_max_pu, ctx.m.min_i2_pu) else {
        if needs_current {
            return Eval::not_applicable(
                "Power-only trace: this criterion needs the current, which the submission does \
                 not contain (not checked)"
                    .into(),
            );
        }
        return evaluate_power(k, b, ctx, None);
    };
    evaluate_power(k, b, ctx, Some((i2_max, min_i2)))
}

/// The metrics, with the current's extremes `(max, min)` when the trace has a current.
fn evaluate_power(k: &Compiled, b: Option<&Bounds>, ctx: &Context, i2: Option<(f64, f64)>) -> Eval {
    let (i2_max, min_i2) = i2.unwrap_or((f64::NAN, f64::NAN));
    match k {
        Compiled::Direction(p) => eval_direction(p, ctx),
        Compiled::Peak(p) => eval_peak(p, b, ctx),
        Compiled::Rise(p) => eval_rise(p, b, ctx),
        Compiled::Sustain(p) => eval_sustain(p, b, ctx),
        Compiled::Settle => eval_settle(b, ctx),
        Compiled::Damping => eval_damping(b, ctx),
        Compiled::Trip(p) => eval_trip(p, ctx),
        Compiled::Cessation(p) => eval_cessation(p, ctx, min_i2),
        Compiled::Limit(p) => eval_limit(p, ctx, i2_max),
        Compiled::Envelope(cfg) => eval_envelope(cfg, ctx),
        Compiled::Consistency(p) => eval_consistency(p, ctx, i2.map(|x| x.0)),
        Compiled::DipRatio(p) => eval_dip_ratio(p, b, ctx),
        Compiled::Settled(p) => ripple::eval_settled(p, b, ctx),
        Compiled::Distortion(p) => ripple::eval_distortion(p, b, ctx),
        Compiled::PhaseJumpPower(p) => ripple::eval_phase_jump_power(p, b, ctx),
        Compiled::SampleInterval => ripple::eval_sample_interval(b, ctx),
        Compiled::CurrentResponse(p) => ripple::eval_current_response(p, b, ctx),
        Compiled::LimitDuration(p) => ripple::eval_limit_duration(p, b, ctx),
    }
}

/// Exemption after t0 (s): the parameter, or half a cycle (the src/measure.rs default).
pub(super) fn exempt_s(q: Option<Quantity>, ctx: &Context) -> f64 {
    q.and_then(|q| q.seconds(ctx.f_nom_hz))
        .unwrap_or(0.5 / ctx.f_nom_hz)
}

/// `opposing_direction`: after the exemption P moves against the jump
/// (`initial_change_pu > 0` and `peak_opposing_change_pu > 0`); with
/// `excursion_tolerance_rel` the exempt non-opposing excursion must also stay within
/// `(1 + rel)·` the Proposition-1 prediction (+ 1e-3 pu); `rel = −1` allows none at all.
pub(super) fn eval_direction(p: &DirectionParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let ex_ms = exempt_s(p.exempt_initial, ctx) * 1e3;
    let opposes = m.initial_change_pu > 0.0 && m.peak_opposing_change_pu > 0.0;
    let limit = p
        .excursion_tolerance_rel
        .map(|r| (1.0 + r) * ctx.geometric_dip_predicted_pu + 1e-3);
    let excursion_ok = limit.is_none_or(|l| m.initial_excursion_pu <= l);
    let mut threshold = format!(
        "initial change > 0 pu (opposing, after the exempt first {} ms)",
        num(ex_ms)
    );
    if let Some(l) = limit {
        threshold.push_str(&format!("; exempt excursion ≤ {} pu", num(l)));
    }
    Eval {
        value: Some(m.initial_change_pu),
        unit: "pu",
        met: (opposes && excursion_ok).into(),
        threshold,
        note: format!(
            "Non-opposing excursion in the exempt window {} pu (Proposition 1 predicts {} pu); peak opposing change {} pu.",
            num(m.initial_excursion_pu),
            num(ctx.geometric_dip_predicted_pu),
            num(m.peak_opposing_change_pu)
        ),
        band: None,
        short: false,
    }
}

/// `peak_opposing_change`: `m.peak_opposing_change_pu` against the threshold; a miss on a
/// trace that ends inside the peak window is `inconclusive`.
pub(super) fn eval_peak(p: &PeakParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let window = p
        .window
        .and_then(|q| q.seconds(ctx.f_nom_hz))
        .unwrap_or(crate::measure::DEFAULT_PEAK_WINDOW_S);
    let note = format!("Peak at t0 + {} s.", num(m.t_peak_s));
    Eval::compared(Some(m.peak_opposing_change_pu), "pu", b, note).within_trace(ctx, Some(window))
}

/// The longest time after t0 a time threshold reaches (s): a miss of a `≤ max` or `≥ min`
/// time criterion on a trace shorter than this may be a pass on a longer one.
fn time_window(b: Option<&Bounds>) -> Option<f64> {
    let b = b?;
    [b.min.as_ref(), b.max.as_ref()]
        .into_iter()
        .flatten()
        .map(|x| x.0)
        .reduce(f64::max)
}

/// `rise_time`: `m.rise_time_s`, or, for another fraction or `global_peak`, the same
/// definition recomputed on the series.
pub(super) fn eval_rise(p: &RiseParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let fraction = p.fraction.unwrap_or(0.9);
    let reference = p.reference.unwrap_or_default();
    let (reference_pu, ref_name) = match reference {
        RiseReference::FirstPeak => (m.initial_change_pu, "initial change (first peak)"),
        RiseReference::GlobalPeak => (m.peak_opposing_change_pu, "peak"),
    };
    let standard = (fraction - 0.9).abs() < 1e-12 && reference == RiseReference::FirstPeak;
    let rise = if standard {
        m.rise_time_s
    } else {
        match series(ctx) {
            Some((t, pw, _)) => rise_on_series(
                t,
                pw,
                ctx,
                exempt_s(p.exempt_initial, ctx),
                fraction * reference_pu,
            ),
            None => {
                return Eval::unevaluable("a non-default fraction/reference needs the time series")
            }
        }
    };
    let note = match rise {
        Some(_) => format!(
            "{} % of the {ref_name} {} pu.",
            num(fraction * 100.0),
            num(reference_pu)
        ),
        None => format!(
            "Never reached {} % of the {ref_name} {} pu.",
            num(fraction * 100.0),
            num(reference_pu)
        ),
    };
    Eval::compared(rise, "s", b, note).within_trace(ctx, time_window(b))
}

/// First `t ≥ t0 + exempt` with `d(t) ≥ level` (src/measure.rs `rise_time_s` with another level).
pub(super) fn rise_on_series(
    t: &[f64],
    p: &[f64],
    ctx: &Context,
    exempt: f64,
    level: f64,
) -> Option<f64> {
    let m = ctx.m;
    let dir = if ctx.dtheta_deg < 0.0 { 1.0 } else { -1.0 };
    let k_ex = idx_at(t, m.t0_s + exempt).min(t.len() - 1);
    (k_ex..t.len())
        .find(|&k| level > 0.0 && dir * (p[k] - m.p_pre_pu) >= level)
        .map(|k| t[k] - m.t0_s)
}

/// `sustained_displacement`: `m.displaced_s` (from the rise) or `rise_time_s + displaced_s`
/// (from the jump).
pub(super) fn eval_sustain(p: &SustainParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let from = p.from.unwrap_or_default();
    let value = match from {
        DisplacedFrom::Rise => m.displaced_s,
        DisplacedFrom::Jump => m.rise_time_s.zip(m.displaced_s).map(|(r, d)| r + d),
    };
    let note = match (value, from) {
        (None, _) => {
            "The response never rose to 90 % of its initial change, so it was never displaced."
                .to_string()
        }
        (Some(_), DisplacedFrom::Rise) => "Counted from the rise time.".to_string(),
        (Some(_), DisplacedFrom::Jump) => {
            "Counted from the jump (rise time + displaced time).".to_string()
        }
    };
    // Displaced up to the end of the trace: a longer trace may show the required time.
    let rise = m.rise_time_s.unwrap_or(0.0);
    let needed = time_window(b).map(|w| match from {
        DisplacedFrom::Rise => rise + w,
        DisplacedFrom::Jump => w,
    });
    let end = ctx.time_s.last().map(|t| t - m.t0_s);
    let held_to_end = value.zip(end).is_some_and(|(v, e)| match from {
        DisplacedFrom::Rise => rise + v >= e - 1e-9,
        DisplacedFrom::Jump => v >= e - 1e-9,
    });
    let e = Eval::compared(value, "s", b, note);
    if held_to_end {
        e.within_trace(ctx, needed)
    } else {
        e
    }
}

/// `settles_to_pre`: `m.settling_time_s`; `None` (still outside at the end) is not met.
pub(super) fn eval_settle(b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    let note = match m.settling_time_s {
        Some(_) => String::new(),
        None => "P is still outside the settling band at the end of the trace.".to_string(),
    };
    let e = Eval::compared(m.settling_time_s, "s", b, note);
    if m.settling_time_s.is_none() {
        e.within_trace(ctx, time_window(b))
    } else {
        e
    }
}

/// `damping_ratio`: `m.damping_ratio`; `None` (fewer than two extrema) is met: no oscillation.
/// A decaying estimate that misses the threshold while resting on one amplitude ratio (two
/// half-waves) of a trace that ends before P has settled, though near P_pre (`returns`), is
/// undecided, not failed: the first half-wave of a current-limited response is shaped by the
/// limiter, and the half-waves a longer trace shows can move the mean of the log decrements
/// either way. A trace that rings on with a third half-wave, or does not return, is judged
/// as it is; the undecided result is not `short`, so a trace that never settles is still a
/// control deficiency on that count (`crate::verdict`).
pub(super) fn eval_damping(b: Option<&Bounds>, ctx: &Context) -> Eval {
    let m = ctx.m;
    match m.damping_ratio {
        Some(z) => {
            let mut e = Eval::compared(Some(z), "ratio", b, String::new());
            let provisional = m.damping_half_waves < 3 && m.settling_time_s.is_none() && m.returns;
            if e.met == Met::No && z > 0.0 && provisional {
                // Not `short`: a trace that does not settle is still judged on that.
                e.met = Met::Undecided;
                e.note = format!(
                    "Inconclusive: ζ = {} rests on one amplitude ratio (two half-waves) and P is still outside the settling band when the trace ends {} s after the jump; a trace that runs until P settles decides it.",
                    num(z),
                    num(ctx.time_s.last().map_or(0.0, |t| t - m.t0_s))
                );
            }
            e
        }
        None => Eval {
            unit: "ratio",
            met: Met::Yes,
            note: "Fewer than two half-waves after the peak: no oscillation to damp.".into(),
            ..Eval::default()
        },
    }
}

/// `no_trip`: not (|i2| < `i_min_pu` over the last `tail` while the pre-disturbance |i2| was
/// ≥ `i_min_pu`), and, with `require_return` (default), `m.returns`. P not yet back on a trace
/// that ends before `return_within` after the jump (default 0.5 s) decides nothing: the
/// current shows no trip, and a longer trace could show the return.
pub(super) fn eval_trip(p: &TripParams, ctx: &Context) -> Eval {
    let m = ctx.m;
    let i_min = p.i_min_pu.unwrap_or(0.05);
    let tail = p.tail.and_then(|q| q.seconds(ctx.f_nom_hz)).unwrap_or(0.1);
    let require_return = p.require_return.unwrap_or(true);
    let return_within = p
        .return_within
        .and_then(|q| q.seconds(ctx.f_nom_hz))
        .unwrap_or(0.5);
    let return_ok = !require_return || m.returns;
    let mut threshold = format!("|i2| ≥ {} pu over the last {} s", num(i_min), num(tail));
    if require_return {
        threshold.push_str(" and P back near P_pre");
    }
    let Some((t, _, i2)) = series(ctx) else {
        return Eval::unevaluable("no_trip needs the |i2| series");
    };
    let n = t.len();
    let t_end = t[n - 1];
    let k_tail = idx_at(t, (t_end - tail).max(m.t0_s)).min(n - 1);
    let final_i = i2[k_tail..].iter().copied().fold(0.0, f64::max);
    let pre: Vec<f64> = (idx_at(t, m.t0_s - tail)..idx_at(t, m.t0_s))
        .map(|k| i2[k])
        .collect();
    let pre_i = if pre.is_empty() {
        f64::INFINITY
    } else {
        pre.iter().sum::<f64>() / pre.len() as f64
    };
    let tripped = final_i < i_min && pre_i >= i_min;
    let eval = Eval {
        value: Some(final_i),
        unit: "pu",
        met: (!tripped && return_ok).into(),
        threshold,
        note: format!(
            "Largest |i2| over the last {} s: {} pu (pre-disturbance {} pu); P returns: {}.",
            num(tail),
            num(final_i),
            if pre.is_empty() {
                "unknown".to_string()
            } else {
                num(pre_i)
            },
            m.returns
        ),
        band: None,
        short: false,
    };
    if tripped {
        eval
    } else {
        eval.within_trace(ctx, Some(return_within))
    }
}

/// `no_momentary_cessation`: |i2| below `i_min_pu` for less than half a cycle (`m.min_i2_pu ≥
/// i_min_pu` without the series), or `!m.momentary_cessation` without `i_min_pu`; with
/// `exempt_initial`, over `t ≥ t0 + exempt` of the series.
pub(super) fn eval_cessation(p: &CessationParams, ctx: &Context, min_i2_pu: f64) -> Eval {
    let m = ctx.m;
    let (min_i2, where_) = match p.exempt_initial.and_then(|q| q.seconds(ctx.f_nom_hz)) {
        None => (min_i2_pu, "after the jump".to_string()),
        Some(ex) => match series(ctx) {
            Some((t, _, i2)) => {
                let k = idx_at(t, m.t0_s + ex).min(t.len() - 1);
                (
                    i2[k..].iter().copied().fold(f64::INFINITY, f64::min),
                    format!("from t0 + {} s", num(ex)),
                )
            }
            None => return Eval::unevaluable("an exempt_initial needs the |i2| series"),
        },
    };
    let from_s = m.t0_s
        + p.exempt_initial
            .and_then(|q| q.seconds(ctx.f_nom_hz))
            .unwrap_or(0.0);
    let half_cycle = 0.5 / ctx.f_nom_hz;
    let (met, threshold) = match p.i_min_pu {
        // Below it for less than half a cycle is the current passing near zero where the
        // power reverses, not a cessation (`MeasureSpec::cessation_min_s`).
        Some(x) => (
            match series(ctx) {
                Some((t, _, i2)) => crate::series::longest_below(t, i2, idx_at(t, from_s), x)
                    .is_none_or(|d| d < half_cycle),
                None => min_i2 >= x,
            },
            format!(
                "|i2| ≥ {} pu {where_} (below it for less than half a cycle)",
                num(x)
            ),
        ),
        None => (
            m.momentary_cessation != Some(true),
            "min |i2| ≥ the measurement's cessation threshold".to_string(),
        ),
    };
    Eval {
        value: Some(min_i2),
        unit: "pu",
        met: met.into(),
        threshold,
        note: String::new(),
        band: None,
        short: false,
    }
}

/// `current_within_declared_limit`: `m.i2_max_pu ≤ I_max + tolerance_pu`, and with
/// `require_not_engaged` the test is not current-limited.
pub(super) fn eval_limit(p: &LimitParams, ctx: &Context, i2_max_pu: f64) -> Eval {
    let i_max = ctx.i_max_declared_pu;
    if !(i_max.is_finite() && i_max > 0.0) {
        return Eval::unevaluable(format!(
            "the declared I_max {} pu is not a positive number",
            num(i_max)
        ));
    }
    let tol = p.tolerance_pu.unwrap_or(0.0);
    let require = p.require_not_engaged.unwrap_or(false);
    let within = i2_max_pu <= (i_max + tol) * (1.0 + GUARD);
    let engaged = require && ctx.current_limited == Some(true);
    let mut threshold = format!(
        "|i2|max ≤ {} pu (declared I_max {} pu + {} pu)",
        num(i_max + tol),
        num(i_max),
        num(tol)
    );
    if require {
        threshold.push_str(" and no current limiting");
    }
    let note = if engaged {
        "The test reached the current limit."
    } else {
        ""
    };
    Eval {
        value: Some(i2_max_pu),
        unit: "pu",
        met: (within && !engaged).into(),
        threshold,
        note: note.into(),
        band: None,
        short: false,
    }
}

/// `ocp_bound_consistency`: the data must not beat the physical bound: measured Phase-2 dip
/// ≥ bound dip − `tolerance_pu` (value: bound − measured, pu) and `m.i2_max_pu` ≤ declared
/// I_max + `i_tolerance_pu`.
pub(super) fn eval_consistency(p: &ConsistencyParams, ctx: &Context, i2_max: Option<f64>) -> Eval {
    let m = ctx.m;
    let tol = p.tolerance_pu.unwrap_or(0.01);
    let itol = p.i_tolerance_pu.unwrap_or(0.01);
    let i_max = ctx.i_max_declared_pu;
    let i_known = i_max.is_finite() && i_max > 0.0 && i2_max.is_some();
    let i_ok = !i_known || i2_max.is_some_and(|x| x <= (i_max + itol) * (1.0 + GUARD));
    let shortfall = ctx.dip_bound_pu.map(|b| b - m.dip_window_pu);
    let dip_ok = shortfall.is_none_or(|s| s <= tol * (1.0 + GUARD));
    let dip_text = match ctx.dip_bound_pu {
        Some(b) => format!("measured dip ≥ bound {} pu − {} pu", num(b), num(tol)),
        None => "no Phase-2 bound (no limiting phase or not solved): dip not compared".into(),
    };
    let i_text = if i_known {
        format!(
            "|i2|max ≤ {} pu (I_max {} + {} pu)",
            num(i_max + itol),
            num(i_max),
            num(itol)
        )
    } else if i2_max.is_none() {
        "power-only trace: current not compared".into()
    } else {
        "I_max not declared: current not compared".into()
    };
    Eval {
        value: shortfall,
        unit: "pu",
        met: (dip_ok && i_ok).into(),
        threshold: format!("{dip_text}; {i_text}"),
        note: format!(
            "Value = bound dip − measured dip. Measured dip {} pu, |i2|max {}.",
            num(m.dip_window_pu),
            i2_max.map_or("not measured".into(), |x| format!("{} pu", num(x)))
        ),
        band: None,
        short: false,
    }
}

/// `dip_vs_ocp_bound`: `m.dip_window_pu / max(bound, floor_pu)`; not applicable without a bound.
pub(super) fn eval_dip_ratio(p: &DipRatioParams, b: Option<&Bounds>, ctx: &Context) -> Eval {
    let Some(bound) = ctx.dip_bound_pu else {
        return Eval::not_applicable(
            "No Phase-2 OCP bound at the declared I_max (no limiting phase or not solved).".into(),
        );
    };
    let floor = p.floor_pu.unwrap_or(0.005);
    let ratio = ctx.m.dip_window_pu / bound.max(floor);
    let note = format!(
        "Measured dip {} pu / bound dip {} pu (floor {} pu).",
        num(ctx.m.dip_window_pu),
        num(bound),
        num(floor)
    );
    Eval::compared(Some(ratio), "ratio", b, note)
}

/// `envelope`: P_poi inside the DyCoV envelope (src/envelope.rs) computed with the event at
/// the jump (t0 → 0), P0 = measured P_pre, Δθ and SCR of the test; checked from
/// `emt_delay + start_offset` after the jump to `horizon` (or the trace's end).
pub(super) fn eval_envelope(cfg: &EnvelopeCfg, ctx: &Context) -> Eval {
    let Some((t, p)) = power_series(ctx) else {
        return Eval::unevaluable("the envelope needs the P_poi series");
    };
    let f = ctx.f_nom_hz;
    let r = &cfg.raw;
    let secs = |q: Option<Quantity>, default: f64| q.and_then(|q| q.seconds(f)).unwrap_or(default);
    let emt = secs(r.emt_delay, cfg.emt_default_s);
    let start = emt + secs(r.start_offset, 0.0);
    let tol = r.tol_pu.unwrap_or(0.0);
    let Some(params) = envelope_params(cfg, ctx, emt) else {
        return Eval::unevaluable(
            "the envelope is the unit's own: declare its D, H and Xeff ([unit] d, h, xeff_pu in \
             the conditions file, or --unit-d --unit-h --unit-xeff)",
        );
    };
    // On the jump clock the trace is shifted so that its jump is at 0; on the trace clock the
    // event is at the jump instant (needs a trace clock that starts at or before 0).
    let te = match r.clock.unwrap_or_default() {
        EnvelopeClock::Jump => 0.0,
        EnvelopeClock::Trace if ctx.m.t0_s >= 0.0 => ctx.m.t0_s,
        EnvelopeClock::Trace => {
            return Eval::unevaluable(
                "clock = \"trace\" needs the jump at t ≥ 0 s on the trace's clock",
            )
        }
    };
    let params = EnvelopeParams {
        event_time_s: te,
        ..params
    };
    let shifted: Vec<f64> = t.iter().map(|x| x - ctx.m.t0_s + te).collect();
    let t_last = shifted[shifted.len() - 1];
    // Checked to the horizon or the trace's end, whichever comes first; a trace shorter
    // than the span the pack requires (`min_span`, else the horizon) is inconclusive.
    let horizon = r.horizon.and_then(|q| q.seconds(f)).map(|h| h + te);
    let t_end = horizon.map_or(t_last, |h| h.min(t_last));
    let required = r
        .min_span
        .and_then(|q| q.seconds(f))
        .map(|h| h + te)
        .or(horizon);
    let short = required.filter(|h| t_last < h * (1.0 - GUARD) - GUARD);
    let start = start + te;
    let compat = r.compat.unwrap_or_default();
    let env = match envelope::compute(&params, t_end, secs(r.dt, 1e-3), compat) {
        Ok(env) => env,
        Err(e) => return Eval::unevaluable(format!("envelope: {e}")),
    };
    let chk = match envelope::check(&env, &shifted, p, start, tol) {
        Ok(c) => c,
        Err(e) => return Eval::unevaluable(format!("envelope check: {e}")),
    };
    let first = chk
        .first_violation_s
        .map_or("none".to_string(), |v| format!("t0 + {} s", num(v - te)));
    // A pass up to the end of a trace shorter than the horizon shows nothing about the rest.
    // DyCoV's own band on the trace's clock moves with where that clock starts (its curves are
    // evaluated at absolute time): a miss of it with the jump away from t = 0 may be the
    // clock's, not the response's, so it decides nothing against the unit.
    let clock_dependent = te > 1e-9 && compat != Compat::Physical;
    let met = match (short, chk.pass) {
        (Some(_), true) => Met::Undecided,
        (_, false) if clock_dependent => Met::Undecided,
        _ => chk.pass.into(),
    };
    let short_note = match short.filter(|_| chk.pass) {
        Some(h) => format!(
            "Inconclusive: the trace ends {} s after the jump, before the span the pack requires ({} s). ",
            num(t_last - te),
            num(h - te)
        ),
        None if met == Met::Undecided => format!(
            "Inconclusive: outside DyCoV's band, but this band ({compat}, on the trace's clock) is the te = 0 response shown from te = {} s on, which moves with where the trace's clock starts; shift the trace so that the jump is at t = 0 s for DyCoV's production band. ",
            num(te)
        ),
        None => String::new(),
    };
    Eval {
        value: Some(chk.worst_excursion_pu),
        unit: "pu",
        met,
        short: short.is_some() && chk.pass,
        threshold: format!(
            "every sample inside [P_down − {0} pu, P_up + {0} pu] from t0 + {1} s to t0 + {2} s ({3}){4}",
            num(tol),
            num(start - te),
            num(t_end - te),
            compat,
            required.map_or(String::new(), |q| format!("; the trace must cover t0 + {} s", num(q - te)))
        ),
        note: format!(
            "{short_note}Value = worst excursion outside the band. {} of {} samples outside; first violation {first}. p_peak {} pu, eps {} ({:?}).",
            chk.violations,
            chk.samples_checked,
            num(env.summary.p_peak_pu),
            num(env.summary.epsilon),
            env.summary.regime
        ),
        band: Some(EnvelopeBand {
            compat,
            time_s: env.time_s.iter().map(|x| x - te).collect(),
            p_pcc_pu: env.p_pcc_pu,
            p_down_pu: env.p_down_pu,
            p_up_pu: env.p_up_pu,
            outside_t_s: chk.outside.iter().map(|&k| shifted[k] - te).collect(),
            outside_p_pu: chk.outside.iter().map(|&k| p[k]).collect(),
        }),
    }
}

/// The envelope parameters for this test (event at 0): the unit's declared D, H, Xeff over
/// the pack's; `None` when neither gives all three.
pub(super) fn envelope_params(
    cfg: &EnvelopeCfg,
    ctx: &Context,
    emt_delay_s: f64,
) -> Option<EnvelopeParams> {
    let r = &cfg.raw;
    let unit = ctx.unit;
    Some(EnvelopeParams {
        d: unit.d.or(r.d)?,
        h_s: unit.h_s.or(r.h_s)?,
        xeff_pu: unit.xeff_pu.or(r.xeff_pu)?,
        scr: ctx.scr.unwrap_or(cfg.scr_default),
        dtheta_rad: ctx.dtheta_deg.to_radians(),
        p0_pu: ctx.m.p_pre_pu,
        ratio_min: r.ratio_min.unwrap_or(0.9),
        ratio_max: r.ratio_max.unwrap_or(1.1),
        margin_high: r.margin_high.unwrap_or(0.5),
        margin_low: r.margin_low.unwrap_or(0.5),
        tunnel_pn_pu: r.tunnel_pn_pu.unwrap_or(0.02),
        tunnel_variation: r.tunnel_variation.unwrap_or(0.05),
        p_min_pu: r.p_min_pu.unwrap_or(-1.0),
        p_max_pu: r.p_max_pu.unwrap_or(1.0),
        event_time_s: 0.0,
        emt_delay_s,
        wb_rad_s: r.wb_rad_s.unwrap_or(envelope::DYCOV_WB_RAD_S),
        u0_pu: r.u0_pu.unwrap_or(envelope::DEFAULT_U0_PU),
        ugr_pu: r.ugr_pu.unwrap_or(envelope::DEFAULT_UGR_PU),
    })
}

// ---------------------------------------------------------------------------------------------
// Series helpers
// ---------------------------------------------------------------------------------------------

/// The context's series when present and of equal lengths (the current too).
pub(super) fn series<'a>(ctx: &Context<'a>) -> Option<(&'a [f64], &'a [f64], &'a [f64])> {
    let (t, p) = power_series(ctx)?;
    (ctx.i2_pu.len() == t.len()).then_some((t, p, ctx.i2_pu))
}

/// The time and P_poi series when present and of equal lengths (power-only traces too).
pub(super) fn power_series<'a>(ctx: &Context<'a>) -> Option<(&'a [f64], &'a [f64])> {
    let n = ctx.time_s.len();
    (n > 0 && ctx.p_poi_pu.len() == n).then_some((ctx.time_s, ctx.p_poi_pu))
}
