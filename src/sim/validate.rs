//! `gfmcheck validate`: the paper's validation table ("Minimum overload for monotonic P_poi
//! recovery") rerun on the open reference models. For each model, I_max is swept upwards
//! on a grid until the first run whose P_poi, read through the same first-order filter as
//! the bound, has no dip below P_pre inside the bound's Phase-2 window; the bracket is then
//! bisected. The bound's own figure is its *measured* I_mono ([`DipCurve::i_mono_measured`]):
//! the optimum read through the same filter at the same sample instants, same window and
//! the same dip tolerance, so both sides of the table use one criterion.
//!
//! Caveat, stated in every output: the bound is a frontier for voltage-tracking
//! controllers, not for every controller (one that gives up voltage stiffness can dip less),
//! so a model below it is a finding to explain, not an error. The models are
//! re-implementations from public specifications, not PNNL's compiled models; numbers differ
//! from the paper's where tuning and structure differ (docs/models.md).

use super::model::Model;
use super::{Record, SimSettings};
use crate::bound::BoundSettings;
use crate::conditions::TestConditions;
use crate::equivalent::{DipCurve, Reading};
use crate::error::{Error, Result};
use crate::mono::{MonoSettings, MonoStatus};
use crate::plant::Plant;
use crate::series::{excursion, low_pass};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;

/// The paper's table (base case −25°, SCR 3, X/R 6, L2 0.15 pu, P_pre 1, Q_pre 0, 1 ms
/// filter): the bound and the minimum overload of each PNNL model (pu).
pub const PAPER_BOUND_PU: f64 = 1.42;
/// The paper's figures per model kind.
pub const PAPER_MODELS_PU: [(&str, f64); 3] = [("droop", 1.5), ("hybrid", 1.53), ("vsm", 1.9)];

/// The paper's point observations on its base case (sec. "Results and Discussion"): model
/// kind, I_max (pu), and what the paper says of P_poi there.
pub const PAPER_POINTS: [(&str, f64, &str); 2] = [
    ("droop", 1.2, "dips to ≈ 0.8 pu"),
    (
        "vsm",
        1.4,
        "drops to ≈ 0.65 pu and is not back within 100 ms",
    ),
];

/// The caveat every output carries.
pub const CAVEAT: &str = "The bound is a frontier for voltage-tracking controllers, not a bound \
on every controller: one that gives up voltage stiffness can dip less. The models are open \
re-implementations of the public REGFM_A1/B1/C1 specifications, not PNNL's compiled models.";

/// Sweep settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidateSettings {
    /// First I_max of the grid (pu). Default 1.1.
    pub i_lo_pu: f64,
    /// Last I_max of the grid (pu). Default 3.0.
    pub i_hi_pu: f64,
    /// Grid step (pu). Default 0.05.
    pub i_step_pu: f64,
    /// Final bracket width (pu). Default 0.005.
    pub bracket_pu: f64,
    /// First-order filter of P_poi (ms); `None`: raw. Default 1 ms (the paper's).
    pub filter_ms: Option<f64>,
    /// Limits whose trajectories are kept for the plots and the CSV (pu).
    pub plot_i_max_pu: Vec<f64>,
    /// Recovery horizon: P_poi must be back up to `P_pre − settle_band_pu` by then (s).
    pub recovery_s: f64,
    /// Settling band for the recovery flag (pu). Default 0.02.
    pub settle_band_pu: f64,
    /// Time settings of each run.
    pub sim: SimSettings,
}

impl Default for ValidateSettings {
    fn default() -> Self {
        Self {
            i_lo_pu: 1.1,
            i_hi_pu: 3.0,
            i_step_pu: 0.05,
            bracket_pu: 0.005,
            filter_ms: Some(1.0),
            plot_i_max_pu: vec![1.2, 1.4, 1.6, 2.0],
            recovery_s: 0.1,
            settle_band_pu: 0.02,
            sim: SimSettings {
                duration_s: 0.45,
                ..SimSettings::default()
            },
        }
    }
}

impl ValidateSettings {
    /// Checks the sweep's ranges (the run settings are checked by the simulator).
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value, reason: &str| {
            Err(Error::Settings {
                field,
                value,
                reason: reason.into(),
            })
        };
        if !(self.i_lo_pu.is_finite() && self.i_lo_pu > 0.0) {
            return bad("i_lo_pu", self.i_lo_pu, "must be a number of pu > 0");
        }
        if !(self.i_hi_pu.is_finite() && self.i_hi_pu > self.i_lo_pu && self.i_hi_pu <= 10.0) {
            return bad(
                "i_hi_pu",
                self.i_hi_pu,
                "must be above `i_lo_pu` and at most 10 pu",
            );
        }
        if !(self.i_step_pu.is_finite() && self.i_step_pu >= 0.005 && self.i_step_pu <= 1.0) {
            return bad("i_step_pu", self.i_step_pu, "must be in [0.005, 1] pu");
        }
        if (self.i_hi_pu - self.i_lo_pu) / self.i_step_pu > 400.0 {
            return bad(
                "i_step_pu",
                self.i_step_pu,
                "gives more than 400 grid points; coarsen it",
            );
        }
        if !(self.bracket_pu.is_finite()
            && self.bracket_pu >= 1e-4
            && self.bracket_pu <= self.i_step_pu)
        {
            return bad(
                "bracket_pu",
                self.bracket_pu,
                "must be in [1e-4 pu, the grid step]",
            );
        }
        if self
            .filter_ms
            .is_some_and(|m| !(m.is_finite() && (0.0..=100.0).contains(&m)))
        {
            return bad(
                "filter_ms",
                self.filter_ms.unwrap_or(f64::NAN),
                "must be in [0, 100] ms",
            );
        }
        self.sim.validate()
    }
}

/// One run of one model.
#[derive(Debug, Clone, Serialize)]
pub struct ModelRun {
    /// The current limit (pu).
    pub i_max_pu: f64,
    /// `P_pre − min P_poi` over the window (pu, ≥ 0), read through the filter.
    pub dip_pu: Option<f64>,
    /// Whether P_poi recovers monotonically (dip within the bound's tolerance).
    pub monotonic: bool,
    /// Smallest P_poi from the window's start on, i.e. after the model's own geometric dip
    /// (pu, read through the filter); the largest after a positive jump. Unlike the dip it
    /// includes what follows the window: the figure the paper quotes ("A1 at 1.2 pu dips to
    /// ≈ 0.8").
    pub p_min_pu: Option<f64>,
    /// P_poi at the recovery horizon (pu).
    pub p_at_recovery_pu: Option<f64>,
    /// Whether P_poi is back up to at least `P_pre − band` at the recovery horizon.
    pub recovered: bool,
    /// Largest |i2| after the jump (pu).
    pub i2_max_pu: Option<f64>,
    /// Start of the Phase-2 window this run was read on (ms after the jump): the end of the
    /// model's own geometric dip, never before the bound's start.
    pub window_start_ms: Option<f64>,
    /// Why the run failed (it then counts as not monotonic).
    pub error: Option<String>,
}

/// A kept trajectory (ms after the jump, pu).
#[derive(Debug, Clone, Serialize)]
pub struct Trajectory {
    /// The current limit (pu).
    pub i_max_pu: f64,
    /// Time after the jump (ms).
    pub t_ms: Vec<f64>,
    /// P_poi through the filter (pu).
    pub p_poi_pu: Vec<f64>,
}

/// One model's row.
#[derive(Debug, Clone, Serialize)]
pub struct ModelResult {
    /// What was asked for (`droop`, `vsm`, `hybrid` or a file).
    pub model: String,
    /// The model's name.
    pub name: String,
    /// The smallest I_max with monotonic recovery (pu).
    pub i_mono_pu: Option<f64>,
    /// `(i_mono − bound)/bound·100` (%).
    pub gap_pct: Option<f64>,
    /// `found`, `none_in_range` (no monotonic run up to the grid's end) or `error`.
    pub status: String,
    /// The paper's figure for this kind (pu), when it has one.
    pub paper_i_mono_pu: Option<f64>,
    /// Every run, by current.
    pub runs: Vec<ModelRun>,
    /// What the reader of this row must know (a failed reference run).
    pub notes: Vec<String>,
    /// Trajectories for the plots.
    #[serde(skip)]
    pub trajectories: Vec<Trajectory>,
}

/// The whole table.
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    /// The conditions.
    pub conditions: TestConditions,
    /// The bound's I_mono as measured (through the filter, at the runs' samples) (pu).
    pub bound_i_mono_pu: Option<f64>,
    /// The bound's I_mono on its raw trajectory, eq. (Imono) (pu).
    pub bound_i_mono_raw_pu: Option<f64>,
    /// Status of the bound's measured search.
    pub bound_status: MonoStatus,
    /// The paper's bound (pu).
    pub paper_bound_pu: f64,
    /// The Phase-2 window used for every run (ms after the jump).
    pub window_ms: Option<(f64, f64)>,
    /// The filter (ms).
    pub filter_ms: Option<f64>,
    /// The dip tolerance (pu).
    pub dip_tol_pu: f64,
    /// Per model.
    pub models: Vec<ModelResult>,
    /// Findings and differences from the paper, in words.
    pub notes: Vec<String>,
    /// The caveat.
    pub caveat: &'static str,
}

/// What the criterion needs to read a run.
struct Reader {
    /// The bound's window (s after the jump).
    window_s: (f64, f64),
    /// The bound's t_lim (s after the jump): no window starts before it.
    t_lim_s: f64,
    /// The jump's opposing sign: a dip is below P_pre after a negative jump, above after a
    /// positive one.
    dir: f64,
    filter_ms: Option<f64>,
    dip_tol_pu: f64,
    /// The bound's allowance for the geometric dip's tail (s), as the optimum is read.
    geometric_tail_s: f64,
    recovery_s: f64,
    band_pu: f64,
}

impl Reader {
    /// Reads a run on the window that starts at the model's own geometric end, `geo` its
    /// time and depth (`None`: the bound's start, and no climb out of the dip exempt).
    fn read(
        &self,
        i_max_pu: f64,
        run: Result<(Plant, Record)>,
        geo: Option<(f64, f64)>,
    ) -> (ModelRun, Option<Trajectory>) {
        let (w0, w1) = self.window_s;
        let w0 = geo.map_or(w0, |g| g.0).max(self.t_lim_s).max(w0);
        let (_, rec) = match run {
            Ok(r) => r,
            Err(e) => {
                let failed = ModelRun {
                    i_max_pu,
                    dip_pu: None,
                    monotonic: false,
                    p_min_pu: None,
                    p_at_recovery_pu: None,
                    recovered: false,
                    i2_max_pu: None,
                    window_start_ms: None,
                    error: Some(e.to_string()),
                };
                return (failed, None);
            }
        };
        let mut p = rec.p_poi_pu.clone();
        if let Some(ms) = self.filter_ms.filter(|m| *m > 0.0) {
            low_pass(&rec.t_s, &mut p, ms * 1e-3);
        }
        let t0 = rec.t0_s;
        let after: Vec<(f64, f64)> = rec
            .t_s
            .iter()
            .map(|t| t - t0)
            .zip(p.iter().copied())
            .collect();
        let pre: Vec<f64> = after
            .iter()
            .filter(|(t, _)| *t < 0.0 && *t >= -0.1)
            .map(|x| x.1)
            .collect();
        let p_pre = pre.iter().sum::<f64>() / pre.len().max(1) as f64;
        let dir = self.dir;
        // The non-opposing extreme: the smallest P after a negative jump, the largest after a
        // positive one.
        let min_in = |a: f64, b: f64| {
            let inside = after.iter().filter(|(t, _)| *t >= a && *t <= b);
            crate::conditions::non_opposing_extreme(dir, inside.map(|x| x.1))
        };
        let window: Vec<(f64, f64)> = after
            .iter()
            .copied()
            .filter(|(t, _)| *t >= w0 && *t <= w1)
            .collect();
        let tail = crate::series::GeometricTail {
            start_s: w0,
            within_s: self.geometric_tail_s,
            depth_pu: geo.map_or(0.0, |g| g.1),
        };
        let p_min = crate::series::phase2_extreme(&window, p_pre, dir, tail, 0.0);
        let dip = (dir * (p_pre - p_min)).max(0.0);
        let at_rec = after
            .iter()
            .find(|(t, _)| *t >= self.recovery_s)
            .map(|x| x.1);
        let i2_max = rec
            .t_s
            .iter()
            .zip(&rec.i2_pu)
            .filter(|(t, _)| **t >= t0)
            .map(|x| *x.1)
            .fold(0.0, f64::max);
        let traj = Trajectory {
            i_max_pu,
            t_ms: after.iter().map(|x| x.0 * 1e3).collect(),
            p_poi_pu: p,
        };
        let run = ModelRun {
            i_max_pu,
            dip_pu: Some(dip),
            monotonic: dip <= self.dip_tol_pu,
            p_min_pu: Some(min_in(w0, f64::INFINITY)),
            p_at_recovery_pu: at_rec,
            recovered: at_rec.is_some_and(|x| dir * (x - p_pre) >= -self.band_pu),
            i2_max_pu: Some(i2_max),
            window_start_ms: Some(w0 * 1e3),
            error: None,
        };
        (run, Some(traj))
    }
}

/// Runs the table for `models` (name as asked, model) on `conditions`.
pub fn run(
    models: &[(String, Model)],
    conditions: &TestConditions,
    bound: &BoundSettings,
    mono: &MonoSettings,
    vs: &ValidateSettings,
) -> Result<Validation> {
    vs.validate()?;
    let plant = Plant::new(conditions)?;
    let s = &vs.sim;
    let (times, t0) = s.recorded_times();
    let curve = DipCurve::new(
        &plant,
        bound,
        Reading::new(vs.filter_ms, Arc::new(times), t0),
    );
    let measured = curve.i_mono_measured(mono)?;
    let raw = curve.i_mono(mono)?;
    let probe = measured.i_mono_pu.or(raw.i_mono_pu).unwrap_or(vs.i_hi_pu);
    let b = curve.solve(probe)?;
    // The window the optimum is read on: its start no earlier than the geometric dip's end
    // through the filter.
    let window_s = (
        b.window_start_s.max(curve.geometric_end_s()),
        b.window_end_s,
    );
    let t_lim_s = measured.t_lim_s.or(raw.t_lim_s).unwrap_or(0.0);
    let results: Vec<ModelResult> = models
        .par_iter()
        .map(|(asked, m)| {
            let reader = Reader {
                window_s,
                t_lim_s,
                dir: conditions.opposing_sign(),
                filter_ms: vs.filter_ms,
                dip_tol_pu: bound.dip_tol_pu,
                geometric_tail_s: bound.geometric_tail_s,
                recovery_s: vs.recovery_s,
                band_pu: vs.settle_band_pu,
            };
            sweep(asked, m, conditions, vs, &reader, measured.i_mono_pu)
        })
        .collect();
    let mut notes: Vec<String> = results.iter().flat_map(|r| r.notes.clone()).collect();
    for r in &results {
        if let (Some(i), Some(bnd)) = (r.i_mono_pu, measured.i_mono_pu) {
            if i < bnd - vs.bracket_pu {
                let over = r
                    .runs
                    .iter()
                    .find(|x| x.i_max_pu == i)
                    .and_then(|x| x.i2_max_pu)
                    .map_or(0.0, |m| (m - i).max(0.0));
                let why = if i + over >= bnd - vs.bracket_pu {
                    format!(
                        "its |i2| overshoots its limit by up to {over:.3} pu there (the LC filter's \
                         capacitor discharges when the limiter engages), so it briefly has the \
                         bound's current: not a counter-example"
                    )
                } else {
                    "the bound holds for voltage-tracking controllers only: this model gives up \
                     voltage stiffness (see its trajectories) — a finding to explain"
                        .into()
                };
                notes.push(format!(
                    "{} recovers monotonically at {i:.3} pu, below the bound's {bnd:.3} pu: {why}",
                    r.name
                ));
            }
        }
    }
    if is_paper_case(conditions) {
        notes.extend(results.iter().filter_map(paper_difference));
    } else {
        notes.push(
            "these conditions are not the paper's base case; its column is shown for reference only"
                .into(),
        );
    }
    Ok(Validation {
        conditions: conditions.clone(),
        bound_i_mono_pu: measured.i_mono_pu,
        bound_i_mono_raw_pu: raw.i_mono_pu,
        bound_status: measured.status,
        paper_bound_pu: PAPER_BOUND_PU,
        window_ms: Some((window_s.0 * 1e3, window_s.1 * 1e3)),
        filter_ms: vs.filter_ms,
        dip_tol_pu: bound.dip_tol_pu,
        models: results,
        notes,
        caveat: CAVEAT,
    })
}

/// A current limit no run reaches: the model's unlimited response.
const UNLIMITED_PU: f64 = 50.0;

/// End of a model's own geometric dip at `i_max_pu` (s after the jump), and its depth (pu):
/// when the same controller ([`Model::pinned_at`] `i_max_pu`) with its current clamp lifted,
/// read through the filter, is back at P_pre, and how far below it was until then. A source
/// behind a virtual impedance has a longer Proposition-1 dip than a stiff terminal (eq. vmeas
/// with `L2 + Xv` for L2, plus its inner loops); exempting exactly that, and nothing its
/// limiter causes, is the Phase-2 criterion applied to the model. `Ok(None)` when the
/// unlimited run does not recover; an error when it cannot run (the caller then reads on the
/// bound's window and says so).
pub fn geometric_dip(
    c: &TestConditions,
    m: &Model,
    i_max_pu: f64,
    vs: &ValidateSettings,
) -> Result<Option<(f64, f64)>> {
    let (_, rec) = m.pinned_at(i_max_pu).simulate(c, UNLIMITED_PU, &vs.sim)?;
    let mut p = rec.p_poi_pu.clone();
    if let Some(ms) = vs.filter_ms.filter(|m| *m > 0.0) {
        low_pass(&rec.t_s, &mut p, ms * 1e-3);
    }
    let Some(k0) = rec.t_s.iter().position(|t| *t >= rec.t0_s) else {
        return Ok(None);
    };
    let p_pre = p[k0.saturating_sub(1)];
    let dir = c.opposing_sign();
    Ok((k0..p.len())
        .find(|&k| dir * (p[k] - p_pre) >= 0.0)
        .map(|end| {
            let end_s = rec.t_s[end] - rec.t0_s;
            let depth = excursion(&rec.t_s, &p, p_pre, rec.t0_s, end_s, dir);
            (end_s, depth)
        }))
}

/// Gaps to the bound (percentage points) that differ from the paper's by more than this are
/// pointed out.
const GAP_DIFFERENCE_PTS: f64 = 10.0;

/// A note when a row's gap to the bound differs from the paper's by more than
/// [`GAP_DIFFERENCE_PTS`], or when the paper found a figure and we found none.
fn paper_difference(r: &ModelResult) -> Option<String> {
    let paper = r.paper_i_mono_pu?;
    let paper_gap = (paper - PAPER_BOUND_PU) / PAPER_BOUND_PU * 100.0;
    let ours = match (r.i_mono_pu, r.gap_pct) {
        (Some(i), Some(g)) if (g - paper_gap).abs() > GAP_DIFFERENCE_PTS => {
            format!("{i:.3} pu, {g:+.1} % from our bound")
        }
        (Some(_), _) => return None,
        (None, _) => format!("no monotonic run in the range ({})", r.status),
    };
    Some(format!(
        "{}: {ours}, where the paper's PNNL model needs {paper:.2} pu ({paper_gap:+.1} %); \
         docs/models.md says why the open re-implementation differs",
        r.name
    ))
}

/// Our run beside the paper's point observation for this model kind, if it has one and the
/// sweep ran that I_max.
fn paper_point_note(model: &Model, runs: &[ModelRun], recovery_s: f64) -> Option<String> {
    let &(_, i_max, theirs) = PAPER_POINTS.iter().find(|p| p.0 == model.kind)?;
    let run = runs.iter().find(|r| (r.i_max_pu - i_max).abs() < 1e-6)?;
    let ours = run.p_min_pu?;
    let back = if run.recovered {
        "is back"
    } else {
        "is not back"
    };
    Some(format!(
        "{} at {i_max} pu: P_poi dips to {ours:.3} pu and {back} within {} ms (P_poi {} pu \
         there); the paper's PNNL model {theirs}",
        model.name,
        recovery_s * 1e3,
        run.p_at_recovery_pu
            .map_or("—".into(), |p| format!("{p:.3}"))
    ))
}

/// One note per distinct failure of the unlimited reference run, with the limits it hit.
fn reference_notes(name: &str, mut failed: Vec<(f64, String)>) -> Vec<String> {
    failed.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.total_cmp(&b.0)));
    let mut notes: Vec<(String, Vec<String>)> = Vec::new();
    for (i, e) in failed {
        match notes.last_mut() {
            Some((last, at)) if *last == e => at.push(format!("{i:.3}")),
            _ => notes.push((e, vec![format!("{i:.3}")])),
        }
    }
    notes
        .into_iter()
        .map(|(e, at)| {
            format!(
                "{name}: its unlimited reference run failed at I_max {} pu ({e}), so its own \
                 geometric dip could not be exempted there and those runs were read on the \
                 bound's window (stricter)",
                at.join(", ")
            )
        })
        .collect()
}

fn is_paper_case(c: &TestConditions) -> bool {
    let base = TestConditions::new();
    (c.dtheta_rad - base.dtheta_rad).abs() < 1e-9
        && c.scr == base.scr
        && c.xr == base.xr
        && c.l2_pu == base.l2_pu
        && c.p_pre_pu == base.p_pre_pu
        && c.q_pre_pu == base.q_pre_pu
}

fn sweep(
    asked: &str,
    model: &Model,
    c: &TestConditions,
    vs: &ValidateSettings,
    reader: &Reader,
    bound_pu: Option<f64>,
) -> ModelResult {
    // The unlimited reference is one run unless a parameter follows I_max.
    let fixed = model.pinned_at(1.0) == model.pinned_at(2.0);
    let reference = |i: f64| geometric_dip(c, model, i, vs).map_err(|e| e.to_string());
    let shared = fixed.then(|| reference(1.0));
    let failed = std::cell::RefCell::new(Vec::new());
    let one = |i: f64| {
        let run = model.simulate(c, i, &vs.sim);
        let geo = match run {
            Ok(_) => shared.clone().unwrap_or_else(|| reference(i)),
            Err(_) => Ok(None),
        };
        let geo = geo.unwrap_or_else(|e| {
            failed.borrow_mut().push((i, e));
            None
        });
        reader.read(i, run, geo)
    };
    let mut runs = Vec::new();
    let mut trajectories = Vec::new();
    let mut keep = |run: ModelRun, traj: Option<Trajectory>, runs: &mut Vec<ModelRun>| {
        if let Some(t) = traj.filter(|t| {
            vs.plot_i_max_pu
                .iter()
                .any(|p| (p - t.i_max_pu).abs() < 1e-9)
        }) {
            trajectories.push(t);
        }
        runs.push(run);
    };
    let steps = ((vs.i_hi_pu - vs.i_lo_pu) / vs.i_step_pu).round() as usize;
    let mut bracket = None;
    let mut last_dip: Option<f64> = None;
    for k in 0..=steps {
        let i = vs.i_lo_pu + k as f64 * vs.i_step_pu;
        let (run, traj) = one(i);
        let ok = run.monotonic;
        keep(run, traj, &mut runs);
        if ok {
            bracket = Some((last_dip, i));
            break;
        }
        if runs.last().is_some_and(|r| r.error.is_none()) {
            last_dip = Some(i);
        }
    }
    let status;
    let i_mono = match bracket {
        Some((Some(mut lo), mut hi)) => {
            while hi - lo > vs.bracket_pu {
                let mid = 0.5 * (lo + hi);
                let (run, traj) = one(mid);
                let ok = run.monotonic;
                keep(run, traj, &mut runs);
                if ok {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            status = "found";
            Some(hi)
        }
        Some((None, hi)) => {
            status = "found";
            Some(hi)
        }
        None => {
            status = if runs.iter().all(|r| r.error.is_some()) {
                "error"
            } else {
                "none_in_range"
            };
            None
        }
    };
    for &p in &vs.plot_i_max_pu {
        if !runs.iter().any(|r| (r.i_max_pu - p).abs() < 1e-9) {
            let (run, traj) = one(p);
            keep(run, traj, &mut runs);
        }
    }
    runs.sort_by(|a, b| a.i_max_pu.total_cmp(&b.i_max_pu));
    let mut notes = reference_notes(&model.name, failed.into_inner());
    if is_paper_case(c) {
        notes.extend(paper_point_note(model, &runs, vs.recovery_s));
    }
    trajectories.sort_by(|a, b| a.i_max_pu.total_cmp(&b.i_max_pu));
    ModelResult {
        model: asked.to_string(),
        name: model.name.clone(),
        gap_pct: i_mono.zip(bound_pu).map(|(m, b)| (m - b) / b * 100.0),
        i_mono_pu: i_mono,
        status: status.into(),
        paper_i_mono_pu: PAPER_MODELS_PU
            .iter()
            .find(|(k, _)| *k == model.kind)
            .map(|x| x.1),
        runs,
        notes,
        trajectories,
    }
}

#[cfg(test)]
mod tests {
    use super::reference_notes;

    #[test]
    fn reference_failures_are_one_note_per_cause_with_their_limits() {
        let failed = vec![
            (1.3, "b".to_string()),
            (1.1, "a".to_string()),
            (1.2, "a".to_string()),
        ];
        let notes = reference_notes("m", failed);
        assert_eq!(notes.len(), 2);
        assert!(notes[0]
            .starts_with("m: its unlimited reference run failed at I_max 1.100, 1.200 pu (a)"));
        assert!(notes[1].contains("at I_max 1.300 pu (b)"));
        assert!(reference_notes("m", Vec::new()).is_empty());
    }
}
