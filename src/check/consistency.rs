//! Declaration-vs-trace cross-checks, made before any physics is held against the test: a
//! mis-declared test must come out `data_inconsistent` (naming the check) or `inconclusive`,
//! never as a finding against the control. Each check is named and numeric: what was
//! declared (or predicted from the declaration), what the trace shows, the tolerance (pack
//! `[consistency]`), and the outcome. Definitions and formulas: `docs/verdicts.md`.

use super::*;
use crate::rules::ConsistencyTolerances;
use std::fmt;

/// The cross-checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossCheck {
    /// Declared P_poi(0−) vs the pre-jump mean of P_poi.
    PPre,
    /// Declared Q_poi(0−) vs the pre-jump mean of Q_poi (when mapped).
    QPre,
    /// Declared |v_poi(0−)| vs the pre-jump mean of |v_poi| (when mapped).
    VPoi,
    /// Declared grid impedance vs the one the POI phase voltages and currents show.
    GridImpedance,
    /// Declared jump instant vs the one the trace shows.
    JumpTime,
    /// Declared Δθ vs the settled shift of the POI voltage's angle (phase voltages mapped).
    JumpAngle,
    /// Sign and size of the initial (Proposition-1) excursion vs the declared Δθ's.
    InitialExcursion,
    /// Sign of the initial change of |i2| vs the declared Δθ's (the POI power's first dip has
    /// the same sign for ±Δθ; the current's change does not).
    InitialCurrent,
    /// |i2| above the declared I_max.
    IMaxExceeded,
    /// |i2| held flat clearly below the declared I_max while P dips: the limiter acts below it.
    IMaxPlateau,
    /// The trace resolves the geometric-dip window.
    Sampling,
    /// No gap in the samples between the jump and the Phase-2 window's end.
    SampleGap,
    /// The trace covers the Phase-2 window and the pack's longest criterion window.
    Duration,
}

impl CrossCheck {
    /// The snake_case name, as in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::PPre => "p_pre",
            Self::QPre => "q_pre",
            Self::VPoi => "v_poi",
            Self::GridImpedance => "grid_impedance",
            Self::JumpTime => "jump_time",
            Self::JumpAngle => "jump_angle",
            Self::InitialExcursion => "initial_excursion",
            Self::InitialCurrent => "initial_current",
            Self::IMaxExceeded => "i_max_exceeded",
            Self::IMaxPlateau => "i_max_plateau",
            Self::Sampling => "sampling",
            Self::SampleGap => "sample_gap",
            Self::Duration => "duration",
        }
    }

    /// What a failure makes of the test: the data contradict the declaration, or the trace
    /// cannot support a verdict.
    pub fn consequence(self) -> Class {
        match self {
            Self::Sampling | Self::SampleGap | Self::Duration => Class::Inconclusive,
            _ => Class::DataInconsistent,
        }
    }
}

impl CrossCheck {
    /// A failure leaves no class but `inconclusive`: the trace is too short, or has a gap
    /// where the test is decided. (A trace too coarse for the geometric dip, `sampling`,
    /// only stops the analyses that need it.)
    pub fn stops_the_verdict(self) -> bool {
        matches!(self, Self::Duration | Self::SampleGap)
    }
}

impl fmt::Display for CrossCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Outcome of one cross-check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossOutcome {
    /// Declaration and trace agree within the tolerance.
    Pass,
    /// They do not.
    Fail,
    /// Not possible on this trace (the quantity is not mapped, or the sampling is too coarse).
    NotEvaluated,
}

impl CrossOutcome {
    /// The snake_case name, as in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Pass => "pass",
            Self::Fail => "fail",
            Self::NotEvaluated => "not_evaluated",
        }
    }
}

/// One cross-check (JSON `consistency[]`).
#[derive(Debug, Clone, Serialize)]
pub struct Consistency {
    /// Which check.
    pub check: CrossCheck,
    /// Declared (or predicted from the declaration) value, in `unit`.
    pub declared: Option<f64>,
    /// What the trace shows, in `unit`.
    pub measured: Option<f64>,
    /// Tolerance, in `unit`.
    pub tolerance: Option<f64>,
    /// Unit of the three numbers (`pu`, `s`, `samples`).
    pub unit: &'static str,
    /// Outcome.
    pub outcome: CrossOutcome,
    /// The sentence a reviewer reads.
    pub note: String,
    /// A failure the trace cannot decide between two declarations that would explain it
    /// (`initial_excursion`: a wrong |Δθ|, or an undeclared source reactance, when the jump
    /// angle cannot be read): no contradiction is shown, so the test is `inconclusive`.
    #[serde(skip)]
    pub(crate) undecided: bool,
}

impl Consistency {
    /// What its failure makes of the test ([`CrossCheck::consequence`], or `inconclusive`
    /// when the failure is undecided).
    pub fn consequence(&self) -> Class {
        if self.undecided {
            Class::Inconclusive
        } else {
            self.check.consequence()
        }
    }

    /// Whether its failure leaves no class but `inconclusive`.
    pub fn stops_the_verdict(&self) -> bool {
        self.undecided || self.check.stops_the_verdict()
    }

    fn new(check: CrossCheck, unit: &'static str) -> Self {
        Self {
            check,
            declared: None,
            measured: None,
            tolerance: None,
            unit,
            outcome: CrossOutcome::NotEvaluated,
            note: String::new(),
            undecided: false,
        }
    }

    /// `|declared − measured| ≤ tolerance`.
    fn compare(mut self, declared: f64, measured: f64, tolerance: f64, what: &str) -> Self {
        self.declared = Some(declared);
        self.measured = Some(measured);
        self.tolerance = Some(tolerance);
        let ok = (declared - measured).abs() <= tolerance && measured.is_finite();
        self.outcome = if ok {
            CrossOutcome::Pass
        } else {
            CrossOutcome::Fail
        };
        self.note = format!(
            "{what}: declared {}, trace {} (tolerance {} {})",
            short(declared),
            short(measured),
            short(tolerance),
            self.unit
        );
        self
    }

    /// `have ≥ need`, with the sentence `note`.
    fn at_least(mut self, need: f64, have: f64, note: String) -> Self {
        self.declared = Some(need);
        self.measured = Some(have);
        self.tolerance = Some(0.0);
        self.outcome = if have >= need {
            CrossOutcome::Pass
        } else {
            CrossOutcome::Fail
        };
        self.note = note;
        self
    }

    fn not_evaluated(mut self, why: impl Into<String>) -> Self {
        self.note = why.into();
        self
    }

    fn failed(mut self, why: impl Into<String>) -> Self {
        self.outcome = CrossOutcome::Fail;
        self.note = why.into();
        self
    }
}

/// What the cross-checks look at.
pub(super) struct Inputs<'a> {
    pub(super) plant: &'a Plant,
    pub(super) measured: &'a Measured,
    pub(super) t0_s: f64,
    pub(super) i_max_pu: f64,
    pub(super) tol: ConsistencyTolerances,
    /// The measurements, when they could be made.
    pub(super) m: Option<&'a Measurements>,
    /// End of the predicted geometric dip after t0 (s): the window the sampling must resolve.
    pub(super) geo_end_s: f64,
    /// Predicted (signed) frozen-voltage deviation after the filter at the trace's samples in
    /// Phase 1 (until the frozen current reaches I_th, at most 1 ms): `(t − t0, P_pred −
    /// P_pre)`. Every voltage-source controller follows it until it limits or its voltage
    /// loop acts.
    pub(super) phase1: &'a [(f64, f64)],
    /// Predicted frozen-voltage change of |i2| at the same samples: `(t − t0, |i2|_pred −
    /// |i2(0−)|)`.
    pub(super) phase1_current: &'a [(f64, f64)],
    /// The same for a jump of the opposite sign, at the same samples.
    pub(super) phase1_current_opposite: &'a [(f64, f64)],
    /// The jump instant the Phase-1 predictions are paired at: t0, or the sample at which
    /// the unfiltered P_poi steps when t0 is declared a sample or two off it
    /// (`source::jump_instant`).
    pub(super) phase1_t0_s: f64,
    /// The measurement noise (pu).
    pub(super) noise_pu: f64,
    /// The pre-jump ripple of |i2| (max − min over the pre-window, pu; 0 without |i2|).
    pub(super) i2_ripple_pu: f64,
    /// How long after t0 the trace must run (s).
    pub(super) span_needed_s: f64,
    /// The pack's EMT measurement delay (s): the trace's response starts this long after t0.
    pub(super) emt_delay_s: f64,
    /// The `grid_impedance` cross-check, made while the phase vectors were at hand (not
    /// evaluated without them).
    pub(super) grid_impedance: Consistency,
    /// The `jump_angle` cross-check, made first (it decides whether a source reactance may be
    /// inferred); `None` without phase voltages.
    pub(super) jump_angle: Option<Consistency>,
    /// The source reactance inferred from Phase 1, or one that would explain it.
    pub(super) source: SourceFit,
}

/// A source reactance fitted to Phase 1 when the conditions declare none
/// (`super::source::fit`).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum SourceFit {
    /// Declared, not needed (the terminal-stiff prediction fits), none in range fits, the
    /// jump angle contradicts Δθ, or `initial_excursion` would not evaluate the trace (the
    /// pre-jump or Phase-2 window not covered, an EMT delay).
    NotFitted,
    /// Fitted and used: the jump angle confirmed Δθ (pu), read where it says.
    Inferred(f64, AngleFrom),
    /// Fitted but not used: Δθ is unconfirmed, so another |Δθ| explains the trace as well
    /// (pu); with the `jump_angle` note when the phase voltages are mapped but could not
    /// confirm it.
    Unconfirmed(f64, Option<String>),
    /// None declared, none in range passes, and Δθ is unconfirmed (with the `jump_angle`
    /// note, as above): on fewer samples than a Phase-1 reading needs, the LC ringing aliased
    /// into them can defeat the fit, so a reactance still explains the trace as well as
    /// another |Δθ| does.
    Unfitted(Option<String>),
}

/// What confirmed Δθ for an inferred source reactance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum AngleFrom {
    /// The settled angle of the POI voltage (`super::angle`).
    Voltage,
    /// Phase 1 of P_poi and |i2| read together (`super::phase1`).
    Phase1,
}

/// Every cross-check, in a fixed order.
pub(super) fn cross_check(x: &Inputs) -> Vec<Consistency> {
    let mut out = vec![p_pre(x)];
    out.extend(q_pre(x));
    out.extend(v_poi(x));
    out.push(x.grid_impedance.clone());
    let sampling = sampling(x);
    out.push(jump_time(x));
    out.extend(x.jump_angle.clone());
    out.push(initial_excursion(x));
    out.push(initial_current(x));
    out.push(i_max_exceeded(x));
    out.push(i_max_plateau(x));
    out.push(sampling);
    out.push(sample_gap(x));
    out.push(duration(x));
    out
}

/// Mean of `v` over the pre-jump window `[t0 − 0.1 s, t0)` (or what the trace has of it).
pub(super) fn pre_mean(time_s: &[f64], v: &[f64], t0: f64) -> Option<f64> {
    mean_over(time_s, v, t0 - crate::measure::DEFAULT_PRE_WINDOW_S, t0)
}

fn p_pre(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::PPre, "pu");
    let s = &x.plant.steady;
    let declared = x.plant.p_poi_pu(s.vc_pu, s.i2_pu, s.vg_pu);
    match pre_mean(&x.measured.time_s, &x.measured.p_poi_pu, x.t0_s) {
        Some(m) => c.compare(declared, m, x.tol.p_pre_pu, "pre-jump P_poi"),
        None => c.not_evaluated("the trace has no samples before the jump"),
    }
}

fn q_pre(x: &Inputs) -> Option<Consistency> {
    let q = x.measured.q_poi_pu.as_ref()?;
    let c = Consistency::new(CrossCheck::QPre, "pu");
    let s = &x.plant.steady;
    let declared = s.v2_pu.y * s.i2_pu.x - s.v2_pu.x * s.i2_pu.y;
    Some(match pre_mean(&x.measured.time_s, q, x.t0_s) {
        Some(m) => c.compare(declared, m, x.tol.q_pre_pu, "pre-jump Q_poi"),
        None => c.not_evaluated("the trace has no samples before the jump"),
    })
}

/// Without a |v_poi| channel the declared network is taken on trust: said, not skipped.
fn v_poi(x: &Inputs) -> Option<Consistency> {
    let c = Consistency::new(CrossCheck::VPoi, "pu");
    let Some(v) = x.measured.v_poi_pu.as_ref() else {
        return Some(c.not_evaluated(NETWORK_UNCHECKED));
    };
    let declared = x.plant.steady.v2_pu.norm();
    Some(match pre_mean(&x.measured.time_s, v, x.t0_s) {
        Some(m) => c.compare(declared, m, x.tol.v_poi_pu, "pre-jump |v_poi|"),
        None => c.not_evaluated("the trace has no samples before the jump"),
    })
}

/// The onset of the response within 0.25 s of the declared jump: the first sample after a
/// step of the unfiltered P_poi that stands out (larger than 5 % of the largest step there
/// and eight times the median step). The Proposition-1 step is instantaneous, so on an
/// unfiltered trace this is the first post-jump sample; a filter moves it by less than its
/// time constant. Returns the instant and the sample step there.
pub(super) fn detected_jump(time_s: &[f64], p_raw: &[f64], t0: f64) -> Option<(f64, f64)> {
    let (a, b) = (
        idx_at(time_s, t0 - 0.25),
        idx_at(time_s, t0 + 0.25).min(time_s.len()),
    );
    let steps: Vec<(usize, f64)> = (a.max(1)..b)
        .map(|k| (k, (p_raw[k] - p_raw[k - 1]).abs()))
        .collect();
    let big = steps.iter().map(|s| s.1).fold(0.0, f64::max);
    let mut sizes: Vec<f64> = steps.iter().map(|s| s.1).collect();
    sizes.sort_by(f64::total_cmp);
    let median = *sizes.get(sizes.len() / 2)?;
    if !(big > 5.0 * median && big > 0.0) {
        return None;
    }
    let &(k, _) = steps
        .iter()
        .find(|s| s.1 >= 0.05 * big && s.1 > 8.0 * median)?;
    Some((time_s[k], time_s[k] - time_s[k - 1]))
}

/// When the trace's sample-to-sample noise before the jump is too large for [`detected_jump`]
/// to tell the Proposition-1 step of P_poi from it (the predicted step at the first sample
/// after the jump is at most eight median noise steps), why: the instant is then not
/// cross-checked, rather than "detected" on a noise step.
fn step_hidden_by_noise(x: &Inputs, expected: f64) -> Option<String> {
    let t = &x.measured.time_s;
    let p = x.measured.p_poi_raw();
    let (a, k0) = (idx_at(t, expected - 0.25).max(1), idx_at(t, expected));
    let mut steps: Vec<f64> = (a..k0).map(|k| (p[k] - p[k - 1]).abs()).collect();
    if steps.len() < 10 {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    let noise = steps[steps.len() / 2];
    let t1 = *t.get(k0)?;
    let s = &x.plant.steady;
    let p_pre = x.plant.p_poi_pu(s.vc_pu, s.i2_pu, s.vg_pu);
    let step = (IdealResponse::new(x.plant).powers_at(t1 - x.t0_s).p_poi_pu - p_pre).abs();
    (step <= 8.0 * noise).then(|| {
        format!(
            "the trace's noise before the jump (median step {} pu) hides the predicted {} pu \
             step of P_poi at the jump: its instant cannot be cross-checked; a cleaner or \
             filtered trace can",
            short(noise),
            short(step)
        )
    })
}

/// The note of a `v_poi` check that could not run.
pub const NETWORK_UNCHECKED: &str = "no |v_poi| channel is mapped: the declared network (SCR, \
X/R, L2) is taken on trust; map v_poi to cross-check it against the pre-jump |v_poi|";

fn jump_time(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::JumpTime, "s");
    let t = &x.measured.time_s;
    let (first, last) = (t[0], t[t.len() - 1]);
    let dt = t.get(1).map_or(0.0, |t1| t1 - first);
    if x.t0_s < first || x.t0_s > last + dt {
        return Consistency {
            declared: Some(x.t0_s),
            ..c.failed(format!(
                "the declared jump at {} s is outside the trace ({} s … {} s)",
                short(x.t0_s),
                short(first),
                short(last)
            ))
        };
    }
    if x.t0_s >= last {
        return c.not_evaluated("the trace ends at the declared jump: nothing after it to check");
    }
    let expected = x.t0_s + x.emt_delay_s;
    if let Some(why) = step_hidden_by_noise(x, expected) {
        return Consistency {
            declared: Some(x.t0_s),
            ..c.not_evaluated(why)
        };
    }
    match detected_jump(t, x.measured.p_poi_raw(), expected) {
        Some((at, dt)) => {
            let tol = x.tol.jump_time_s.max(2.0 * dt);
            // The pack's EMT delay is the most a unit's response may lag the jump (DyCoV's
            // `emt_delay`, a property of the unit's model): the onset may lie anywhere from
            // the jump to the jump + that delay; it is compared with the nearest of the two.
            let (what, expected) = if x.emt_delay_s > 0.0 {
                (
                    "onset of the unfiltered P_poi step (between the declared jump and the jump + the pack's EMT delay)",
                    at.clamp(x.t0_s, expected),
                )
            } else {
                ("jump instant (onset of the step of the unfiltered P_poi)", expected)
            };
            c.compare(expected, at, tol, what)
        }
        None => Consistency {
            declared: Some(x.t0_s),
            ..c.failed("no step of P_poi stands out within 0.25 s of the declared jump: the trace shows no jump there")
        },
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn rms(v: &[f64]) -> f64 {
    (dot(v, v) / v.len().max(1) as f64).sqrt()
}

/// `initial_current`: the frozen-voltage |i2| responses to ±Δθ are lopsided when the
/// declared one's RMS over Phase 1 is under this share of the opposite's (+25° at SCR 5, X/R
/// 10: 2 %; ±10° at SCR 3: 60 %).
const LOPSIDED_REL: f64 = 0.25;

/// ... and then a change against the declared prediction shows the opposite sign only beyond
/// this share of the opposite jump's response (RMS): right declarations at +25°, SCR 5 moved
/// by 0.6–2 % (their second-order terms, the unit's inner loops), a wrong sign by 18–25 % (9 %
/// behind a further 0.5 ms lag).
const LOPSIDED_MOVE_REL: f64 = 0.1;

/// The sign of the trace's |i2| change over Phase 1 against the frozen-voltage prediction for
/// the declared Δθ, as the least-squares scale `k = Σ m·p / Σ p²`: `k ≤ 0` is a jump of the
/// other sign. (To first order the POI power dips alike for ±Δθ, `γ (cos Δθ − 1)|i2|`, so
/// `initial_excursion` alone cannot see the sign; the current grows for a jump that raises P
/// and shrinks for one that lowers it.) Only the sign is tested: a source impedance or a
/// filter changes the size. The opposite jump's own prediction decides whether the change can
/// tell the sign: not where ±Δθ move |i2| the same way, and, where the declared prediction is
/// lopsided against it ([`LOPSIDED_REL`]), only beyond [`LOPSIDED_MOVE_REL`] of it.
fn initial_current(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::InitialCurrent, "pu");
    let Some(i2) = x.measured.i2_pu.as_deref() else {
        return c.not_evaluated("power-only trace: no current to compare");
    };
    if x.phase1_current.len() < x.tol.geometric_samples || x.emt_delay_s > 0.0 {
        return c.not_evaluated(format!(
            "{} samples in Phase 1: too few to compare with the frozen-voltage response",
            x.phase1_current.len()
        ));
    }
    let t = &x.measured.time_s;
    let Some(i_pre) = pre_mean(t, i2, x.t0_s) else {
        return c.not_evaluated("no pre-jump samples of |i2|");
    };
    let ripple = crate::series::ripple(t, i2, x.t0_s - 0.1, x.t0_s);
    let noise = x.noise_pu.max(ripple.max(0.0));
    let Some(&(t_star, pred)) = x
        .phase1_current
        .iter()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    else {
        return c.not_evaluated("no sample in Phase 1");
    };
    if pred.abs() <= 2.0 * noise {
        return c.not_evaluated("the predicted change of |i2| is within the noise");
    }
    let at = |dt: f64| i2[idx_at(t, x.phase1_t0_s + dt - 1e-12).min(t.len() - 1)] - i_pre;
    let declared: Vec<f64> = x.phase1_current.iter().map(|p| p.1).collect();
    let opposite: Vec<f64> = x.phase1_current_opposite.iter().map(|p| p.1).collect();
    let measured: Vec<f64> = x.phase1_current.iter().map(|p| at(p.0)).collect();
    let scale = dot(&measured, &declared) / dot(&declared, &declared);
    let phase1_ms = short(x.phase1_current.last().map_or(0.0, |p| p.0) * 1e3);
    if scale <= 0.0 && (scale * pred).abs() <= 2.0 * noise {
        // A current that does not move within Phase 1 (a slow, e.g. cycle-RMS, meter) says
        // nothing about the sign.
        return c.not_evaluated(format!(
            "|i2| does not move within the first {phase1_ms} ms (a slow current measurement?): \
             the sign of Δθ is not checked on it"
        ));
    }
    // The sign shows only where the two jumps move |i2| apart. The predictions for ±Δθ are
    // not mirror images: at +25° and SCR 5 the declared one is −0.0035 pu and the opposite
    // +0.2 pu (the second-order rise nearly cancels the first-order fall); the droop's |i2|
    // rose by 0.0014 pu there, 0.7 % of the opposite's, on a right declaration.
    if dot(&declared, &opposite) >= 0.0 {
        return c.not_evaluated(format!(
            "the frozen-voltage |i2| moves the same way after ±Δθ over the first {phase1_ms} ms: \
             its change tells no sign"
        ));
    }
    let (declared_rms, opposite_rms) = (rms(&declared), rms(&opposite));
    let moved = rms(&measured) / declared_rms.max(opposite_rms);
    // Where the declared jump predicts almost no change against the opposite's, a small one
    // either way is that prediction's error: only a change of a good part of the opposite
    // jump's response shows the opposite sign.
    let lopsided = declared_rms < LOPSIDED_REL * opposite_rms;
    if scale <= 0.0 && lopsided && moved < LOPSIDED_MOVE_REL {
        return c.not_evaluated(format!(
            "over the first {phase1_ms} ms the frozen-voltage |i2| changes by {} % as much after \
             the declared Δθ as after the opposite jump ({} pu at {} ms); the trace's |i2| moves \
             against it (scale {}) by {} % of the opposite's (RMS), within that prediction's \
             error: it tells no sign",
            short(declared_rms / opposite_rms * 100.0),
            short(pred),
            short(t_star * 1e3),
            short(scale),
            short(moved * 100.0)
        ));
    }
    let mut c = c.compare(pred, scale * pred, f64::INFINITY, "");
    c.tolerance = None;
    c.outcome = if scale > 0.0 {
        CrossOutcome::Pass
    } else {
        CrossOutcome::Fail
    };
    c.note = format!(
        "over the first {phase1_ms} ms after the jump |i2| changes like the frozen-voltage \
         response to the declared Δθ ({} pu at {} ms) scaled by {} (must be > 0){}",
        short(pred),
        short(t_star * 1e3),
        short(scale),
        if scale > 0.0 {
            String::new()
        } else {
            format!(
                ": |i2| moves the other way, by {} % of the larger of the frozen-voltage responses \
                 to ±Δθ (RMS), as for a jump of the opposite sign (is the sign of Δθ right?)",
                short(moved * 100.0)
            )
        }
    );
    c
}

/// The settled shift of the POI voltage's angle against the declared Δθ (`super::angle`),
/// when the phase voltages are mapped; `None` otherwise. The pre-jump window ends
/// `jump_time_s` (at least two sample steps) before t0, so a jump the `jump_time` check
/// accepts as declared late stays out of it. Not evaluated unless the unit is back at its
/// pre-jump P (within `p_pre_pu`) at the end, it turns against the bus by at most half the
/// tolerance across the end window, and the bus-offset correction is good to half the
/// tolerance (the pre-jump slope's spread over the time between the windows).
pub(super) fn jump_angle(
    measured: &Measured,
    t0_s: f64,
    conditions: &TestConditions,
    tols: &ConsistencyTolerances,
) -> Option<Consistency> {
    let ab = measured.v_alpha_beta.as_ref()?;
    let c = Consistency::new(CrossCheck::JumpAngle, "deg");
    let f = conditions.f_nom_hz;
    let declared = conditions.dtheta_rad.to_degrees();
    let tol = tols.jump_angle_deg;
    let t = &measured.time_s;
    let k = idx_at(t, t0_s);
    let step = match k {
        2.. => t[k - 1] - t[k - 2],
        _ => 0.0,
    };
    let guard = tols.jump_time_s.max(2.0 * step);
    let s =
        match super::angle::settled_shift(t, ab, t0_s, guard, f) {
            Ok(s) => s,
            Err(super::angle::Unreadable::TooShort) => return Some(c.not_evaluated(
                "fewer than three cycles of f_nom before the jump, or in the second half of the \
                 trace after it: the voltage's angle cannot be compared",
            )),
            // Before the jump the bus is steady: a set not at f_nom there is the declaration's.
            Err(super::angle::Unreadable::NotAtFnom { before_jump: true }) => {
                return Some(c.failed(format!(
                    "the phase voltages before the jump are not a positive-sequence set at the \
                 declared f_nom = {} Hz (their phasor demodulated at it holds under 90 % of \
                 their magnitude): f_nom is not the trace's, or the phases are mapped out of \
                 order (a, c, b)",
                    short(f)
                )))
            }
            Err(super::angle::Unreadable::NotAtFnom { before_jump: false }) => {
                return Some(c.not_evaluated(format!(
                "at the end of the trace the phase voltages are not a positive-sequence set at \
                 f_nom = {} Hz: the unit is still slipping against the bus",
                short(f)
            )))
            }
            Err(super::angle::Unreadable::NoVoltage) => {
                return Some(c.not_evaluated(
                    "the mapped phase voltages are zero in a window of the reading",
                ))
            }
        };
    let deg = f64::to_degrees;
    let window = format!("{} ms", short(s.window_s * 1e3));
    let end = t.last().copied().unwrap_or(t0_s);
    let p_end = mean_over(t, &measured.p_poi_pu, end - s.window_s, end);
    let p_pre = pre_mean(t, &measured.p_poi_pu, t0_s);
    if let (Some(a), Some(b)) = (p_end, p_pre) {
        if (a - b).abs() > tols.p_pre_pu {
            return Some(c.not_evaluated(format!(
                "P_poi over the last {window} ({} pu) is not back at P_pre ({} pu): the unit \
                 is not at its pre-jump operating point, so its voltage need not have turned \
                 by Δθ",
                short(a),
                short(b)
            )));
        }
    }
    if deg(s.drift_rad).abs() > 0.5 * tol {
        return Some(c.not_evaluated(format!(
            "the POI voltage still turns by {}° against the bus across the last {window} (more \
             than half the {}° tolerance): the unit has not settled by the end of the trace",
            short(deg(s.drift_rad)),
            short(tol)
        )));
    }
    if deg(s.uncertainty_rad) > 0.5 * tol {
        return Some(c.not_evaluated(format!(
            "the voltage's slope in the {window} before the jump spreads by {} mHz between its \
             thirds, {}° over the time to the end window (more than half the {}° tolerance): \
             the bus's frequency offset cannot be taken out (noise, interharmonics, or a step \
             in that window: is the jump instant right?)",
            short(1e3 * s.uncertainty_rad / (2.0 * std::f64::consts::PI * (end - t0_s))),
            short(deg(s.uncertainty_rad)),
            short(tol)
        )));
    }
    // A P back only within `p_pre_pu` turns the POI voltage by up to ΔP·|Zg| (rad) more.
    let dp = p_end.zip(p_pre).map_or(0.0, |(a, b)| (a - b).abs());
    let tol = tol + deg(dp / conditions.scr);
    let shift = deg(s.dtheta_rad);
    let mut c = c.compare(
        declared,
        shift,
        tol,
        "settled shift of the POI voltage's angle",
    );
    // Compared on the circle: a shift of −179.5° is 1.5° from a declared 179°.
    let off = (shift - declared + 180.0).rem_euclid(360.0) - 180.0;
    c.outcome = if off.abs() <= tol {
        CrossOutcome::Pass
    } else {
        CrossOutcome::Fail
    };
    let offset = if s.offset_hz.abs() > 1e-3 {
        format!(
            " ({}° less the {}° that the bus's {} Hz offset from f_nom turns between the \
             windows)",
            short(deg(s.raw_rad)),
            short(deg(s.correction_rad)),
            short(s.offset_hz)
        )
    } else {
        String::new()
    };
    c.note = format!(
        "the POI voltage's angle (space vector of the phase voltages at f_nom, {window} \
         windows) turned by {}°{offset} from before the jump to the end of the trace, where the \
         unit is back at P_pre: the infinite bus's step, whatever the impedances; declared {}°{}",
        short(shift),
        short(declared),
        match c.outcome {
            CrossOutcome::Fail => " (is Δθ right?)",
            _ => "",
        }
    );
    Some(c)
}

/// The jump angle as Phase 1 of P_poi and |i2| shows it (`super::phase1`), when the phase
/// voltages cannot (`voltage`: why not, when they are mapped). Not evaluated unless the
/// reading's uncertainty is within half the tolerance and both signals follow the fitted
/// frozen-voltage response to `initial_excursion_rel` (RMS); compared with the tolerance.
pub(super) fn jump_angle_in_phase1(
    reading: std::result::Result<super::phase1::Phase1Angle, super::phase1::Unread>,
    conditions: &TestConditions,
    tols: &ConsistencyTolerances,
    voltage: Option<&str>,
) -> Consistency {
    use super::phase1::Unread;
    let c = Consistency::new(CrossCheck::JumpAngle, "deg");
    let prefix = voltage.map_or(String::new(), |v| {
        format!("the phase voltages cannot confirm Δθ ({v}); ")
    });
    let tol = tols.jump_angle_deg;
    let r = match reading {
        Ok(r) => r,
        Err(Unread::TooFew(n)) => {
            return c.not_evaluated(format!(
                "{prefix}Phase 1 holds {n} samples, too few to read Δθ from P_poi and |i2|"
            ))
        }
        Err(_) => {
            return c.not_evaluated(format!(
                "{prefix}no frozen-voltage response fits Phase 1 of P_poi and |i2|"
            ))
        }
    };
    let deg = f64::to_degrees;
    let window = format!("{} ms", short(r.window_s * 1e3));
    let rel = tols.initial_excursion_rel;
    if r.misfit > rel * rel {
        return c.not_evaluated(format!(
            "{prefix}over the first {window} P_poi and |i2| do not follow the response of a \
             voltage stiff behind a reactance (RMS misfit {} of the excursion, more than {}): \
             Δθ cannot be read from Phase 1",
            short(r.misfit.sqrt()),
            short(rel)
        ));
    }
    let u = deg(r.uncertainty_rad);
    let (declared, read) = (deg(conditions.dtheta_rad), deg(r.dtheta_rad));
    // An uncertain reading still refutes a declaration farther from it than the tolerance
    // and the uncertainty together; it confirms none.
    let uncertain = u.is_nan() || u > 0.5 * tol;
    let refutes = (read - declared).abs() > tol + u;
    if uncertain && !refutes {
        return c.not_evaluated(format!(
            "{prefix}Phase 1 of P_poi and |i2| reads Δθ only to ±{}° (more than half the {}° \
             tolerance; read {}°, declared {}°): noise, or a response the frozen-voltage model \
             explains only roughly",
            short(u),
            short(tol),
            short(read),
            short(declared)
        ));
    }
    let mut c = c.compare(declared, read, if uncertain { tol + u } else { tol }, "");
    c.note = format!(
        "{prefix}Phase 1 (P_poi and |i2| over the first {window}, {} samples, read together \
         through a {} ms filter) follows a voltage stiff behind a source reactance after a \
         jump of {}{}° (±{}°): declared {}°{}",
        r.samples,
        short(super::phase1::READ_FILTER_S * 1e3),
        if r.at_edge { "at least " } else { "" },
        short(read),
        short(u),
        short(declared),
        match c.outcome {
            CrossOutcome::Fail => " (is Δθ right? The reading also rests on the declared network)",
            _ => "",
        }
    );
    c
}

/// The grid impedance the POI phase voltages and currents show (`super::grid`) against the
/// declared `Rg + jXg` (the trace measured at the POI). Not evaluated without both mapped,
/// when the fit cannot be made, when the voltage misses `v_bus +
/// Zg·i` by more than 2 % (RMS: the measurement point is not the POI, or the bus is not
/// stiff), or when the fit is uncertain by more than half the tolerance.
/// The `grid_impedance` row of a trace measured elsewhere than at the POI: what lies behind
/// that point is not the grid alone.
pub(super) fn grid_impedance_elsewhere(point: crate::conditions::MeasurementPoint) -> Consistency {
    Consistency::new(CrossCheck::GridImpedance, "pu").not_evaluated(format!(
        "measured at the {}, not the POI: the impedance behind that point is not the grid's",
        point.as_str()
    ))
}

pub(super) fn grid_impedance(
    measured: &Measured,
    t0_s: f64,
    plant: &Plant,
    tols: &ConsistencyTolerances,
) -> Consistency {
    use super::grid::{fit, Phasors, Unfit};
    let c = Consistency::new(CrossCheck::GridImpedance, "pu");
    let (Some(v), Some(i)) = (
        measured.v_alpha_beta.as_ref(),
        measured.i_alpha_beta.as_ref(),
    ) else {
        return c.not_evaluated(
            "the POI phase voltages and currents are not both mapped: the declared SCR and X/R \
             are taken on trust (map v_abc and i_abc to cross-check them)",
        );
    };
    let t = &measured.time_s;
    let pre = |x: Option<&Vec<f64>>| x.and_then(|x| pre_mean(t, x, t0_s));
    let (Some(v_pre_pu), Some(i_pre_pu), Some(p_pre_pu)) = (
        pre(measured.v_poi_pu.as_ref()),
        pre(measured.i2_pu.as_ref()),
        pre(Some(&measured.p_poi_pu)),
    ) else {
        return c.not_evaluated("no pre-jump |v_poi| and |i2| in pu to scale the phase quantities");
    };
    let cond = &plant.conditions;
    // The bus's own frequency offset, as the jump angle reads it (none when unreadable).
    let k = idx_at(t, t0_s);
    let step = if k >= 2 { t[k - 1] - t[k - 2] } else { 0.0 };
    let guard = tols.jump_time_s.max(2.0 * step);
    let offset_hz =
        super::angle::settled_shift(t, v, t0_s, guard, cond.f_nom_hz).map_or(0.0, |s| s.offset_hz);
    let ph = Phasors {
        time_s: t,
        v,
        i,
        v_pre_pu,
        i_pre_pu,
        p_pre_pu,
        offset_hz,
    };
    let g = match fit(&ph, t0_s, cond.f_nom_hz) {
        Ok(g) => g,
        Err(Unfit::TooShort) => {
            return c.not_evaluated(
                "fewer than two cycles before the jump, or too few samples after it",
            )
        }
        Err(Unfit::NoScale) => {
            return c.not_evaluated(
                "no pre-jump power (or |v_poi|, |i2|) to scale the phase quantities and give \
                 the current's direction",
            )
        }
        Err(Unfit::Coarse(n)) => {
            return c.not_evaluated(format!(
                "{} samples a cycle, {} needed: the fit's discretisation error (5 % every 1 ms) \
                 is not in its uncertainty",
                short(n),
                super::grid::MIN_SAMPLES_PER_CYCLE
            ))
        }
        Err(Unfit::Singular) => {
            return c.not_evaluated(
                "the current does not change enough after the jump to separate the grid's \
                 impedance from the bus voltage",
            )
        }
    };
    let (rd, xd) = (plant.rg_pu, plant.lg_pu);
    let zd = rd.hypot(xd);
    let tol = tols.grid_impedance_rel * zd;
    let z = g.r_pu.hypot(g.x_pu);
    // The SCR by the declared convention (`zg`): 1/Xg or 1/|Zg|.
    let scr = match cond.zg {
        crate::conditions::GridImpedance::Reactance => 1.0 / g.x_pu,
        crate::conditions::GridImpedance::Magnitude => 1.0 / z,
    };
    let shown = format!(
        "Rg + jXg = {} + j{} pu (SCR {}, X/R {})",
        short(g.r_pu),
        short(g.x_pu),
        short(scr),
        short(g.x_pu / g.r_pu)
    );
    if g.residual_rel > 0.02 {
        return c.not_evaluated(format!(
            "the POI voltage misses v_bus + Zg·i2 by {} % (RMS) with the best {shown}: noise \
             on the phase quantities, a measurement point other than the POI, or a bus that is \
             not stiff",
            short(100.0 * g.residual_rel)
        ));
    }
    if g.uncertainty_pu > 0.5 * tol {
        return c.not_evaluated(format!(
            "the fit gives {shown} only to ±{} pu (more than half the tolerance)",
            short(g.uncertainty_pu)
        ));
    }
    let off = (g.r_pu - rd).hypot(g.x_pu - xd);
    let mut c = c.compare(zd, z, tol, "");
    c.outcome = if off <= tol {
        CrossOutcome::Pass
    } else {
        CrossOutcome::Fail
    };
    c.note = format!(
        "the POI phase voltages and currents over the 2 cycles before the jump and 100 ms \
         after it follow v_bus + Zg·i2 with {shown}, ±{} pu; declared {} + j{} pu (SCR {}, X/R \
         {}): {} % apart (tolerance {} %){}",
        short(g.uncertainty_pu),
        short(rd),
        short(xd),
        short(cond.scr),
        short(cond.xr),
        short(100.0 * off / zd),
        short(100.0 * tols.grid_impedance_rel),
        match c.outcome {
            CrossOutcome::Fail => " (are the SCR, X/R and `zg` right?)",
            _ => "",
        }
    );
    c
}

/// Mean of `v` over `[a, b)`, `None` without samples there.
pub(super) fn mean_over(time_s: &[f64], v: &[f64], a: f64, b: f64) -> Option<f64> {
    let (lo, hi) = (idx_at(time_s, a), idx_at(time_s, b));
    (hi > lo).then(|| v[lo..hi].iter().sum::<f64>() / (hi - lo) as f64)
}

/// How far from 1 the initial excursion's scale may be: `rel + noise/size`, `size` the
/// prediction's largest deviation (shared with the source-reactance fit, `super::source`).
pub(super) fn size_allowance(rel: f64, noise_pu: f64, size_pu: f64) -> f64 {
    rel + noise_pu / size_pu
}

/// The initial excursion's test: a positive scale within `allowed` of 1.
pub(super) fn follows(scale: f64, allowed: f64) -> bool {
    scale > 0.0 && (scale - 1.0).abs() <= allowed
}

fn initial_excursion(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::InitialExcursion, "pu");
    let Some(m) = x.m else {
        return c.not_evaluated("no measurements");
    };
    let Some(&(t_star, pred)) = x
        .phase1
        .iter()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    else {
        return c.not_evaluated(
            "the trace has no sample in Phase 1 (before the frozen current reaches I_th)",
        );
    };
    if x.phase1.len() < x.tol.geometric_samples || x.emt_delay_s > 0.0 {
        return c.not_evaluated(format!(
            "{} samples in Phase 1{}: too few to compare with the frozen-voltage response",
            x.phase1.len(),
            if x.emt_delay_s > 0.0 {
                ", and the pack delays the measurement"
            } else {
                ""
            }
        ));
    }
    if pred.abs() <= x.noise_pu {
        return c.not_evaluated("the predicted initial excursion is within the noise");
    }
    // The trace's deviation at the same samples, and its least-squares scale on the
    // prediction: k = Σ m·p / Σ p² (1 when the trace follows the declared Δθ; about
    // Δθ_true/Δθ_declared when the angle is wrong, negative when its sign is).
    let t = &x.measured.time_s;
    let pairs = paired(t, &x.measured.p_poi_pu, m.p_pre_pu, x.phase1_t0_s, x.phase1);
    let Some(scale) = scale_on(&pairs) else {
        return c.not_evaluated("the predicted initial excursion is zero");
    };
    // On fewer samples than a Phase-1 reading needs, the LC filter's ringing aliased into
    // them moves the scale by up to a third (0.73 on a right declaration every 0.25–0.5 ms):
    // only a mismatch beyond twice the tolerance shows there.
    let few = x.phase1.len() < super::phase1::MIN_SAMPLES;
    let rel = x.tol.initial_excursion_rel * if few { 2.0 } else { 1.0 };
    let allowed = size_allowance(rel, x.noise_pu, pred.abs());
    let mut c = c.compare(pred, scale * pred, rel * pred.abs() + x.noise_pu, "");
    if !follows(scale, allowed) {
        c.outcome = CrossOutcome::Fail;
        // A reactance in range explains the size, and nothing read the angle: either
        // declaration would fit the trace, so it shows no contradiction.
        c.undecided = scale > 0.0
            && match x.source {
                SourceFit::Unconfirmed(..) => true,
                SourceFit::Unfitted(_) => few,
                _ => false,
            };
    }
    c.note = format!(
        "over the first {} ms after the jump the trace follows the frozen-voltage response to \
         the declared Δθ (Proposition 1 and Phase 1, after the filter; {} pu at {} ms) scaled by \
         {} (allowed 1 ± {}{}){}",
        short(x.phase1.last().map_or(0.0, |p| p.0) * 1e3),
        short(pred),
        short(t_star * 1e3),
        short(scale),
        short(allowed),
        if few {
            format!(
                ", twice the tolerance on {} samples, fewer than {}",
                x.phase1.len(),
                super::phase1::MIN_SAMPLES
            )
        } else {
            String::new()
        },
        if scale <= 0.0 {
            ": the opposite sign (is the sign of Δθ right?)".to_string()
        } else if (scale - 1.0).abs() > allowed {
            let unknown = match &x.source {
                SourceFit::Unconfirmed(xs, angle) => {
                    Some((format!("{} pu explains the excursion", short(*xs)), angle))
                }
                SourceFit::Unfitted(angle) if few => Some((
                    format!(
                        "on {} samples none in range fits, too few to tell",
                        x.phase1.len()
                    ),
                    angle,
                )),
                _ => None,
            };
            match unknown {
                Some((why_source, angle)) => format!(
                    ": the size does not match. Either |Δθ| is not the declared one, or the \
                     unit's voltage is stiff behind a source reactance the conditions do not \
                     declare ({why_source}); the test is inconclusive until one is given: \
                     declare `network.source_x_pu`{}",
                    match angle {
                        None => ", or map the phase voltages (`v_abc`) or |i2| so that \
                                 gfmcheck measures the jump angle"
                            .to_string(),
                        Some(why) => format!(
                            ", or give a trace in which the jump angle can be read \
                             (`jump_angle`: {why})"
                        ),
                    }
                ),
                _ => ": the size does not match (is |Δθ| right?)".into(),
            }
        } else if let SourceFit::Inferred(xs, by) = &x.source {
            format!(
                ", behind a source reactance of {} pu inferred from this excursion (the \
                 conditions declare none; {} confirms Δθ: `jump_angle`)",
                short(*xs),
                match by {
                    AngleFrom::Voltage => "the settled angle of the POI voltage",
                    AngleFrom::Phase1 => "Phase 1 of P_poi and |i2| read together",
                }
            )
        } else {
            String::new()
        }
    );
    c
}

fn i_max_exceeded(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::IMaxExceeded, "pu");
    match x.m.and_then(|m| m.i2_max_pu) {
        Some(i) => {
            // A noisy current's largest sample stands about half its ripple above its level;
            // capped at the tolerance itself, so a step left in the pre-window (or a jump
            // declared late) cannot hide an excess.
            let tol = x.tol.i_max_pu + (0.5 * x.i2_ripple_pu).min(x.tol.i_max_pu);
            let mut c = c.compare(x.i_max_pu, i, tol, "largest |i2| after the jump");
            // Only an excess fails: a current below the declared limit is the plateau check's.
            if i <= x.i_max_pu + tol {
                c.outcome = CrossOutcome::Pass;
            }
            c.note = format!(
                "largest |i2| after the jump {} pu vs declared I_max {} pu (+{} pu)",
                short(i),
                short(x.i_max_pu),
                short(tol)
            );
            c
        }
        None => c.not_evaluated("power-only trace: no current to compare"),
    }
}

/// |i2| held within 0.5 % of its largest value for at least 2 ms after the jump, on a run
/// during which P_poi dips below P_pre by more than the noise for at least 1 ms (a current
/// held once P is back, or while it overshoots, is not the limiter acting on the dip; nor is
/// one that reaches its level in the dip's last sample).
fn plateau(x: &Inputs, i2: &[f64], p_pre: f64, level: f64) -> bool {
    let (t, p) = (&x.measured.time_s, &x.measured.p_poi_pu);
    let dir = crate::conditions::opposing_sign(x.plant.conditions.dtheta_rad);
    let dipping = |k: usize| p.get(k).is_some_and(|&v| dir * (p_pre - v) > x.noise_pu);
    crate::series::held_above_where(t, i2, x.t0_s, 0.995 * level, 2e-3, 1e-3, dipping)
}

fn i_max_plateau(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::IMaxPlateau, "pu");
    let (Some(m), Some(i2)) = (x.m, x.measured.i2_pu.as_ref()) else {
        return c.not_evaluated("power-only trace, or no measurements");
    };
    let Some(top) = m.i2_max_pu else {
        return c.not_evaluated("power-only trace");
    };
    let tol = x.tol.i_max_pu;
    let dips = m.dip_window_pu > x.noise_pu;
    // A limiter holds a current raised by the jump; the pre-jump current held again once the
    // unit has settled (after a jump that lowers the current) is no plateau.
    let k0 = idx_at(&x.measured.time_s, x.t0_s).saturating_sub(1);
    let raised = i2.get(k0).is_some_and(|&pre| top > pre + tol);
    let flat = raised && plateau(x, i2, m.p_pre_pu, top);
    let c = Consistency {
        declared: Some(x.i_max_pu),
        measured: Some(top),
        tolerance: Some(tol),
        ..c
    };
    if dips && flat && top < x.i_max_pu - tol {
        c.failed(format!(
            "|i2| is held at {} pu while P_poi dips: the limiter acts there, below the declared \
             I_max {} pu",
            short(top),
            short(x.i_max_pu)
        ))
    } else {
        Consistency {
            outcome: CrossOutcome::Pass,
            note: format!(
                "no current plateau below the declared I_max {} pu during a dip",
                short(x.i_max_pu)
            ),
            ..c
        }
    }
}

/// Geometric-dip windows shorter than this (s) hold no dip to resolve: the frozen-voltage
/// P_poi moves the opposing way from the jump on (a positive jump at SCR 5, whose
/// Proposition-1 step is itself in the opposing direction).
const NO_GEOMETRIC_DIP_S: f64 = 1e-6;

fn sampling(x: &Inputs) -> Consistency {
    if x.geo_end_s < NO_GEOMETRIC_DIP_S {
        return Consistency {
            outcome: CrossOutcome::Pass,
            note: "no Proposition-1 dip is predicted (the frozen-voltage P_poi moves the \
                   opposing way from the jump on): there is nothing to resolve"
                .into(),
            ..Consistency::new(CrossCheck::Sampling, "samples")
        };
    }
    let t = &x.measured.time_s;
    let n = idx_at(t, x.t0_s + x.geo_end_s) - idx_at(t, x.t0_s);
    let need = x.tol.geometric_samples;
    let note = format!(
        "{n} samples in the geometric-dip window (0 … {} ms after the jump); {need} needed to \
         resolve the Proposition-1 dip{}",
        short(x.geo_end_s * 1e3),
        if n >= need {
            ""
        } else {
            ": the geometric-dip analyses are not made on this trace"
        }
    );
    Consistency::new(CrossCheck::Sampling, "samples").at_least(need as f64, n as f64, note)
}

/// Fewest sample steps the Phase-2 window (from the jump to its end) must hold.
const MIN_PHASE2_STEPS: usize = 4;

/// The longest sample step from the jump to the Phase-2 window's end against `max_step_ms`:
/// rows missing there (a cut, a decimated export, a logger's gap) hide the dip, and what is
/// read across them is an interpolation. The limit is absolute: one relative to the trace's
/// own steps there would rise with the thinning it is meant to catch (a trace decimated to
/// 3 ms after the jump read `compliant` against four times its median step).
fn sample_gap(x: &Inputs) -> Consistency {
    let c = Consistency::new(CrossCheck::SampleGap, "ms");
    let t = &x.measured.time_s;
    let (a, b) = (idx_at(t, x.t0_s), idx_at(t, x.t0_s + x.span_needed_s));
    // The step that crosses the window's end counts too.
    let steps: Vec<(f64, f64)> = (a.max(1)..(b + 1).min(t.len()))
        .map(|k| (t[k] - t[k - 1], t[k - 1]))
        .collect();
    if steps.len() < MIN_PHASE2_STEPS {
        return c.failed(format!(
            "{} sample step(s) between the jump and the Phase-2 window's end ({} ms after it), \
             {MIN_PHASE2_STEPS} needed: the trace does not resolve the test (is the time axis \
             in seconds?)",
            steps.len(),
            short(x.span_needed_s * 1e3)
        ));
    }
    let longest = |steps: &mut dyn Iterator<Item = (f64, f64)>| {
        steps.fold((0.0, 0.0), |m, s| if s.0 > m.0 { s } else { m })
    };
    let (step, at) = longest(&mut steps.iter().copied());
    let allowed = x.tol.max_step_ms * 1e-3;
    // An exact 1 ms step is 0.208 − 0.207 in floating point: a relative ε more is no gap.
    let ok = step <= allowed * (1.0 + 1e-9);
    // After the window the response is slow, but a hole there still hides the return and
    // the settling the criteria read (1.6 s of rows deleted read a 1.31 s return as 0.06 s).
    let (tail, tail_at) =
        longest(&mut ((b + 1).max(1)..t.len()).map(|k| (t[k] - t[k - 1], t[k - 1])));
    let tail_allowed = x.tol.max_tail_step_ms * 1e-3;
    let tail_ok = tail <= tail_allowed * (1.0 + 1e-9);
    let note = format!(
        "longest sample step between the jump and the Phase-2 window's end ({} ms after it): {} \
         ms, from t = {} s (allowed {} ms){}{}",
        short(x.span_needed_s * 1e3),
        short(step * 1e3),
        short(at),
        short(allowed * 1e3),
        if ok {
            ""
        } else {
            ": rows are missing there, or the export is too coarse, so the dip and the recovery \
             are not seen (export every sample, or at most every `max_step_ms`)"
        },
        if tail_ok {
            String::new()
        } else {
            format!(
                "; after it, a step of {} ms from t = {} s (allowed {} ms, `max_tail_step_ms`): \
                 rows are missing where the return and the settling are read (is the file \
                 complete?)",
                short(tail * 1e3),
                short(tail_at),
                short(tail_allowed * 1e3)
            )
        }
    );
    let ok = ok && tail_ok;
    Consistency {
        declared: Some(allowed * 1e3),
        measured: Some(step * 1e3),
        outcome: if ok {
            CrossOutcome::Pass
        } else {
            CrossOutcome::Fail
        },
        note,
        ..c
    }
}

fn duration(x: &Inputs) -> Consistency {
    let t = &x.measured.time_s;
    let have = t[t.len() - 1] - x.t0_s;
    let note = format!(
        "the trace runs {} s after the jump; the Phase-2 window and the pack's criteria need {} s",
        short(have),
        short(x.span_needed_s)
    );
    Consistency::new(CrossCheck::Duration, "s").at_least(x.span_needed_s, have, note)
}
