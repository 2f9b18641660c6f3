//! `gfmcheck check`: one trace, its declared conditions and a rule pack in; a
//! [`CheckReport`] out. [`run`] is the pipeline as a list of named stages: read and map the
//! trace; take the operating point; solve the optimum read like the trace; measure; predict
//! the geometric dip; cross-check the declaration; evaluate the pack; find the equivalent
//! current; classify; study the robustness. It renders nothing (see [`crate::report`]).

mod angle;
mod consistency;
mod conventions;
mod declared;
mod grid;
mod optimum;
mod outcome;
mod phase1;
mod robustness;
mod source;

pub use consistency::{Consistency, CrossCheck, CrossOutcome};
pub use outcome::*;

use crate::bound::{self, cache::BoundCache, solve::SolveStatus, BoundSettings};
use crate::conditions::{MeasurementPoint, PqReference, TestConditions};
use crate::declaration::Declaration;
use crate::dip::{proposition1, Dip};
use crate::equivalent::{CurvePoint, DipCurve, Equivalent, Reading};
use crate::error::{Error, InputError, Location, Result};
use crate::geometric::*;
use crate::ideal::IdealResponse;
use crate::mapping::{MappingSpec, Measured};
use crate::measure::{measure, MeasureSpec, Measurements, DEFAULT_PRE_WINDOW_S};
use crate::mono::{self, MonoSettings, MonoStatus};
use crate::numfmt::short;
use crate::plant::Plant;
use crate::rules::{Context, CriterionResult, RulePack};
use crate::series::{excursion, idx_at, ripple};
use crate::trace::{self, ReadOptions};
pub use crate::variation::VariationKind;
use crate::verdict::{classify, Class, Evidence, Finding, Verdict};
use optimum::*;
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
    /// The conditions files read, in the order applied, each with the SHA-256 of the bytes
    /// that were parsed (for traceability).
    pub conditions_files: Vec<(PathBuf, String)>,
    /// The unit's envelope parameters (flags over the file).
    pub unit: crate::declaration::UnitSection,
    /// Where the trace was measured, when declared (flags over the file).
    pub measurement_point: Option<crate::conditions::MeasurementPoint>,
}

/// What the user asked for: the trace, the conditions file, the flags (the same
/// [`Declaration`] type as the file), the pack and the search settings.
#[derive(Debug, Clone, Default)]
pub struct CheckRequest {
    /// The trace file.
    pub trace_path: PathBuf,
    /// Shared conditions files (a plant's defaults), applied in order before
    /// `conditions_path`.
    pub defaults_paths: Vec<PathBuf>,
    /// The conditions file, if any.
    pub conditions_path: Option<PathBuf>,
    /// Declarations written inline (a campaign manifest's group and test tables), applied in
    /// order after the files and before the flags.
    pub inline: Vec<Declaration>,
    /// Settings given as flags: they override the files and the inline declarations.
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
        let mut conditions_files = Vec::new();
        let mut layers = Vec::new();
        let mut texts = Vec::new();
        for p in req.defaults_paths.iter().chain(&req.conditions_path) {
            let (decl, sha256, text) = load_conditions(p)?;
            conditions_files.push((p.clone(), sha256));
            texts.push(declared::DeclaredFile {
                name: p.display().to_string(),
                text,
            });
            layers.push(decl);
        }
        layers.extend(req.inline.iter().cloned());
        layers.push(req.flags.clone());
        let r = Declaration::resolve(&layers);
        r.mapping.check_ranges()?;
        // A value out of range is shown where it was declared: the file's key and line.
        let placed = |e| declared::place(e, &layers, &texts, declared::declares_invalid);
        r.conditions.clone().validate().map_err(placed)?;
        r.bound.clone().validate().map_err(placed)?;
        // The last layer that declares a value wins, as in `Declaration::resolve`.
        let last = |f: &dyn Fn(&Declaration) -> Option<f64>| layers.iter().rev().find_map(f);
        let i_max_pu = last(&|d| d.test.i_max_pu).ok_or_else(|| {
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
        if !(i_max_pu.is_finite() && i_max_pu > 0.0 && i_max_pu <= mono::MAX_I_MAX_HI_PU) {
            let e = Error::Conditions {
                field: "i_max_pu",
                value: i_max_pu,
                reason: format!(
                    "the declared current limit must be a finite number in (0, {}] pu",
                    mono::MAX_I_MAX_HI_PU
                ),
            };
            return Err(declared::place(e, &layers, &texts, |d, _| {
                d.test.i_max_pu.is_some()
            }));
        }
        if r.bound.i_th_pu > i_max_pu {
            let e = Error::Settings {
                field: "i_th_pu",
                value: r.bound.i_th_pu,
                reason: format!(
                    "the limiter engagement threshold must not exceed the declared I_max = \
                     {i_max_pu} pu (the limiter engages at its limit at the latest; declare \
                     `i_th_pu` at most I_max)"
                ),
            };
            return Err(declared::place(e, &layers, &texts, |d, _| {
                d.test.i_th_pu.is_some()
            }));
        }
        req.mono.validate(r.bound.i_th_pu)?;
        if req.mono.i_max_hi_pu < i_max_pu {
            return Err(Error::Settings {
                field: "i_max_hi_pu",
                value: req.mono.i_max_hi_pu,
                reason: format!(
                    "must be at least the declared I_max = {i_max_pu} pu: the I_mono search \
                     has to cover the declared limit to say whether it is enough"
                ),
            });
        }
        let arg = req
            .rules
            .unwrap_or_else(|| crate::rules::DEFAULT_PACK.to_string());
        let pack = RulePack::resolve(&arg)?;
        let pack_source = if Path::new(&arg).exists() {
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
            conditions_files,
            unit: layers.iter().rev().fold(
                Default::default(),
                |u: crate::declaration::UnitSection, d| u.or(d.unit),
            ),
            measurement_point: layers.iter().rev().find_map(|d| d.test.measurement_point),
        })
    }
}

/// Reads and parses one conditions file; returns it with the SHA-256 of its bytes and its
/// text.
fn load_conditions(p: &Path) -> Result<(Declaration, String, String)> {
    let name = p.display().to_string();
    let loaded = trace::source::load(p)?;
    let text = String::from_utf8(loaded.bytes).map_err(|e| {
        InputError::new(
            &name,
            Some(Location::Byte(e.utf8_error().valid_up_to() as u64)),
            "not UTF-8 text",
            "a conditions file is TOML text in UTF-8",
        )
    })?;
    // `load` hashes, so the hash is always there.
    Ok((
        Declaration::parse(&name, &text)?,
        loaded.sha256.unwrap_or_default(),
        text,
    ))
}

/// Grid of the declared case's I_eq inversion (pu; see [`DipCurve::equivalent`]): linear
/// interpolation in a 5e-3 pu cell is within 1e-4 pu of the root on the paper's case, two
/// hundred times finer than the 0.02 pu the classes compare I_eq with.
const EQUIVALENT_GRID_PU: f64 = 5e-3;

/// Runs one check.
pub fn run(input: &CheckInput) -> Result<CheckReport> {
    run_sharing(input, &BoundCache::new())
}

/// Runs one check with its OCP solves served by (and added to) `store`, shared with other
/// checks (a campaign): the report is the same as [`run`]'s, bit for bit.
pub fn run_sharing(input: &CheckInput, store: &BoundCache) -> Result<CheckReport> {
    let start = std::time::Instant::now();
    let (tr, mapping, mut measured, t0) = read_and_map(input)?;
    let read_s = start.elapsed().as_secs_f64();
    let bound_start = std::time::Instant::now();
    let inputs = hashes(input, &tr);
    let declared = Plant::new(&input.conditions)?;
    let (conditions, operating_point) = operating_point(input, &measured, t0);
    let plant = Plant::new(&conditions)?;
    let s = input.bound.clone().validate()?;
    // The trace's filter, whoever applied it: gfmcheck (filter_ms), or the vendor
    // (vendor_filtered, with filter_ms declaring its τ). Predictions go through the same one.
    let reading = Reading::new(
        mapping.filter_ms.filter(|&m| m > 0.0),
        measured.time_s.clone(),
        t0,
    );
    let filter_ms = reading.filter_ms();
    let curve = DipCurve::new(&plant, &s, reading.clone()).sharing(store);
    let (opt, bound_error) = match optimum(
        &curve,
        &plant,
        &s,
        &input.mono,
        input.i_max_pu,
        Searches::Both,
    ) {
        Ok(o) => (Some(o), None),
        Err(e @ Error::Solver { .. }) => (None, Some(e.to_string())),
        Err(e) => return Err(e),
    };
    let mut bound_s = bound_start.elapsed().as_secs_f64();
    let window = opt.as_ref().map_or(
        (0.5 / conditions.f_nom_hz, s.horizon() - s.window_tail_s),
        |o| o.summary.window_s,
    );
    // The jump angle first: when the POI voltage confirms Δθ and the conditions declare no
    // source reactance, one that explains Phase 1 is inferred and used (`source`).
    let tols = input.pack.consistency();
    let voltage_angle = consistency::jump_angle(&measured, t0, &conditions, &tols);
    let grid_impedance = match input.measurement_point {
        None | Some(MeasurementPoint::Poi) => {
            consistency::grid_impedance(&measured, t0, &declared, &tols)
        }
        Some(p) => consistency::grid_impedance_elsewhere(p),
    };
    measured.v_alpha_beta = None;
    measured.i_alpha_beta = None;
    let overrides = input.pack.measurement_overrides(conditions.f_nom_hz);
    let pre_window_s = overrides.pre_window_s.unwrap_or(DEFAULT_PRE_WINDOW_S);
    let noise = noise_pu(&measured, t0, pre_window_s, s.dip_tol_pu);
    let emt_delay_s = overrides.emt_delay_s.unwrap_or(0.0);
    // Phase 1 is read and predicted from the sample where P_poi steps when the jump is
    // declared a sample or two off it: the reading moves 2.5° per 50 µs (`source`).
    let t0_step = source::jump_instant(&measured, t0);
    let (conditions, source_fit, jump_angle) = source::infer(
        conditions,
        &measured,
        t0_step,
        voltage_angle,
        &source::Setting {
            i_th_pu: s.i_th_pu,
            filter_ms,
            current_filter_ms: mapping.current_filter_ms(),
            noise_pu: noise,
            tols: &tols,
            windows_s: (pre_window_s, window.1),
            emt_delay_s,
        },
    );
    let (geo_plant, window, geo_depth) = trace_window(
        &conditions,
        &plant,
        &measured.time_s,
        (t0, filter_ms),
        window,
    )?;
    let spec = spec_for(input, &conditions, s.i_th_pu, window, geo_depth);
    let m = measure(
        &measured.time_s,
        &measured.p_poi_pu,
        measured.i2_pu.as_deref(),
        t0,
        &spec,
    );
    // The geometric dip lasts until the frozen-voltage P_poi is back at P_pre, and no longer
    // than the limiter engagement, predicted (the frozen current reaches I_th) or measured
    // (|i2| does): after it, the excursion is Phase 2's. The prediction matters behind a
    // filter, whose |i2| reaches I_th late while the filtered P_poi already carries the
    // limiter's action (a large jump limits within the geometric dip).
    let geometric_end_s = geometric_end(&geo_plant);
    let frozen_t_lim = IdealResponse::new(&geo_plant).t_lim_s(s.i_th_pu);
    let measured_t_lim = m.as_ref().ok().and_then(|m| m.t_lim_s);
    let geo_window = [frozen_t_lim, measured_t_lim]
        .into_iter()
        .flatten()
        .fold(geometric_end_s, f64::min);
    let predicted = predicted_deviation(
        &geo_plant,
        &measured.time_s,
        t0,
        geo_window,
        reading.filter_ms(),
    );
    let geometric_predicted = non_opposing(&predicted, conditions.dtheta_rad);
    // Phase 1 as far as every voltage-source controller follows it.
    let phase1_end = phase1_end_from(frozen_t_lim, conditions.f_nom_hz);
    let phase1 = predicted_deviation(
        &geo_plant,
        &measured.time_s,
        t0_step,
        phase1_end,
        reading.filter_ms(),
    );
    let current_after = |p: &Plant| {
        predicted_current(
            p,
            &measured.time_s,
            t0_step,
            phase1_end,
            mapping.current_filter_ms(),
        )
    };
    let phase1_current = current_after(&geo_plant);
    // The same jump of the other sign: what `initial_current` tells the declared one from.
    let phase1_current_opposite = current_after(&Plant::new(&TestConditions {
        dtheta_rad: -geo_plant.conditions.dtheta_rad,
        ..geo_plant.conditions.clone()
    })?);
    let i2_ripple = measured.i2_pu.as_deref().map_or(0.0, |i| {
        ripple(&measured.time_s, i, t0 - spec.pre_window_s, t0).max(0.0)
    });
    // Criteria with longer windows are `inconclusive` on their own (src/rules/eval.rs).
    let span_needed = window.1;
    let consistency = consistency::cross_check(&consistency::Inputs {
        plant: &declared,
        measured: &measured,
        t0_s: t0,
        i_max_pu: input.i_max_pu,
        tol: input.pack.consistency(),
        m: m.as_ref().ok(),
        geo_end_s: geometric_end_s,
        phase1: &phase1,
        phase1_current: &phase1_current,
        phase1_current_opposite: &phase1_current_opposite,
        phase1_t0_s: t0_step,
        noise_pu: noise,
        i2_ripple_pu: i2_ripple,
        span_needed_s: span_needed,
        emt_delay_s,
        jump_angle,
        grid_impedance,
        source: source_fit,
    });
    let cases = case_check(input);
    let mut report = CheckReport {
        schema_version: SCHEMA_VERSION,
        class: Class::Inconclusive,
        reasons: Vec::new(),
        i_max_declared_pu: input.i_max_pu,
        i_mono_pu: opt.as_ref().and_then(|o| o.mono.i_mono_pu),
        i_mono_status: opt.as_ref().map(|o| o.mono.status),
        i_mono_measured_pu: opt.as_ref().and_then(|o| o.measured.i_mono_pu),
        i_max_equivalent_pu: None,
        equivalent: None,
        margin_pu: None,
        consistency,
        findings: Vec::new(),
        operating_point,
        dip_measured_pu: None,
        dip_bound_pu: opt.as_ref().map(|o| o.dip_seen_pu),
        filter_ms: reading.filter_ms(),
        geometric_dip_predicted_pu: geometric_predicted,
        geometric_dip_measured_pu: None,
        p_pre_pu: None,
        proposition1: proposition1(&plant),
        criteria: Vec::new(),
        robustness: Robustness::default(),
        traceability: traceability(input, inputs, opt.as_ref()),
        measurements: None,
        bound: opt.as_ref().map(|o| o.summary.clone()),
        conditions: conditions.clone(),
        conventions: s.clone(),
        provenance: measured.provenance.clone(),
        trace_warnings: trace_warnings(input, &tr, &cases),
        case_check: cases,
        dip_curve: curve.points(),
        series: None,
        timings: StageTimes::default(),
    };
    let m = match m {
        Ok(m) => m,
        Err(e) => {
            let verdict = classify_unmeasured(&report.consistency, &e.to_string());
            report.class = verdict.class;
            report.reasons = verdict.reasons;
            report.timings = StageTimes {
                read_s,
                bound_s,
                classify_s: start.elapsed().as_secs_f64() - read_s - bound_s,
            };
            return Ok(report);
        }
    };
    let dir = conditions.opposing_sign();
    let geometric_measured = excursion(
        &measured.time_s,
        &measured.p_poi_pu,
        m.p_pre_pu,
        t0,
        geo_window,
        dir,
    );
    // Behind a declared source impedance the frozen-voltage prediction leaves the inverter's
    // inner loops out: a residue after the predicted dip no larger than the prediction's own
    // miss of the initial excursion is that miss, not a Phase-2 dip.
    let noise = if conditions.behind_source().is_some() {
        noise.max((geometric_measured - geometric_predicted).abs())
    } else {
        noise
    };
    let criteria = evaluate(
        input,
        &conditions,
        &m,
        &measured,
        (&plant, opt.as_ref()),
        geometric_predicted,
    );
    let equivalent_start = std::time::Instant::now();
    let (equivalent, bound_error) = match opt.as_ref().filter(|o| o.limiting()) {
        Some(o) => match curve.equivalent(
            m.dip_window_pu,
            noise,
            &o.measured,
            input.pack.consistency().i_eq_pu,
            (None, EQUIVALENT_GRID_PU),
        ) {
            Ok(e) => (Some(e), bound_error),
            Err(e @ Error::Solver { .. }) => (None, Some(e.to_string())),
            Err(e) => return Err(e),
        },
        None => (None, bound_error),
    };
    bound_s += equivalent_start.elapsed().as_secs_f64();
    let resolved = report
        .consistency
        .iter()
        .any(|c| c.check == CrossCheck::Sampling && c.outcome == CrossOutcome::Pass);
    let evidence = Evidence {
        i_max_declared_pu: input.i_max_pu,
        i_mono_pu: report.i_mono_pu,
        i_mono_status: report.i_mono_status,
        i_mono_measured_pu: report.i_mono_measured_pu,
        filtered: reading.filter_ms().is_some(),
        dip_measured_pu: m.dip_window_pu,
        limiting_phase: opt.as_ref().is_some_and(Optimum::limiting),
        equivalent,
        geometric_dip_predicted_pu: geometric_predicted,
        geometric_dip_measured_pu: geometric_measured,
        geometric_resolved: resolved,
        i2_max_pu: m.i2_max_pu,
        dtheta_unconfirmed: report
            .consistency
            .iter()
            .find(|c| c.check == CrossCheck::JumpAngle && c.outcome == CrossOutcome::NotEvaluated)
            .filter(|_| measured.i2_pu.is_some() || measured.v_alpha_beta.is_some())
            .map(|c| c.note.clone()),
        late_non_opposing_pu: late_non_opposing(&m, &measured, t0, &spec, geometric_end_s, dir),
        settles: m.settling_time_s.is_some() && m.returns,
        momentary_cessation: m.momentary_cessation,
        noise_pu: noise,
        tol_rel: input.pack.tolerance_rel(),
        case_mismatches: report.case_check.mismatches(),
        envelope_governs: criteria.iter().any(|c| {
            use crate::rules::Outcome::{Inconclusive, Pass};
            c.metric == crate::rules::Metric::Envelope
                && c.maps_to.is_some()
                && matches!(c.result, Pass | Inconclusive)
        }),
    };
    let mut verdict = classify(
        &evidence,
        &report.consistency,
        &criteria,
        bound_error.as_deref(),
    );
    verdict
        .findings
        .extend(conventions::non_default(&input.bound, &input.mono));
    let robustness_start = std::time::Instant::now();
    report.robustness = robustness(&Study {
        input,
        conditions: &conditions,
        base: &evidence,
        consistency: &report.consistency,
        criteria: &criteria,
        verdict: &verdict,
        measured: &measured,
        t0,
        reading: &reading,
        top_pu: opt.as_ref().and_then(|o| {
            let used = if evidence.filtered {
                &o.measured
            } else {
                &o.mono
            };
            (used.status == MonoStatus::NoneInRange)
                .then_some(used.i_dip_pu)
                .flatten()
        }),
        measured_op: measured.q_poi_pu.is_some(),
        store,
    });
    bound_s += robustness_start.elapsed().as_secs_f64();
    report.margin_pu = evidence.i_mono_used().map(|i| i - input.i_max_pu);
    report.i_max_equivalent_pu = evidence
        .equivalent
        .as_ref()
        .and_then(|e| e.i_max_equivalent_pu);
    report.equivalent = evidence.equivalent.clone();
    report.dip_curve = curve.points();
    report.class = verdict.class;
    report.reasons = verdict.reasons;
    report.findings = verdict.findings;
    report.dip_measured_pu = Some(m.dip_window_pu);
    report.geometric_dip_measured_pu = Some(geometric_measured);
    report.p_pre_pu = Some(m.p_pre_pu);
    report.criteria = criteria;
    // The readings share the measured time axis: drop them so that the plot series take it.
    drop(curve);
    drop(reading);
    report.series = Some(series(measured, t0, opt.as_ref(), m.p_pre_pu, filter_ms));
    report.measurements = Some(m);
    report.timings = StageTimes {
        read_s,
        bound_s,
        classify_s: start.elapsed().as_secs_f64() - read_s - bound_s,
    };
    Ok(report)
}

/// Stage 1: read the trace and map it; the jump instant is required. Only the trace's
/// metadata is kept beyond this: its columns are dropped once measured.
fn read_and_map(input: &CheckInput) -> Result<(trace::TraceMeta, MappingSpec, Measured, f64)> {
    let file = input.trace_path.display().to_string();
    let tr = trace::read(&input.trace_path, &input.read)?;
    let overrides = input.pack.measurement_overrides(input.conditions.f_nom_hz);
    let mut mapping = input.mapping.clone();
    if mapping.filter_ms.is_none() {
        mapping.filter_ms = overrides.filter_tau_s.map(|t| t * 1e3);
    }
    let meta = tr.meta.clone();
    let measured = mapping.apply_owned(&file, tr)?;
    let t0 = measured.jump_time_s.ok_or_else(|| {
        InputError::new(
            &file,
            None,
            "no jump instant",
            "declare `jump_time_s` ([test] jump_time_s), or map an angle channel (`map` angle=COL)",
        )
    })?;
    Ok((meta, mapping, measured, t0))
}

/// The inputs and their SHA-256 (of the bytes that were parsed), for traceability.
fn hashes(input: &CheckInput, meta: &trace::TraceMeta) -> Vec<(String, String)> {
    let files = meta.files.iter().zip(&meta.sha256);
    files
        .chain(input.conditions_files.iter().map(|(p, h)| (p, h)))
        .map(|(p, h)| (p.display().to_string(), h.clone()))
        .collect()
}

/// Stage 2: the operating point of the bound. When the trace measures Q at the POI, the
/// bound is solved at the measured pre-jump P and Q at the POI and no reference convention is
/// needed; otherwise the declaration's, with its references.
fn operating_point(input: &CheckInput, measured: &Measured, t0: f64) -> (TestConditions, String) {
    let c = &input.conditions;
    let pre = |v: &[f64]| consistency::pre_mean(&measured.time_s, v, t0);
    let p = pre(&measured.p_poi_pu);
    let q = measured.q_poi_pu.as_deref().and_then(pre);
    let declared = format!(
        "declared: P_pre = {} pu at the {}, Q_pre = {} pu at the {}",
        short(c.p_pre_pu),
        c.p_ref,
        short(c.q_pre_pu),
        c.q_ref
    );
    let (Some(p), Some(q)) = (p, q) else {
        return (c.clone(), declared);
    };
    let mut m = c.clone();
    m.p_pre_pu = p;
    m.q_pre_pu = q;
    m.p_ref = PqReference::Poi;
    m.q_ref = PqReference::Poi;
    if Plant::new(&m).is_err() {
        // A trace on another power base, or a network declared too weak: the declared point
        // is used, and `p_pre` / `q_pre` hold the trace against it.
        let text = format!("{declared} (the trace's P = {} pu, Q = {} pu before the jump have no steady state on the declared network)", short(p), short(q));
        return (c.clone(), text);
    }
    let text = format!("measured at the POI before the jump: P = {} pu, Q = {} pu (the bound uses these; the P/Q reference convention was not needed)", short(p), short(q));
    (m, text)
}

/// The trace's pre-jump ripple (max − min of P_poi in the pre-window), at least `dip_tol_pu`.
fn noise_pu(measured: &Measured, t0: f64, pre_window_s: f64, dip_tol_pu: f64) -> f64 {
    let r = ripple(&measured.time_s, &measured.p_poi_pu, t0 - pre_window_s, t0);
    dip_tol_pu.max(r.max(0.0))
}

fn traceability(
    input: &CheckInput,
    inputs: Vec<(String, String)>,
    opt: Option<&Optimum>,
) -> Traceability {
    Traceability {
        gfmcheck_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: option_env!("GFMCHECK_GIT_COMMIT")
            .unwrap_or("unknown")
            .into(),
        inputs,
        pack_id: input.pack.id().into(),
        pack_version: input.pack.version().into(),
        pack_source: input.pack_source.clone(),
        solver_status: opt.and_then(|o| o.summary.solver_status),
        solver_iterations: opt.and_then(|o| o.summary.iterations),
    }
}

/// The declared test against the pack's case list.
fn case_check(input: &CheckInput) -> crate::rules::CaseCheck {
    let c = &input.conditions;
    input.pack.case_check(&crate::rules::DeclaredTest {
        f_nom_hz: c.f_nom_hz,
        scr: c.scr,
        x_over_r: c.xr,
        p_pre_pu: c.p_pre_pu,
        q_pre_pu: c.q_pre_pu,
        dtheta_deg: c.dtheta_rad.to_degrees(),
        measurement_point: input.measurement_point,
        xeff_pu: input.unit.xeff_pu,
    })
}

/// Trace warnings, then the mismatches of the declared test against the pack's cases.
fn trace_warnings(
    input: &CheckInput,
    meta: &trace::TraceMeta,
    cases: &crate::rules::CaseCheck,
) -> Vec<String> {
    let f_nom = input.conditions.f_nom_hz;
    let stated = meta
        .line_frequency_hz
        .filter(|lf| (lf - f_nom).abs() > 0.01 * f_nom)
        .map(|lf| {
            format!(
                "the trace states a line frequency of {} Hz (COMTRADE lf), the conditions \
                 f_nom = {} Hz: check network.f_nom_hz (the grid's reactances and the \
                 angle's demodulation rest on it)",
                short(lf),
                short(f_nom)
            )
        });
    meta.warnings
        .iter()
        .cloned()
        .chain(stated)
        .chain(
            cases
                .mismatches()
                .into_iter()
                .map(|w| format!("test conditions vs pack '{}': {w}", input.pack.id())),
        )
        .collect()
}

/// The class when the measurements could not be made: a failed data cross-check still
/// names the contradiction; otherwise the test is inconclusive.
fn classify_unmeasured(consistency: &[Consistency], why: &str) -> Verdict {
    let data: Vec<String> = consistency
        .iter()
        .filter(|c| c.outcome == CrossOutcome::Fail && c.consequence() == Class::DataInconsistent)
        .map(|c| format!("cross-check `{}` failed: {}", c.check, c.note))
        .collect();
    if data.is_empty() {
        Verdict {
            class: Class::Inconclusive,
            reasons: vec![format!("measurements could not be made: {why}")],
            findings: Vec::new(),
        }
    } else {
        Verdict {
            class: Class::DataInconsistent,
            reasons: data,
            findings: Vec::new(),
        }
    }
}

/// Stage 7: the pack's criteria.
fn evaluate(
    input: &CheckInput,
    c: &TestConditions,
    m: &Measurements,
    measured: &Measured,
    (plant, opt): (&Plant, Option<&Optimum>),
    geometric_predicted: f64,
) -> Vec<CriterionResult> {
    let i2 = measured.i2_pu.as_deref().unwrap_or(&[]);
    // The "calculated current" of `current_response`: the ideal voltage source's |i2| at the
    // trace's samples (continuous at the jump, so its pre-jump value is |i2(0)|); computed
    // only for a pack that reads it.
    let ideal = IdealResponse::new(plant);
    let ideal_i2: Vec<f64> = if i2.is_empty() || !input.pack.uses_ideal_current() {
        Vec::new()
    } else {
        measured
            .time_s
            .iter()
            .map(|&t| ideal.i2_mag_at((t - m.t0_s).max(0.0)))
            .collect()
    };
    let current_limited = input
        .pack
        .current_limited(m, input.i_max_pu, &measured.time_s, i2);
    input.pack.evaluate(&Context {
        m,
        dtheta_deg: c.dtheta_rad.to_degrees(),
        p_pre_pu: c.p_pre_pu,
        current_limited,
        f_nom_hz: c.f_nom_hz,
        i_max_declared_pu: input.i_max_pu,
        dip_bound_pu: opt.filter(|o| o.limiting()).map(|o| o.dip_seen_pu),
        geometric_dip_predicted_pu: geometric_predicted,
        scr: Some(c.scr),
        time_s: &measured.time_s,
        p_poi_pu: &measured.p_poi_pu,
        i2_pu: i2,
        ideal_i2_pu: &ideal_i2,
        unit: input.unit,
    })
}

/// The plant the geometric dip is predicted on, the trace's Phase-2 window and that dip's
/// depth as the trace shows it. A declared source impedance lengthens the geometric dip (eq.
/// vmeas behind L2 + Xs): it is predicted on the plant behind the source. The window (the
/// bound's) starts no earlier than that dip's end as the trace's filter shows it, as the
/// optimum's reading does (`DipCurve`): a filter drags the dip's tail past the raw window
/// start.
fn trace_window(
    c: &TestConditions,
    plant: &Plant,
    time_s: &[f64],
    (t0, filter_ms): (f64, Option<f64>),
    window: (f64, f64),
) -> Result<(Plant, (f64, f64), f64)> {
    let behind_source = c.behind_source();
    let geo_plant = match &behind_source {
        Some(b) => Plant::new(b)?,
        None => plant.clone(),
    };
    let (end, depth) = filtered_geometric_dip(&geo_plant, time_s, t0, filter_ms);
    let moved = filter_ms.is_some_and(|m| m > 0.0) || behind_source.is_some();
    let window = if moved {
        (window.0.max(end), window.1)
    } else {
        window
    };
    Ok((geo_plant, window, depth))
}

/// The measurement spec: defaults, the trace's window, the pack's overrides, then the
/// geometric dip's tail as the optimum is read.
fn spec_for(
    input: &CheckInput,
    c: &TestConditions,
    i_th_pu: f64,
    window: (f64, f64),
    geometric_depth_pu: f64,
) -> MeasureSpec {
    let mut spec = MeasureSpec::new(c.dtheta_rad, c.f_nom_hz, i_th_pu, window.0, window.1);
    input
        .pack
        .measurement_overrides(c.f_nom_hz)
        .apply(&mut spec);
    // Read like the optimum (`DipCurve`): the same allowance for the geometric dip's tail.
    spec.geometric_tail_s = input.bound.geometric_tail_s;
    spec.geometric_depth_pu = geometric_depth_pu;
    spec
}

/// Largest opposing-direction violation after the initial window (≥ 0).
fn late_non_opposing(
    m: &Measurements,
    measured: &Measured,
    t0: f64,
    spec: &MeasureSpec,
    geometric_end_s: f64,
    dir: f64,
) -> f64 {
    let late_start = t0 + spec.initial_window_s.max(geometric_end_s);
    let late_end = t0 + spec.window_end_s;
    measured
        .time_s
        .iter()
        .zip(&measured.p_poi_pu)
        .filter(|(&t, _)| t > late_start && t <= late_end)
        .map(|(_, &p)| dir * (p - m.p_pre_pu))
        .fold(0.0, f64::min)
        .abs()
}

/// The plot series, taking the measured ones (no copy of a long trace).
fn series(
    measured: Measured,
    t0: f64,
    opt: Option<&Optimum>,
    p_pre_measured: f64,
    filter_ms: Option<f64>,
) -> Series {
    let shift = opt.map_or(0.0, |o| p_pre_measured - o.summary.p_pre_pu);
    let traj = opt.map(|o| o.trajectory.as_slice()).unwrap_or(&[]);
    let horizon = traj.last().map_or(0.0, |x| x.t_s);
    let (bt, bp) = opt
        .map(|o| crate::equivalent::p_seen(traj, o.summary.p_pre_pu, filter_ms, horizon))
        .unwrap_or_default();
    let i_at = |t: f64| {
        let k = traj
            .partition_point(|x| x.t_s <= t)
            .min(traj.len().saturating_sub(1));
        traj.get(k).map_or(0.0, |x| x.i2_mag_pu)
    };
    let mut t_s =
        std::sync::Arc::try_unwrap(measured.time_s).unwrap_or_else(|shared| shared.to_vec());
    t_s.iter_mut().for_each(|t| *t -= t0);
    Series {
        t_s,
        p_poi_pu: measured.p_poi_pu,
        i2_pu: measured.i2_pu.unwrap_or_default(),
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
