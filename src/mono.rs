//! The minimum overload ratio I_max^mono of eq. (Imono): the smallest current limit at which
//! the optimal Phase-2 trajectory has no dip below `P_poi(0−)`.
//!
//! `P_min^ph2(I_max)` is not monotone far above the crossing (the terminal penalty and the
//! reference relaxation trade against each other once the limit stops binding), so a blind
//! bisection on `[I_th, ∞)` can return a wrong crossing. The search is:
//!
//! 1. `I_max = I_th`: no dip there → `not_needed`.
//! 2. A grid `I_th + k·grid_step` upward until the first point without a dip. If a point's
//!    solution does not touch its current cone, every larger limit gives the same (strictly
//!    convex) optimum, so a dip there means `none_in_range`; so does reaching `i_max_hi_pu`.
//! 3. The bracket around the first crossing is refined by Illinois false position until it is
//!    narrower than `tol_pu`; `I_mono` is its upper (dip-free) end.
//!
//! A dip is `dir·(P_poi(0−) − P_min^ph2) > dip_tol_pu`, `dir` the jump's opposing sign (a
//! negative jump: `P_min^ph2 < P_poi(0−) − dip_tol_pu`; see [`crate::bound::BoundSettings`]).

use crate::bound::{self, Bound, BoundOutcome, BoundSettings};
use crate::error::{Error, Result};
use crate::ideal::IdealResponse;
use crate::plant::Plant;
use serde::Serialize;
use std::sync::Arc;

/// Search settings for I_mono.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MonoSettings {
    /// Spacing of the first-crossing grid (pu). Default 0.1.
    pub grid_step_pu: f64,
    /// Width of the final bracket (pu). Default 2e-4.
    pub tol_pu: f64,
    /// Largest limit searched (pu). Default 10.
    pub i_max_hi_pu: f64,
    /// Where I_mono is expected (pu), e.g. the declared case's when the robustness study
    /// varies it: the first-crossing grid then starts half a step below it instead of at I_th.
    /// `None` (default): from I_th.
    pub start_pu: Option<f64>,
}

/// Finest first-crossing grid accepted (pu): finer grids cost solves without moving I_mono
/// (the bracket is refined to `tol_pu` anyway).
pub const MIN_GRID_STEP_PU: f64 = 1e-3;
/// Finest final bracket accepted (pu): below it the bracket is narrower than the solver's
/// reproducibility of P_min can resolve.
pub const MIN_TOL_PU: f64 = 1e-6;
/// Highest search ceiling accepted (pu).
pub const MAX_I_MAX_HI_PU: f64 = 100.0;

impl MonoSettings {
    /// Checks every range, and the ceiling against the limiter threshold `i_th_pu`.
    pub fn validate(&self, i_th_pu: f64) -> Result<()> {
        let checks: [(&'static str, f64, bool, String); 3] = [
            (
                "grid_step_pu",
                self.grid_step_pu,
                (MIN_GRID_STEP_PU..=1.0).contains(&self.grid_step_pu),
                format!("must be in [{MIN_GRID_STEP_PU}, 1] pu"),
            ),
            (
                "tol_pu",
                self.tol_pu,
                self.tol_pu >= MIN_TOL_PU && self.tol_pu <= self.grid_step_pu,
                format!(
                    "must be in [{MIN_TOL_PU} pu, the grid step {} pu]",
                    self.grid_step_pu
                ),
            ),
            (
                "i_max_hi_pu",
                self.i_max_hi_pu,
                self.i_max_hi_pu > i_th_pu && self.i_max_hi_pu <= MAX_I_MAX_HI_PU,
                format!(
                    "must be above the limiter threshold I_th = {i_th_pu} pu and at most \
                     {MAX_I_MAX_HI_PU} pu"
                ),
            ),
        ];
        for (field, value, ok, reason) in checks {
            if !(value.is_finite() && ok) {
                return Err(Error::Settings {
                    field,
                    value,
                    reason,
                });
            }
        }
        Ok(())
    }
}

impl Default for MonoSettings {
    fn default() -> Self {
        Self {
            grid_step_pu: 0.1,
            tol_pu: 2e-4,
            i_max_hi_pu: 10.0,
            start_pu: None,
        }
    }
}

/// Outcome class of the search (JSON `status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MonoStatus {
    /// A crossing was found and refined.
    Found,
    /// No Phase-2 dip even at `I_max = I_th`.
    NotNeeded,
    /// Every limit up to the search ceiling (or the unconstrained optimum) dips.
    NoneInRange,
    /// The frozen-voltage current never reaches I_th.
    NoLimitingPhase,
}

impl MonoStatus {
    /// The snake_case name used in JSON and CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Found => "found",
            Self::NotNeeded => "not_needed",
            Self::NoneInRange => "none_in_range",
            Self::NoLimitingPhase => "no_limiting_phase",
        }
    }
}

impl std::fmt::Display for MonoStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An I_mono search status, or `unsolved` when an OCP of the search was not solved (then no
/// number exists): the JSON spelling of an optional status.
pub fn status_or_unsolved(s: Option<MonoStatus>) -> &'static str {
    s.map_or("unsolved", MonoStatus::as_str)
}

/// Result of the I_mono search.
#[derive(Debug, Clone, Serialize)]
pub struct Mono {
    /// Outcome class.
    pub status: MonoStatus,
    /// I_max^mono (pu); `None` unless `status` is `found`.
    pub i_mono_pu: Option<f64>,
    /// Lower end of the final bracket: the largest limit seen to dip (pu).
    pub i_dip_pu: Option<f64>,
    /// P_poi(0−) (pu); `None` without a limiting phase.
    pub p_pre_pu: Option<f64>,
    /// t_lim (s); `None` without a limiting phase.
    pub t_lim_s: Option<f64>,
    /// Frozen-voltage peak current when there is no limiting phase (pu).
    pub i_max_ideal_pu: Option<f64>,
    /// Whether the limiter engages before the geometric dip is over (convention-sensitive).
    pub limits_during_geometric_dip: Option<bool>,
    /// Notes of the deciding bound (e.g. limiting during the geometric dip).
    pub notes: Vec<String>,
    /// Every (I_max, P_min^ph2) evaluated, in order (pu).
    pub evaluations: Vec<(f64, f64)>,
}

struct Eval {
    i_max: f64,
    margin: f64,
    bound: Arc<Bound>,
}

/// Solves the Phase-2 bound at one current limit. A caller that runs several searches on the
/// same conditions passes a caching solver ([`crate::equivalent::DipCurve`]) so that they
/// share solves.
pub type Solve<'a> = dyn FnMut(f64) -> Result<Arc<Bound>> + 'a;

/// The bound at `i_max`, solved directly; a missing limiting phase is an error here because
/// the searches only solve once one is known to exist (t_lim depends on I_th, not on I_max).
pub fn solve_direct(plant: &Plant, s: &BoundSettings, i_max: f64) -> Result<Arc<Bound>> {
    match bound::compute(plant, s, Some(i_max))? {
        BoundOutcome::NoLimitingPhase { i_max_ideal_pu } => Err(Error::Settings {
            field: "i_th_pu",
            value: s.i_th_pu,
            reason: format!("never reached (frozen-voltage peak {i_max_ideal_pu} pu)"),
        }),
        BoundOutcome::Limited(b) => Ok(Arc::from(b)),
    }
}

/// What a search reads off a solved bound as its P_min: the raw `P_min^ph2` of eq. (Pmin)
/// for the paper's I_mono, or the optimum as a filtered, sampled trace would show it.
pub type PMin<'a> = dyn Fn(&Bound) -> f64 + 'a;

fn eval(
    solve: &mut Solve,
    p_min: &PMin,
    dip_tol_pu: f64,
    i_max: f64,
    log: &mut Vec<(f64, f64)>,
) -> Result<Eval> {
    let bound = solve(i_max)?;
    let p = p_min(&bound);
    log.push((i_max, p));
    Ok(Eval {
        i_max,
        margin: bound.opposing_sign * (p - bound.p_pre_pu) + dip_tol_pu,
        bound,
    })
}

/// Searches I_max^mono for `plant` under `settings`: the paper's definition, on the raw
/// `P_min^ph2` of each optimum.
///
/// Errors: invalid settings, or any OCP along the search that Clarabel did not solve.
pub fn search(plant: &Plant, settings: &BoundSettings, ms: &MonoSettings) -> Result<Mono> {
    let mut solve = |i| solve_direct(plant, settings, i);
    search_by(plant, settings, ms, &mut solve, &|b: &Bound| b.p_min_ph2_pu)
}

/// The same search with any solver and any reading of P_min (the smallest limit whose
/// optimum, read by `p_min`, has no dip).
pub fn search_by(
    plant: &Plant,
    settings: &BoundSettings,
    ms: &MonoSettings,
    solve: &mut Solve,
    p_min: &PMin,
) -> Result<Mono> {
    ms.validate(settings.i_th_pu)?;
    let mut log = Vec::new();
    let mono = |status, i_mono_pu, i_dip_pu, b: Option<&Bound>, log: Vec<(f64, f64)>| Mono {
        status,
        i_mono_pu,
        i_dip_pu,
        p_pre_pu: b.map(|b| b.p_pre_pu),
        t_lim_s: b.map(|b| b.t_lim_s),
        i_max_ideal_pu: None,
        limits_during_geometric_dip: b.map(|b| b.limits_during_geometric_dip),
        notes: b.map(|b| b.notes.clone()).unwrap_or_default(),
        evaluations: log,
    };
    let ideal = IdealResponse::new(plant);
    if ideal.t_lim_s(settings.i_th_pu).is_none() {
        let mut m = mono(MonoStatus::NoLimitingPhase, None, None, None, log);
        m.i_max_ideal_pu = Some(ideal.peak().0);
        return Ok(m);
    }
    let tol = settings.dip_tol_pu;
    let (i_th, step) = (settings.i_th_pu, ms.grid_step_pu);
    // With a hint the grid starts half a step below it and steps down until a limit dips,
    // so the bracket is one step wide and I_th is solved only if the descent reaches it.
    let hinted = ms
        .start_pu
        .map(|h| h - 0.5 * step)
        .filter(|&i| i > i_th + ms.tol_pu && i < ms.i_max_hi_pu);
    let (mut below, mut above) = (None, None);
    let mut i = hinted.unwrap_or(f64::NEG_INFINITY);
    let mut down = step;
    while i > i_th + ms.tol_pu {
        let e = eval(solve, p_min, tol, i, &mut log)?;
        if e.margin < 0.0 {
            below = Some(e);
            break;
        }
        above = Some(e);
        i -= down;
        down *= 2.0;
    }
    let mut below = match below {
        Some(b) => b,
        None => {
            let lo = eval(solve, p_min, tol, i_th, &mut log)?;
            if lo.margin >= 0.0 {
                return Ok(mono(
                    MonoStatus::NotNeeded,
                    None,
                    None,
                    Some(&lo.bound),
                    log,
                ));
            }
            lo
        }
    };
    // Upward on the grid; from a hint the steps double, since the crossing may be far.
    let mut up = step;
    let above = match above.take() {
        Some(a) => a,
        None => loop {
            let i = (below.i_max + up).min(ms.i_max_hi_pu);
            if hinted.is_some() {
                up *= 2.0;
            }
            let e = eval(solve, p_min, tol, i, &mut log)?;
            if e.margin >= 0.0 {
                break e;
            }
            let inactive = e.bound.i2_peak_pu < i - 1e-6;
            if inactive || i >= ms.i_max_hi_pu {
                return Ok(mono(
                    MonoStatus::NoneInRange,
                    None,
                    Some(i),
                    Some(&e.bound),
                    log,
                ));
            }
            below = e;
        },
    };
    let (found, i_dip) = refine(solve, p_min, tol, ms.tol_pu, (below, above), &mut log)?;
    Ok(mono(
        MonoStatus::Found,
        Some(found.i_max),
        Some(i_dip),
        Some(&found.bound),
        log,
    ))
}

/// Refines the crossing between `a` (dip) and `b` (no dip) to `tol`.
fn refine(
    solve: &mut Solve,
    p_min: &PMin,
    dip_tol_pu: f64,
    tol: f64,
    (a, b): (Eval, Eval),
    log: &mut Vec<(f64, f64)>,
) -> Result<(Eval, f64)> {
    let mut f = |i: f64| -> Result<(f64, Eval)> {
        let e = eval(solve, p_min, dip_tol_pu, i, log)?;
        Ok((e.margin, e))
    };
    let (lo, hi) = bracket_root(
        (a.i_max, a.margin, a),
        (b.i_max, b.margin, b),
        &within(tol),
        &mut f,
    )?;
    Ok((hi.2, lo.0))
}

/// One end of a bracket: `(x, f(x), what the caller keeps with it)`.
pub(crate) type End<T> = (f64, f64, T);

/// The root of a function known at a bracket's ends, `lo` where it is negative and `hi`
/// where it is ≥ 0: false position with the Illinois modification, safeguarded by a
/// bisection step whenever two steps have not halved the bracket (a function flat on one
/// side, like the no-dip margin, would otherwise creep). `trial(lo, hi, x)` turns the
/// proposed point `x` into the point evaluated, or `None` to stop ([`within`]: kept strictly
/// inside until the bracket is narrower than a tolerance). Returns the final bracket.
pub(crate) fn bracket_root<T>(
    mut lo: End<T>,
    mut hi: End<T>,
    trial: &dyn Fn(f64, f64, f64) -> Option<f64>,
    f: &mut dyn FnMut(f64) -> Result<(f64, T)>,
) -> Result<(End<T>, End<T>)> {
    let (mut flo, mut fhi) = (lo.1, hi.1);
    let mut side = 0i8;
    let mut widths = [f64::INFINITY; 2];
    loop {
        let width = hi.0 - lo.0;
        let secant = (lo.0 * fhi - hi.0 * flo) / (fhi - flo);
        let slow = width.abs() > 0.5 * widths[0];
        widths = [widths[1], width.abs()];
        let x = if secant.is_finite() && !slow {
            secant
        } else {
            lo.0 + 0.5 * width
        };
        let Some(x) = trial(lo.0, hi.0, x) else {
            break;
        };
        let (fx, t) = f(x)?;
        if fx >= 0.0 {
            hi = (x, fx, t);
            fhi = fx;
            if side == 1 {
                flo *= 0.5;
            }
            side = 1;
        } else {
            lo = (x, fx, t);
            flo = fx;
            if side == -1 {
                fhi *= 0.5;
            }
            side = -1;
        }
    }
    Ok((lo, hi))
}

/// The trial rule of a bracket refined to `tol`: `x` kept a tenth of `tol` inside the
/// bracket `(a, b)` (either order); `None` once `|b − a| ≤ tol`.
pub(crate) fn within(tol: f64) -> impl Fn(f64, f64, f64) -> Option<f64> {
    move |a, b, x| {
        let width = b - a;
        (width.abs() > tol).then(|| {
            let guard = 0.1 * tol * width.signum();
            if width > 0.0 {
                x.clamp(a + guard, b - guard)
            } else {
                x.clamp(b - guard, a + guard)
            }
        })
    }
}
