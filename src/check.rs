//! `gfmcheck check`: one trace, its declared conditions and a rule pack in; a
//! [`CheckReport`] out. This module wires the stages (trace → mapping → measurements;
//! conditions → plant → bound and I_mono; measurements + bound + rules → verdict) and
//! computes the robustness of the class; it renders nothing (see [`crate::report`]).

use crate::bound::{self, BoundOutcome, BoundSettings, RefOrigin, WindowStart};
use crate::conditions::{PqReference, TestConditions};
use crate::dip::{proposition1, Dip};
use crate::error::{Error, Result};
use crate::ideal::IdealResponse;
use crate::mapping::{low_pass, MappingSpec, Measured};
use crate::measure::{measure, MeasureSpec, Measurements};
use crate::mono::{self, MonoSettings};
use crate::plant::Plant;
use crate::rules::{Context, CriterionResult, RulePack};
use crate::trace::{self, ReadOptions};
use crate::verdict::{classify, Class, Evidence, Verdict};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// JSON report schema version (bump on any key change).
pub const SCHEMA_VERSION: &str = "gfmcheck.report/1";

/// Top-level JSON keys scripts depend on (`docs/report-schema.md`).
pub const FIXED_KEYS: &[&str] = &[
    "class",
    "i_max_declared_pu",
    "i_mono_pu",
    "dip_measured_pu",
    "dip_bound_pu",
    "geometric_dip_predicted_pu",
    "geometric_dip_measured_pu",
    "p_pre_pu",
    "criteria",
    "robustness",
    "traceability",
    "schema_version",
];

/// Everything a check needs, resolved (file + flags + defaults).
#[derive(Debug, Clone)]
pub struct CheckInput {
    /// The trace file.
    pub trace_path: PathBuf,
    /// How to read it.
    pub read: ReadOptions,
    /// How to map it.
    pub mapping: MappingSpec,
    /// Declared test conditions.
    pub conditions: TestConditions,
    /// Bound settings (I_th and conventions).
    pub bound: BoundSettings,
    /// I_mono search settings.
    pub mono: MonoSettings,
    /// Declared terminal current capability I_max (pu).
    pub i_max_pu: f64,
    /// The rule pack.
    pub pack: RulePack,
    /// Where the pack came from (path or `builtin:<id>`).
    pub pack_source: String,
    /// Conditions file, when one was given (for traceability).
    pub conditions_path: Option<PathBuf>,
}

/// The bound at the declared I_max, as the report needs it.
#[derive(Debug, Clone, Serialize)]
pub struct BoundSummary {
    /// `solved` or `no_limiting_phase`.
    pub status: String,
    /// Clarabel status (`Solved`/`AlmostSolved`) when solved.
    pub solver_status: Option<String>,
    /// Interior-point iterations.
    pub iterations: Option<u32>,
    /// t_lim of the frozen response (s after the jump).
    pub t_lim_s: Option<f64>,
    /// P_poi(0−) of the declared conditions (pu).
    pub p_pre_pu: f64,
    /// P_min^ph2 at the declared I_max (pu).
    pub p_min_ph2_pu: Option<f64>,
    /// Window of P_min (s after the jump).
    pub window_s: (f64, f64),
    /// Notes of the bound.
    pub notes: Vec<String>,
}

/// One robustness variation and its outcome.
#[derive(Debug, Clone, Serialize)]
pub struct Variation {
    /// What was changed.
    pub variation: String,
    /// The class under it (or `inconclusive` with the error).
    pub class: Class,
    /// I_mono under it.
    pub i_mono_pu: Option<f64>,
}

/// How robust the class is.
#[derive(Debug, Clone, Serialize)]
pub struct Robustness {
    /// Whether every variation gives the same class.
    pub class_stable: bool,
    /// The variations.
    pub variations: Vec<Variation>,
}

/// What the report prints about where the numbers came from.
#[derive(Debug, Clone, Serialize)]
pub struct Traceability {
    /// gfmcheck version.
    pub gfmcheck_version: String,
    /// Git commit of the build (`unknown` outside a checkout).
    pub git_commit: String,
    /// Input files and their SHA-256.
    pub inputs: Vec<(String, String)>,
    /// Rule pack id.
    pub pack_id: String,
    /// Rule pack version.
    pub pack_version: String,
    /// Where the pack came from.
    pub pack_source: String,
    /// Solver status at the declared I_max.
    pub solver_status: Option<String>,
    /// Solver iterations at the declared I_max.
    pub solver_iterations: Option<u32>,
}

/// Series for the plots (trace time relative to the jump).
#[derive(Debug, Clone, Serialize)]
pub struct Series {
    /// Measured time after the jump (s).
    pub t_s: Vec<f64>,
    /// Measured P_poi (pu).
    pub p_poi_pu: Vec<f64>,
    /// Measured |i2| (pu).
    pub i2_pu: Vec<f64>,
    /// Bound trajectory time after the jump (s).
    pub bound_t_s: Vec<f64>,
    /// Bound P_poi (pu), shifted so that its P_pre equals the measured P_pre.
    pub bound_p_poi_pu: Vec<f64>,
    /// Bound |i2| (pu).
    pub bound_i2_pu: Vec<f64>,
}

/// The result of one check: the JSON report is this struct.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// Report schema.
    pub schema_version: &'static str,
    /// The class.
    pub class: Class,
    /// Why.
    pub reasons: Vec<String>,
    /// Declared I_max (pu).
    pub i_max_declared_pu: f64,
    /// I_mono for these conditions (pu).
    pub i_mono_pu: Option<f64>,
    /// Status of the I_mono search.
    pub i_mono_status: String,
    /// Measured Phase-2 dip (pu).
    pub dip_measured_pu: Option<f64>,
    /// Bound Phase-2 dip at the declared I_max (pu).
    pub dip_bound_pu: Option<f64>,
    /// Predicted geometric dip after the declared filter (pu).
    pub geometric_dip_predicted_pu: f64,
    /// Measured geometric dip (pu).
    pub geometric_dip_measured_pu: Option<f64>,
    /// Measured P_pre (pu).
    pub p_pre_pu: Option<f64>,
    /// Proposition 1 for the declared conditions (unfiltered, exact).
    pub proposition1: Dip,
    /// Criteria results.
    pub criteria: Vec<CriterionResult>,
    /// Robustness of the class.
    pub robustness: Robustness,
    /// Traceability.
    pub traceability: Traceability,
    /// The measurements (absent when inconclusive before measuring).
    pub measurements: Option<Measurements>,
    /// The bound at the declared I_max.
    pub bound: Option<BoundSummary>,
    /// Declared conditions.
    pub conditions: TestConditions,
    /// Bound conventions used.
    pub conventions: BoundSettings,
    /// Channel choices and conversions.
    pub provenance: Vec<String>,
    /// Trace warnings, then the pack's warnings about the declared test conditions.
    pub trace_warnings: Vec<String>,
    /// Plot series.
    #[serde(skip)]
    pub series: Option<Series>,
}

impl CheckReport {
    /// Process exit code: 0 compliant/physical limitation with no failed criterion; 1 a
    /// finding; 3 inconclusive.
    pub fn exit_code(&self) -> u8 {
        let failed = self
            .criteria
            .iter()
            .any(|c| c.result == crate::rules::Outcome::Fail);
        match self.class {
            Class::Inconclusive => 3,
            Class::Compliant | Class::PhysicalLimitation if !failed => 0,
            _ => 1,
        }
    }
}

/// SHA-256 of a file, hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::Digest;
    let bytes = trace::read_file(path)?;
    Ok(format!("{:x}", sha2::Sha256::digest(&bytes)))
}

struct BoundPart {
    summary: BoundSummary,
    dip_bound_pu: f64,
    mono: mono::Mono,
    trajectory: Vec<bound::trajectory::Sample>,
}

fn bound_part(
    plant: &Plant,
    s: &BoundSettings,
    ms: &MonoSettings,
    i_max: f64,
) -> Result<BoundPart> {
    let m = mono::search(plant, s, ms)?;
    let horizon = s.horizon();
    match bound::compute(plant, s, Some(i_max))? {
        BoundOutcome::NoLimitingPhase { .. } => {
            let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
            let start = 0.5 / plant.conditions.f_nom_hz;
            let summary = BoundSummary {
                status: "no_limiting_phase".into(),
                solver_status: None,
                iterations: None,
                t_lim_s: None,
                p_pre_pu: p_pre,
                p_min_ph2_pu: None,
                window_s: (start, horizon - s.window_tail_s),
                notes: vec!["the current never reaches I_th: no Phase 2, no bound dip".into()],
            };
            Ok(BoundPart {
                summary,
                dip_bound_pu: 0.0,
                mono: m,
                trajectory: Vec::new(),
            })
        }
        BoundOutcome::Limited(b) => {
            let summary = BoundSummary {
                status: "solved".into(),
                solver_status: Some(format!("{:?}", b.solver_status)),
                iterations: Some(b.iterations),
                t_lim_s: Some(b.t_lim_s),
                p_pre_pu: b.p_pre_pu,
                p_min_ph2_pu: Some(b.p_min_ph2_pu),
                window_s: (b.window_start_s, b.window_end_s),
                notes: b.notes.clone(),
            };
            Ok(BoundPart {
                dip_bound_pu: (b.p_pre_pu - b.p_min_ph2_pu).max(0.0),
                summary,
                mono: m,
                trajectory: b.trajectory.clone(),
            })
        }
    }
}

/// The bound's P_poi as the measurement sees it (s after the jump, pu): the trajectory (with
/// the pre-jump value before t = 0) resampled every 20 µs up to `t_end_s` and passed through
/// the trace's first-order filter; without a filter, the exact trajectory samples.
fn bound_p_seen(b: &BoundPart, filter_ms: Option<f64>, t_end_s: f64) -> (Vec<f64>, Vec<f64>) {
    let traj: Vec<(f64, f64)> = b
        .trajectory
        .iter()
        .filter(|x| x.phase > 0)
        .map(|x| (x.t_s, x.p_poi_pu))
        .collect();
    let Some(tau_s) = filter_ms.filter(|&m| m > 0.0).map(|m| m * 1e-3) else {
        return traj.into_iter().unzip();
    };
    let p_pre = b.summary.p_pre_pu;
    let (dt, t_start) = (20e-6, -10.0 * tau_s);
    let n = ((t_end_s - t_start) / dt).ceil().max(1.0) as usize + 1;
    let (mut t, mut p) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut j = 0;
    for k in 0..n {
        let tk = t_start + k as f64 * dt;
        while j + 1 < traj.len() && traj[j + 1].0 <= tk {
            j += 1;
        }
        let v = match (traj.get(j), traj.get(j + 1)) {
            _ if tk < 0.0 => p_pre,
            (Some(a), Some(c)) if c.0 > a.0 => {
                a.1 + (c.1 - a.1) * ((tk - a.0) / (c.0 - a.0)).min(1.0)
            }
            (Some(a), _) => a.1,
            (None, _) => p_pre,
        };
        t.push(tk);
        p.push(v);
    }
    low_pass(&t, &mut p, tau_s);
    (t, p)
}

/// The bound's Phase-2 dip as the measurement would see it: `P_pre − min` of
/// [`bound_p_seen`] over the same window. Without a filter, `P_pre − P_min^ph2`.
fn filtered_bound_dip(b: &BoundPart, filter_ms: Option<f64>) -> f64 {
    if filter_ms.is_none_or(|m| m <= 0.0) {
        return b.dip_bound_pu;
    }
    let (w0, w1) = b.summary.window_s;
    let (t, p) = bound_p_seen(b, filter_ms, w1);
    let p_min = t
        .iter()
        .zip(&p)
        .filter(|(&x, _)| x >= w0 && x <= w1)
        .map(|(_, &v)| v)
        .fold(f64::INFINITY, f64::min);
    (b.summary.p_pre_pu - p_min).max(0.0)
}

/// The non-opposing excursion of `p` below `p_pre` over `[t0, t0 + end_s]` (≥ 0).
fn excursion(time_s: &[f64], p: &[f64], p_pre: f64, t0: f64, end_s: f64, dir: f64) -> f64 {
    time_s
        .iter()
        .zip(p)
        .filter(|(&t, _)| t >= t0 && t <= t0 + end_s)
        .map(|(_, &v)| dir * (v - p_pre))
        .fold(0.0, f64::min)
        .abs()
}

/// Predicted non-opposing initial excursion on the trace's own samples, after the declared
/// filter: the frozen-voltage P_poi (eq. vmeas on the closed form) sampled where the trace is.
fn predicted_geometric(
    plant: &Plant,
    measured: &Measured,
    t0: f64,
    window_s: f64,
    filter_ms: Option<f64>,
) -> f64 {
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let dir = if plant.conditions.dtheta_rad < 0.0 {
        1.0
    } else {
        -1.0
    };
    let (t, mut p): (Vec<f64>, Vec<f64>) = measured
        .time_s
        .iter()
        .filter(|&&x| x >= t0 - 0.01 && x <= t0 + window_s)
        .map(|&x| {
            (
                x,
                if x < t0 {
                    p_pre
                } else {
                    ideal.powers_at(x - t0).p_poi_pu
                },
            )
        })
        .unzip();
    if let Some(ms) = filter_ms.filter(|&m| m > 0.0) {
        low_pass(&t, &mut p, ms * 1e-3);
    }
    t.iter()
        .zip(&p)
        .filter(|(&x, _)| x >= t0)
        .map(|(_, &v)| dir * (v - p_pre))
        .fold(0.0, f64::min)
        .abs()
}

/// When the frozen-voltage P_poi is back at P_pre (s after the jump): the end of the
/// Proposition-1 geometric dip; half a cycle when it does not return within a cycle.
fn geometric_end(plant: &Plant) -> f64 {
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let cycle = 1.0 / plant.conditions.f_nom_hz;
    bound::trajectory::recovery_time(&ideal, p_pre, cycle, &[]).unwrap_or(0.5 * cycle)
}

/// Runs one check.
pub fn run(input: &CheckInput) -> Result<CheckReport> {
    let file = input.trace_path.display().to_string();
    let tr = trace::read(&input.trace_path, &input.read)?;
    let overrides = input.pack.measurement_overrides(input.conditions.f_nom_hz);
    let mut mapping = input.mapping.clone();
    if mapping.filter_ms.is_none() {
        mapping.filter_ms = overrides.filter_tau_s.map(|t| t * 1e3);
    }
    let measured = mapping.apply(&file, &tr)?;
    let t0 = measured.jump_time_s.ok_or_else(|| {
        trace::TraceError::new(
            &file,
            None,
            "no jump instant",
            "declare [test] jump_time_s or --jump-time, or map an angle channel (--map angle=COL)",
        )
    })?;
    let plant = Plant::new(&input.conditions)?;
    let dip = proposition1(&plant);
    let c = &input.conditions;
    let s = input.bound.clone().validate()?;
    let mut inputs = vec![(file.clone(), sha256_file(&input.trace_path)?)];
    for f in tr.meta.files.iter().skip(1) {
        inputs.push((f.display().to_string(), sha256_file(f)?));
    }
    if let Some(c) = &input.conditions_path {
        inputs.push((c.display().to_string(), sha256_file(c)?));
    }
    let (bound, bound_error) = match bound_part(&plant, &s, &input.mono, input.i_max_pu) {
        Ok(b) => (Some(b), None),
        Err(e @ Error::Solver { .. }) => (None, Some(e.to_string())),
        Err(e) => return Err(e),
    };
    let mut bound = bound;
    if let Some(b) = bound.as_mut() {
        b.dip_bound_pu = filtered_bound_dip(b, mapping.filter_ms);
    }
    let window = bound.as_ref().map_or(
        (
            0.5 / input.conditions.f_nom_hz,
            s.horizon() - s.window_tail_s,
        ),
        |b| b.summary.window_s,
    );
    let spec = spec_for(input, &input.conditions, s.i_th_pu, window);
    let m = measure(
        &measured.time_s,
        &measured.p_poi_pu,
        &measured.i2_pu,
        t0,
        &spec,
    );
    // The geometric dip lasts until the frozen-voltage P_poi is back at P_pre, and no longer
    // than the measured limiter engagement (after it, the excursion is Phase 2's).
    let geometric_end_s = geometric_end(&plant);
    let geo_window = geometric_end_s.min(
        m.as_ref()
            .ok()
            .and_then(|m| m.t_lim_s)
            .unwrap_or(f64::INFINITY),
    );
    let dir = if input.conditions.dtheta_rad < 0.0 {
        1.0
    } else {
        -1.0
    };
    let geometric_predicted =
        predicted_geometric(&plant, &measured, t0, geo_window, mapping.filter_ms);
    let traceability = Traceability {
        gfmcheck_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: option_env!("GFMCHECK_GIT_COMMIT")
            .unwrap_or("unknown")
            .into(),
        inputs,
        pack_id: input.pack.id().into(),
        pack_version: input.pack.version().into(),
        pack_source: input.pack_source.clone(),
        solver_status: bound.as_ref().and_then(|b| b.summary.solver_status.clone()),
        solver_iterations: bound.as_ref().and_then(|b| b.summary.iterations),
    };
    let mut report = CheckReport {
        schema_version: SCHEMA_VERSION,
        class: Class::Inconclusive,
        reasons: Vec::new(),
        i_max_declared_pu: input.i_max_pu,
        i_mono_pu: bound.as_ref().and_then(|b| b.mono.i_mono_pu),
        i_mono_status: bound
            .as_ref()
            .map_or("unsolved".into(), |b| b.mono.status.as_str().into()),
        dip_measured_pu: None,
        dip_bound_pu: bound.as_ref().map(|b| b.dip_bound_pu),
        geometric_dip_predicted_pu: geometric_predicted,
        geometric_dip_measured_pu: None,
        p_pre_pu: None,
        proposition1: dip,
        criteria: Vec::new(),
        robustness: Robustness {
            class_stable: true,
            variations: Vec::new(),
        },
        traceability,
        measurements: None,
        bound: bound.as_ref().map(|b| b.summary.clone()),
        conditions: input.conditions.clone(),
        conventions: s.clone(),
        provenance: measured.provenance.clone(),
        trace_warnings: tr
            .meta
            .warnings
            .iter()
            .cloned()
            .chain(
                input
                    .pack
                    .condition_issues(
                        c.f_nom_hz,
                        Some(c.scr),
                        Some(c.xr),
                        c.p_pre_pu,
                        c.dtheta_rad.to_degrees(),
                    )
                    .into_iter()
                    .map(|w| format!("test conditions vs pack '{}': {w}", input.pack.id())),
            )
            .collect(),
        series: None,
    };
    let m = match m {
        Ok(m) => m,
        Err(e) => {
            report
                .reasons
                .push(format!("measurements could not be made: {e}"));
            return Ok(report);
        }
    };
    let current_limited =
        input
            .pack
            .current_limited(&m, input.i_max_pu, &measured.time_s, &measured.i2_pu);
    let ctx = Context {
        m: &m,
        dtheta_deg: input.conditions.dtheta_rad.to_degrees(),
        p_pre_pu: input.conditions.p_pre_pu,
        current_limited,
        f_nom_hz: input.conditions.f_nom_hz,
        i_max_declared_pu: input.i_max_pu,
        dip_bound_pu: bound.as_ref().map(|b| b.dip_bound_pu),
        geometric_dip_predicted_pu: geometric_predicted,
        scr: Some(input.conditions.scr),
        time_s: &measured.time_s,
        p_poi_pu: &measured.p_poi_pu,
        i2_pu: &measured.i2_pu,
    };
    let criteria = input.pack.evaluate(&ctx);
    let geometric_measured = excursion(
        &measured.time_s,
        &measured.p_poi_pu,
        m.p_pre_pu,
        t0,
        geo_window,
        dir,
    );
    let geometric = (geometric_predicted, geometric_measured, geometric_end_s);
    let evidence = evidence(
        &m,
        &measured,
        t0,
        &spec,
        bound.as_ref(),
        input,
        geometric,
        &s,
    );
    let verdict = classify(&evidence, &criteria, bound_error.as_deref());
    report.robustness = robustness(
        input,
        &evidence,
        &criteria,
        &verdict,
        &measured,
        (t0, mapping.filter_ms),
    );
    report.class = verdict.class;
    report.reasons = verdict.reasons;
    report.dip_measured_pu = Some(m.dip_window_pu);
    report.geometric_dip_measured_pu = Some(geometric_measured);
    report.p_pre_pu = Some(m.p_pre_pu);
    report.criteria = criteria;
    report.series = Some(series(
        &measured,
        t0,
        bound.as_ref(),
        m.p_pre_pu,
        mapping.filter_ms,
    ));
    report.measurements = Some(m);
    Ok(report)
}

/// The measurement spec: defaults, the bound's window, then the pack's overrides.
fn spec_for(
    input: &CheckInput,
    c: &TestConditions,
    i_th_pu: f64,
    window: (f64, f64),
) -> MeasureSpec {
    let mut spec = MeasureSpec::new(c.dtheta_rad, c.f_nom_hz, i_th_pu, window.0, window.1);
    input
        .pack
        .measurement_overrides(c.f_nom_hz)
        .apply(&mut spec);
    spec
}

#[allow(clippy::too_many_arguments)]
fn evidence(
    m: &Measurements,
    measured: &Measured,
    t0: f64,
    spec: &MeasureSpec,
    bound: Option<&BoundPart>,
    input: &CheckInput,
    geometric: (f64, f64, f64),
    s: &BoundSettings,
) -> Evidence {
    let (geometric_predicted, geometric_measured, geometric_end_s) = geometric;
    let dir = if input.conditions.dtheta_rad < 0.0 {
        1.0
    } else {
        -1.0
    };
    let late_start = t0 + spec.initial_window_s.max(geometric_end_s);
    let late_end = t0 + spec.window_end_s;
    let late = measured
        .time_s
        .iter()
        .zip(&measured.p_poi_pu)
        .filter(|(&t, _)| t > late_start && t <= late_end)
        .map(|(_, &p)| dir * (p - m.p_pre_pu))
        .fold(0.0, f64::min)
        .abs();
    let pre: Vec<f64> = measured
        .time_s
        .iter()
        .zip(&measured.p_poi_pu)
        .filter(|(&t, _)| t < t0 && t >= t0 - spec.pre_window_s)
        .map(|(_, &p)| p)
        .collect();
    let ripple = pre.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - pre.iter().copied().fold(f64::INFINITY, f64::min);
    Evidence {
        i_max_declared_pu: input.i_max_pu,
        i_mono_pu: bound.and_then(|b| b.mono.i_mono_pu),
        i_mono_status: bound.map_or("unsolved".into(), |b| b.mono.status.as_str().into()),
        dip_measured_pu: m.dip_window_pu,
        dip_bound_pu: bound.map(|b| b.dip_bound_pu),
        limiting_phase: bound.is_some_and(|b| b.summary.status == "solved"),
        geometric_dip_predicted_pu: geometric_predicted,
        geometric_dip_measured_pu: geometric_measured,
        late_non_opposing_pu: late,
        i2_max_pu: m.i2_max_pu,
        settles: m.settling_time_s.is_some() && m.returns,
        momentary_cessation: m.momentary_cessation,
        noise_pu: s.dip_tol_pu.max(ripple.max(0.0)),
        tol_rel: input.pack.tolerance_rel(),
        i_tol_rel: 0.02,
    }
}

fn series(
    measured: &Measured,
    t0: f64,
    bound: Option<&BoundPart>,
    p_pre_measured: f64,
    filter_ms: Option<f64>,
) -> Series {
    let shift = bound.map_or(0.0, |b| p_pre_measured - b.summary.p_pre_pu);
    let traj = bound.map(|b| b.trajectory.as_slice()).unwrap_or(&[]);
    let horizon = traj.last().map_or(0.0, |x| x.t_s);
    let (bt, bp) = bound
        .map(|b| bound_p_seen(b, filter_ms, horizon))
        .unwrap_or_default();
    let i_at = |t: f64| {
        let k = traj
            .partition_point(|x| x.t_s <= t)
            .min(traj.len().saturating_sub(1));
        traj.get(k).map_or(0.0, |x| x.i2_mag_pu)
    };
    Series {
        t_s: measured.time_s.iter().map(|t| t - t0).collect(),
        p_poi_pu: measured.p_poi_pu.clone(),
        i2_pu: measured.i2_pu.clone(),
        bound_i2_pu: bt
            .iter()
            .map(|&t| {
                if t < 0.0 {
                    traj.first().map_or(0.0, |x| x.i2_mag_pu)
                } else {
                    i_at(t)
                }
            })
            .collect(),
        bound_p_poi_pu: bp.iter().map(|p| p + shift).collect(),
        bound_t_s: bt,
    }
}

/// Recomputes the bound with SCR ±10 % and each open convention flipped, and re-classifies
/// with the same measurements and criteria.
fn robustness(
    input: &CheckInput,
    base: &Evidence,
    criteria: &[CriterionResult],
    verdict: &Verdict,
    measured: &Measured,
    (t0, filter_ms): (f64, Option<f64>),
) -> Robustness {
    let mut cases: Vec<(String, TestConditions, BoundSettings)> = Vec::new();
    for f in [0.9, 1.1] {
        let mut c = input.conditions.clone();
        c.scr *= f;
        cases.push((format!("SCR × {f}"), c, input.bound.clone()));
    }
    for r in [PqReference::Poi, PqReference::Grid, PqReference::Terminal] {
        if r != input.conditions.pq_ref {
            let mut c = input.conditions.clone();
            c.pq_ref = r;
            cases.push((
                format!("pq-ref {}", format!("{r:?}").to_lowercase()),
                c,
                input.bound.clone(),
            ));
        }
    }
    let mut s = input.bound.clone();
    s.rate_anchor = !s.rate_anchor;
    cases.push((
        format!("rate-anchor {}", if s.rate_anchor { "on" } else { "off" }),
        input.conditions.clone(),
        s,
    ));
    for w in [
        WindowStart::Tlim,
        WindowStart::Recovery,
        WindowStart::IdealRecovery,
    ] {
        if w != input.bound.window_start {
            let mut s = input.bound.clone();
            s.window_start = w;
            cases.push((
                format!("window-start {}", format!("{w:?}").to_lowercase()),
                input.conditions.clone(),
                s,
            ));
        }
    }
    let mut s = input.bound.clone();
    s.ref_origin = if s.ref_origin == RefOrigin::Tlim {
        RefOrigin::Jump
    } else {
        RefOrigin::Tlim
    };
    cases.push((
        format!(
            "ref-origin {}",
            format!("{:?}", s.ref_origin).to_lowercase()
        ),
        input.conditions.clone(),
        s,
    ));
    let variations: Vec<Variation> = cases
        .into_iter()
        .map(|(name, c, s)| {
            let outcome =
                Plant::new(&c).and_then(|p| bound_part(&p, &s, &input.mono, input.i_max_pu));
            match outcome {
                Ok(b) => {
                    let mut e = base.clone();
                    let spec = spec_for(input, &c, s.i_th_pu, b.summary.window_s);
                    if let Ok(m) = measure(
                        &measured.time_s,
                        &measured.p_poi_pu,
                        &measured.i2_pu,
                        t0,
                        &spec,
                    ) {
                        e.dip_measured_pu = m.dip_window_pu;
                    }
                    e.i_mono_pu = b.mono.i_mono_pu;
                    e.i_mono_status = b.mono.status.as_str().into();
                    e.dip_bound_pu = Some(filtered_bound_dip(&b, filter_ms));
                    e.limiting_phase = b.summary.status == "solved";
                    Variation {
                        variation: name,
                        class: classify(&e, criteria, None).class,
                        i_mono_pu: b.mono.i_mono_pu,
                    }
                }
                Err(_) => Variation {
                    variation: name,
                    class: Class::Inconclusive,
                    i_mono_pu: None,
                },
            }
        })
        .collect();
    Robustness {
        class_stable: variations.iter().all(|v| v.class == verdict.class),
        variations,
    }
}
