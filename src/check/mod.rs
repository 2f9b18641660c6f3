//! `gfmcheck check`: one trace, its declared conditions and a rule pack in; a
//! [`CheckReport`] out. This module wires the stages (trace → mapping → measurements;
//! conditions → plant → bound and I_mono; measurements + bound + rules → verdict) and
//! computes the robustness of the class; it renders nothing (see [`crate::report`]).

mod geometric;
mod optimum;
mod outcome;
mod robustness;

pub use outcome::*;

use crate::bound::{self, solve::SolveStatus, BoundOutcome, BoundSettings, RefOrigin, WindowStart};
use crate::conditions::{PqReference, TestConditions};
use crate::declaration::Declaration;
use crate::dip::{proposition1, Dip};
use crate::error::{Error, InputError, Location, Result};
use crate::ideal::IdealResponse;
use crate::mapping::{MappingSpec, Measured};
use crate::measure::{measure, MeasureSpec, Measurements};
use crate::mono::{self, MonoSettings, MonoStatus};
use crate::plant::Plant;
use crate::rules::{Context, CriterionResult, RulePack};
use crate::series::{excursion, low_pass};
use crate::trace::{self, ReadOptions};
use crate::verdict::{classify, Class, Evidence, Verdict};
use geometric::*;
use optimum::*;
pub use robustness::VariationKind;
use robustness::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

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

/// What the user asked for: the trace, the conditions file, the flags (the same
/// [`Declaration`] type as the file), the pack and the search settings.
#[derive(Debug, Clone, Default)]
pub struct CheckRequest {
    /// The trace file.
    pub trace_path: PathBuf,
    /// The conditions file, if any.
    pub conditions_path: Option<PathBuf>,
    /// Settings given as flags: they override the file.
    pub flags: Declaration,
    /// Rule pack: a path, else a built-in id; `None` is [`crate::rules::DEFAULT_PACK`].
    pub rules: Option<String>,
    /// I_mono search settings.
    pub mono: MonoSettings,
}

impl CheckInput {
    /// Resolves a request: defaults, then the conditions file, then the flags; loads the pack.
    /// Errors: an unreadable or invalid conditions file or pack, or no declared I_max.
    pub fn resolve(req: CheckRequest) -> Result<CheckInput> {
        let file = match &req.conditions_path {
            Some(p) => {
                let name = p.display().to_string();
                let bytes = trace::read_file(p)?;
                let text = String::from_utf8(bytes).map_err(|e| {
                    InputError::new(
                        &name,
                        Some(Location::Byte(e.utf8_error().valid_up_to() as u64)),
                        "not UTF-8 text",
                        "a conditions file is TOML text in UTF-8",
                    )
                })?;
                Declaration::parse(&name, &text)?
            }
            None => Declaration::default(),
        };
        let r = Declaration::resolve([&file, &req.flags]);
        let i_max_pu = req
            .flags
            .test
            .i_max_pu
            .or(file.test.i_max_pu)
            .ok_or_else(|| {
                InputError::new(
                    req.conditions_path
                        .as_ref()
                        .map_or("(no conditions file)".into(), |p| p.display().to_string())
                        .as_str(),
                    None,
                    "no declared I_max",
                    "declare it: `i_max_pu` (in the conditions file: [test] i_max_pu)",
                )
                .at_key("test.i_max_pu")
            })?;
        let arg = req
            .rules
            .unwrap_or_else(|| crate::rules::DEFAULT_PACK.to_string());
        let pack = RulePack::resolve(&arg)?;
        let pack_source = if Path::new(&arg).is_file() {
            arg
        } else {
            format!("builtin:{}", pack.id())
        };
        Ok(CheckInput {
            trace_path: req.trace_path,
            read: r.read,
            mapping: r.mapping,
            conditions: r.conditions,
            bound: r.bound,
            mono: req.mono,
            i_max_pu,
            pack,
            pack_source,
            conditions_path: req.conditions_path,
        })
    }
}

/// SHA-256 of a file, hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::Digest;
    let bytes = trace::read_file(path)?;
    Ok(format!("{:x}", sha2::Sha256::digest(&bytes)))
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
        InputError::new(
            &file,
            None,
            "no jump instant",
            "declare `jump_time_s` ([test] jump_time_s), or map an angle channel (`map` angle=COL)",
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
        solver_status: bound.as_ref().and_then(|b| b.summary.solver_status),
        solver_iterations: bound.as_ref().and_then(|b| b.summary.iterations),
    };
    let mut report = CheckReport {
        schema_version: SCHEMA_VERSION,
        class: Class::Inconclusive,
        reasons: Vec::new(),
        i_max_declared_pu: input.i_max_pu,
        i_mono_pu: bound.as_ref().and_then(|b| b.mono.i_mono_pu),
        i_mono_status: bound.as_ref().map(|b| b.mono.status),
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
        i_mono_status: bound.map(|b| b.mono.status),
        dip_measured_pu: m.dip_window_pu,
        dip_bound_pu: bound.map(|b| b.dip_bound_pu),
        limiting_phase: bound.is_some_and(|b| b.summary.status == BoundStatus::Solved),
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
