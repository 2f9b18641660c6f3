//! Verdicts a reviewer can defend (issue 8): a mis-declared test is `data_inconsistent`
//! naming the cross-check, never a finding against the control; the class is made in current
//! (the equivalent current I_eq), so it does not move with the discretisation of an optimal
//! trace; and a power-only DyCoV curve checks against the envelope pack with the band that
//! `gfmcheck envelope` computes.

use gfmcheck::bound::BoundSettings;
use gfmcheck::check::{run, CheckInput, CheckReport, CheckRequest, CrossOutcome};
use gfmcheck::conditions::{PqReference, TestConditions};
use gfmcheck::declaration::Declaration;
use gfmcheck::plant::Plant;
use gfmcheck::synth::{trace, Degrade, Sampling};
use gfmcheck::trace::{delimited, Trace};
use gfmcheck::verdict::{Class, FindingKind};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cli_json(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("binary runs");
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&out.stderr)))
}

fn failed_checks(v: &Value) -> Vec<String> {
    v["consistency"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["outcome"] == "fail")
        .map(|c| c["check"].as_str().unwrap().to_string())
        .collect()
}

/// The insufficient-margin demo trace (−25°, P_pre 1 pu, limited at 1.3 pu, jump at 0.2 s)
/// declared wrongly in one respect: data_inconsistent naming that check.
#[test]
fn mis_declared_demo_traces_are_data_inconsistent_naming_the_check() {
    let base = [
        "check",
        "fixtures/demo/insufficient_margin.csv",
        "--conditions",
        "fixtures/demo/insufficient_margin.toml",
        "--format",
        "json",
    ];
    let correct = cli_json(&base);
    assert_eq!(
        correct["class"], "insufficient_margin",
        "{}",
        correct["reasons"]
    );
    assert!(failed_checks(&correct).is_empty());
    for (flags, check) in [
        (["--p-pre", "0.5"], "p_pre"),
        (["--jump-time", "0.3"], "jump_time"),
        (["--dtheta", "25"], "initial_excursion"),
        (["--i-max", "1.6"], "i_max_plateau"),
    ] {
        let args: Vec<&str> = base.iter().copied().chain(flags).collect();
        let v = cli_json(&args);
        assert_eq!(
            v["class"], "data_inconsistent",
            "{flags:?}: {}",
            v["reasons"]
        );
        assert!(
            failed_checks(&v).contains(&check.to_string()),
            "{flags:?}: failed {:?}",
            failed_checks(&v)
        );
        let reasons = v["reasons"].to_string();
        assert!(
            reasons.contains(&format!("`{check}`")),
            "{flags:?}: {reasons}"
        );
    }
}

/// The paper's base case as the paper states it: P_poi(0−) = 1 pu, Q = 0 at the infinite bus.
fn base_conditions() -> TestConditions {
    let mut c = TestConditions::new();
    c.p_ref = PqReference::Poi;
    c.q_ref = PqReference::Grid;
    c
}

fn write_trace(dir: &Path, name: &str, t: &Trace) -> PathBuf {
    let path = dir.join(format!("{name}.csv"));
    std::fs::write(&path, delimited::write(t, ',', false)).unwrap();
    path
}

/// `check` on a synthetic trace under the base conditions, unfiltered (`filter_ms` 0) unless
/// `filter_ms` says otherwise.
fn check(path: &Path, i_max_pu: f64, filter_ms: f64) -> CheckReport {
    let text = format!(
        "[test]\ndtheta_deg = -25.0\njump_time_s = 0.2\ni_max_pu = {i_max_pu:?}\n\
         [operating_point]\np_pre_pu = 1.0\nq_pre_pu = 0.0\np_ref = \"poi\"\nq_ref = \"grid\"\n\
         [trace]\nmap = {{ p_poi = \"P_POI [pu]\", i2 = \"I2 [pu]\" }}\n\
         filter_ms = {filter_ms:?}\n"
    );
    let flags = Declaration::parse("test", &text).unwrap();
    let input = CheckInput::resolve(CheckRequest {
        trace_path: path.to_path_buf(),
        flags,
        ..CheckRequest::default()
    })
    .unwrap();
    assert_eq!(input.conditions, base_conditions());
    run(&input).unwrap()
}

fn synthetic(i_max_pu: f64, s: &BoundSettings, dt_s: f64) -> Trace {
    let plant = Plant::new(&base_conditions()).unwrap();
    let sm = Sampling {
        t0_s: 0.2,
        dt_s,
        t_end_s: 0.6,
    };
    trace(&plant, s, i_max_pu, Degrade::None, sm).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfmcheck-verdicts-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Two optimal trajectories at I_max = 1.3 pu, computed on different meshes (uniform 100 µs,
/// and graded from 25 µs), dip by different depths; unfiltered, both are
/// `insufficient_margin` with I_eq within 0.01 pu of the declared I_max. Through the default
/// 1 ms filter both get one class too (the filter may smooth the small dip away: then the
/// measured I_mono is at most the declared I_max and the reasons say so).
#[test]
fn optimal_traces_from_different_discretisations_are_insufficient_margin() {
    let dir = tmp("discretisation");
    let uniform = BoundSettings {
        step_s: 100e-6,
        grading_s: 1e9,
        ..BoundSettings::default()
    };
    let graded = BoundSettings {
        step_s: 25e-6,
        ..BoundSettings::default()
    };
    let (mut dips, mut classes) = (Vec::new(), Vec::new());
    for (name, s, dt) in [("uniform", &uniform, 100e-6), ("graded", &graded, 25e-6)] {
        let path = write_trace(&dir, name, &synthetic(1.3, s, dt));
        let r = check(&path, 1.3, 0.0);
        assert_eq!(
            r.class,
            Class::InsufficientMargin,
            "{name}: {:?}",
            r.reasons
        );
        let i_eq = r.i_max_equivalent_pu.expect("an equivalent current");
        assert!((i_eq - 1.3).abs() <= 0.01, "{name}: I_eq {i_eq}");
        dips.push(r.dip_measured_pu.unwrap());
        let f = check(&path, 1.3, 1.0);
        classes.push(f.class);
        if f.class == Class::Compliant {
            assert!(
                f.reasons.iter().any(|x| x.contains("I_mono measured")),
                "{:?}",
                f.reasons
            );
        }
    }
    eprintln!("Phase-2 dips, uniform 100 µs vs graded 25 µs: {dips:?}");
    assert_eq!(classes[0], classes[1]);
}

/// At −25°, P_poi(0−) = 1 pu and Q = 0 at the infinite bus: the optimum at 1.22 pu is
/// insufficient margin; a trace limited at 1.3 pu that dips like the 1.20 optimum is a
/// control deficiency with I_eq ≈ 1.20; the optimum at 1.6 pu is compliant, and declared as
/// 1.3 pu it is data_inconsistent naming the current.
#[test]
fn base_case_classes_in_current() {
    let dir = tmp("base");
    let s = BoundSettings::default();
    let at_122 = write_trace(&dir, "opt122", &synthetic(1.22, &s, 50e-6));
    let r = check(&at_122, 1.22, 0.0);
    assert_eq!(r.class, Class::InsufficientMargin, "{:?}", r.reasons);
    assert!(r.margin_pu.unwrap() > 0.0);

    // P_poi of the 1.20 optimum, |i2| of the 1.3 optimum (it reaches 1.3 pu).
    let mut weak = synthetic(1.20, &s, 50e-6);
    let strong = synthetic(1.3, &s, 50e-6);
    weak.channels[1] = strong.channels[1].clone();
    let weak_path = write_trace(&dir, "weak", &weak);
    let r = check(&weak_path, 1.3, 0.0);
    assert_eq!(r.class, Class::ControlDeficiency, "{:?}", r.reasons);
    let i_eq = r.i_max_equivalent_pu.unwrap();
    assert!((i_eq - 1.20).abs() <= 0.01, "I_eq {i_eq}");

    let at_16 = write_trace(&dir, "opt16", &synthetic(1.6, &s, 50e-6));
    let r = check(&at_16, 1.6, 0.0);
    assert_eq!(r.class, Class::Compliant, "{:?}", r.reasons);
    let r = check(&at_16, 1.3, 0.0);
    assert_eq!(r.class, Class::DataInconsistent, "{:?}", r.reasons);
    let exceeded = r
        .consistency
        .iter()
        .find(|c| c.check.as_str() == "i_max_exceeded")
        .unwrap();
    assert_eq!(exceeded.outcome, CrossOutcome::Fail);
    assert!(r.reasons.iter().any(|x| x.contains("i_max_exceeded")));
}

/// ±0.03 pu of measurement noise on |i2| (a deterministic uniform sequence) lifts its largest
/// sample 0.03 pu above the limit the unit holds: the cross-check's tolerance widens by half
/// the pre-jump ripple of |i2| (capped at the tolerance), so the noise is no excess; the same
/// trace with |i2| raised 0.03 pu after the jump and no noise is one, and so is the noisy
/// trace raised 0.05 pu.
#[test]
fn noise_on_the_current_is_no_excess_over_i_max() {
    let dir = tmp("i2-noise");
    let clean = synthetic(1.3, &BoundSettings::default(), 50e-6);
    let exceeded = |r: &CheckReport| {
        r.consistency
            .iter()
            .find(|c| c.check.as_str() == "i_max_exceeded")
            .unwrap()
            .outcome
    };
    let mut noisy = clean.clone();
    let mut s = 99u64;
    for v in &mut noisy.channels[1].values {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *v += 0.03 * (2.0 * (s >> 11) as f64 / (1u64 << 53) as f64 - 1.0);
    }
    let k0 = clean.time_s.partition_point(|&t| t < 0.2);
    let raise = |t: &Trace, by: f64| {
        let mut t = t.clone();
        for v in &mut t.channels[1].values[k0..] {
            *v += by;
        }
        t
    };
    for (name, t, want) in [
        ("noisy", noisy.clone(), CrossOutcome::Pass),
        ("raised", raise(&clean, 0.03), CrossOutcome::Fail),
        ("noisy-raised", raise(&noisy, 0.05), CrossOutcome::Fail),
    ] {
        let r = check(&write_trace(&dir, name, &t), 1.3, 0.0);
        assert_eq!(exceeded(&r), want, "{name}: {:?}", r.consistency);
    }
}

/// A unit with more current than I_mono that dips like the optimum just below I_mono (its
/// I_eq within the tolerance of I_mono) cannot be told from a monotonic one: not a control
/// deficiency, and the reasons say why. One that dips like the optimum well below I_mono
/// is a control deficiency. (|i2| of the 1.8 pu optimum, so the current matches the
/// declaration.)
#[test]
fn a_dip_at_the_monotonic_threshold_is_no_unused_current() {
    let dir = tmp("threshold");
    let s = BoundSettings::default();
    let strong = synthetic(1.8, &s, 50e-6);
    let probe = check(&write_trace(&dir, "probe", &strong), 1.8, 0.0);
    let i_mono = probe.i_mono_pu.expect("the base case has an I_mono");
    let with_p_of = |i: f64, name: &str| {
        let mut t = synthetic(i, &s, 50e-6);
        t.channels[1] = strong.channels[1].clone();
        check(&write_trace(&dir, name, &t), 1.8, 0.0)
    };
    let near = with_p_of(i_mono - 0.004, "near");
    assert!(near.dip_measured_pu.unwrap() > 0.0, "it dips");
    assert_eq!(near.class, Class::Compliant, "{:?}", near.reasons);
    assert!(
        near.reasons
            .iter()
            .any(|r| r.contains("within the tolerance of I_mono")),
        "{:?}",
        near.reasons
    );
    let far = with_p_of(1.22, "far");
    assert_eq!(far.class, Class::ControlDeficiency, "{:?}", far.reasons);
}

/// A unit limited at 1.22 pu (|i2| of the 1.22 pu optimum) whose P dips like the optimum
/// halfway between 1.22 pu and I_mono, less than the optimum at its limit allows, still dips
/// below the mandate with its current put to use: `insufficient_margin`, with the finding
/// `beats_gfm_optimum`, like the unit that matches the optimum (a deeper dip at a lower I_max
/// must not fare better). One whose dip is the optimum's just below I_mono cannot be told
/// from none: the criteria decide.
#[test]
fn a_dip_shallower_than_the_optimum_below_the_mandate_is_insufficient_margin() {
    let dir = tmp("beats");
    let s = BoundSettings::default();
    let i_max = 1.22;
    let limited = synthetic(i_max, &s, 50e-6);
    let i_mono = check(&write_trace(&dir, "probe", &limited), i_max, 0.0)
        .i_mono_pu
        .expect("the base case has an I_mono");
    let with_p_of = |i: f64, name: &str| {
        let mut t = synthetic(i, &s, 50e-6);
        t.channels[1] = limited.channels[1].clone();
        check(&write_trace(&dir, name, &t), i_max, 0.0)
    };
    let halfway = 0.5 * (i_max + i_mono);
    assert!(halfway - i_max > 0.03, "I_mono {i_mono}");
    let r = with_p_of(halfway, "beats");
    assert_eq!(r.class, Class::InsufficientMargin, "{:?}", r.reasons);
    let i_eq = r.i_max_equivalent_pu.unwrap();
    assert!((i_eq - halfway).abs() <= 0.01, "I_eq {i_eq} vs {halfway}");
    assert!(
        r.findings
            .iter()
            .any(|f| f.finding == FindingKind::BeatsGfmOptimum),
        "{:?}",
        r.findings
    );
    let near = with_p_of(i_mono - 0.004, "near-mono");
    assert_ne!(near.class, Class::InsufficientMargin, "{:?}", near.reasons);
    assert_ne!(near.class, Class::ControlDeficiency, "{:?}", near.reasons);
}

/// The DyCoV Underdamped test resource checked against the matching RTE pack version
/// (@1c548a69, whose unit test uses it) with its declared D, H, Xeff: every sample lies inside
/// DyCoV's band, so the envelope criterion passes; the pack's case list does not contain
/// this test (−8°, P0 0.8, Xeff 0.06 are the unit test's, not the PCS's), so the class is
/// `inconclusive` and never `control_deficiency`; the band is the one `gfmcheck envelope
/// --compat dycov-0d1f7f26` computes on the trace's clock, on every sample. No current
/// channel: the check runs power-only.
#[test]
fn dycov_curve_passes_the_matching_rte_pack_with_its_declared_unit() {
    let file =
        "fixtures/external/dynawo-dycov-gfm-phase-jump/Underdamped_PhaseJump_DeltaP_event.csv";
    let base = [
        "check",
        file,
        "--rules",
        "rte-dycov-1c548a69",
        "--i-max",
        "1.5",
        "--dtheta",
        "-8",
        "--jump-time",
        "0.2",
        "--scr",
        "10",
        "--f-nom",
        "50",
        "--p-pre",
        "0.8",
        "--format",
        "json",
    ];
    let unit = ["--unit-d", "200", "--unit-h", "10", "--unit-xeff", "0.06"];
    let v = cli_json(&[&base[..], &unit[..]].concat());
    assert!(v["provenance"].to_string().contains("power-only"));
    let criterion = |v: &Value, id: &str| -> Value {
        v["criteria"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == id)
            .cloned()
            .unwrap_or_else(|| panic!("{id}"))
    };
    let envelope = criterion(&v, "envelope");
    assert_eq!(envelope["result"], "pass", "{envelope}");
    assert_eq!(envelope["value"], 0.0, "no sample outside the band");
    assert_eq!(v["class"], "inconclusive", "{}", v["reasons"]);
    assert!(v["reasons"][0]
        .as_str()
        .unwrap()
        .contains("not one of the pack's cases"));
    assert_eq!(v["case_check"]["matches"], false);
    assert_eq!(
        v["findings"][0]["finding"], "dip_inside_envelope",
        "{}",
        v["findings"]
    );
    // The physically corrected band (informational) disagrees: DyCoV's absolute time.
    assert_eq!(criterion(&v, "envelope-physical")["result"], "warn");
    // Without the unit's D, H, Xeff the envelope cannot be formed: inconclusive, never a pass.
    let bare = cli_json(&base);
    assert_eq!(criterion(&bare, "envelope")["result"], "inconclusive");
    assert_ne!(bare["class"], "control_deficiency");
    let band = &envelope["band"];
    let n = band["time_s"].as_array().unwrap().len();
    let t_end = 0.2 + band["time_s"][n - 1].as_f64().unwrap();
    let env = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .args([
            "envelope",
            "--compat",
            "dycov-0d1f7f26",
            "--d",
            "200",
            "--h",
            "10",
            "--xeff",
            "0.06",
            "--scr",
            "10",
            "--dtheta",
            "-8",
            "--p0",
            "0.8",
            "--ratio-min",
            "0.9",
            "--ratio-max",
            "1.1",
            "--margin-high",
            "0.5",
            "--margin-low",
            "0.5",
            "--tunnel-pn",
            "0.02",
            "--tunnel-variation",
            "0.05",
            "--p-min",
            "-1",
            "--p-max",
            "1",
            "--wb",
            "314",
            "--emt-delay",
            "0.02",
            "--event-time",
            "0.2",
            "--dt",
            "0.005",
            "--t-end",
            &t_end.to_string(),
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    let rows: Value = serde_json::from_slice(&env.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), n);
    for (k, row) in rows.iter().enumerate() {
        for key in ["p_down_pu", "p_up_pu", "p_pcc_pu"] {
            let a = row[key].as_f64().unwrap();
            let b = band[key][k].as_f64().unwrap();
            assert!((a - b).abs() < 1e-12, "sample {k} {key}: {a} vs {b}");
        }
    }
}

/// `i_max_plateau` holds a current flat below the declared I_max against the test only while
/// P_poi dips. The 1.3 pu optimum declared at 2.0 pu: its |i2| is held at 1.3 pu through the
/// dip, so the check fails. With a later current of 1.9 pu held for 50 ms while P_poi is
/// above P_pre (a slow controller releasing its current, not a limiter at the dip), the
/// largest current's plateau is not during a dip: the check passes, and the dip the unit
/// did not use its current against is a finding, not a data problem.
#[test]
fn a_current_held_after_the_dip_is_no_limiter_plateau() {
    let dir = tmp("plateau");
    let s = BoundSettings::default();
    let held = synthetic(1.3, &s, 50e-6);
    let r = check(&write_trace(&dir, "held", &held), 2.0, 0.0);
    assert_eq!(r.class, Class::DataInconsistent, "{:?}", r.reasons);
    let outcome = |r: &CheckReport| {
        r.consistency
            .iter()
            .find(|c| c.check.as_str() == "i_max_plateau")
            .map(|c| c.outcome)
    };
    assert_eq!(outcome(&r), Some(CrossOutcome::Fail));

    let mut late = held.clone();
    let t = late.time_s.clone();
    for (k, &tk) in t.iter().enumerate() {
        if (0.45..0.50).contains(&tk) {
            late.channels[0].values[k] = 1.05;
            late.channels[1].values[k] = 1.9;
        }
    }
    let r = check(&write_trace(&dir, "late", &late), 2.0, 0.0);
    assert_eq!(outcome(&r), Some(CrossOutcome::Pass), "{:?}", r.consistency);
    assert_ne!(r.class, Class::DataInconsistent, "{:?}", r.reasons);
}

/// Rows missing right after the jump hide the dip: the 1.3 pu optimum (`insufficient_margin`)
/// with 20 ms of rows deleted after t0 read `compliant` before; it is `inconclusive` on
/// `sample_gap` now, and so is one decimated to 3 ms steps from the jump on. A trace whose
/// step coarsens only after the Phase-2 window (a variable-step export) keeps its class.
#[test]
fn a_gap_after_the_jump_is_inconclusive() {
    let dir = tmp("gap");
    let s = BoundSettings::default();
    let full = synthetic(1.3, &s, 50e-6);
    let thinned = |keep: &dyn Fn(f64) -> bool| {
        let mut t = full.clone();
        let k: Vec<usize> = (0..t.time_s.len()).filter(|&k| keep(t.time_s[k])).collect();
        t.time_s = k.iter().map(|&i| full.time_s[i]).collect();
        for c in &mut t.channels {
            c.values = k.iter().map(|&i| c.values[i]).collect();
        }
        t
    };
    // The class of `trace` (written as `name`), inconclusive naming `needle`.
    let inconclusive_on = |name: &str, trace: &Trace, needle: &str| {
        let r = check(&write_trace(&dir, name, trace), 1.3, 0.0);
        assert_eq!(r.class, Class::Inconclusive, "{name}: {:?}", r.reasons);
        assert!(
            r.reasons.iter().any(|x| x.contains(needle)),
            "{name}: {:?}",
            r.reasons
        );
    };
    let gap = thinned(&|x| !(0.2001..0.22).contains(&x));
    inconclusive_on("gap", &gap, "`sample_gap`");

    // Every 60th row from the jump on (3 ms steps): thinned throughout, so no step stands out
    // against the others there; the limit is absolute. (`compliant` against four times the
    // median step before.)
    let decimated = thinned(&|x| x < 0.2001 || ((x / 50e-6).round() as i64) % 60 == 0);
    inconclusive_on("decimated", &decimated, "`sample_gap`");

    // A hole of 0.3 s after the window, where the return and the settling are read.
    let tail = thinned(&|x| !(0.3..0.6).contains(&x));
    inconclusive_on("tail", &tail, "`max_tail_step_ms`");

    // A gap that straddles the window's end (t0 + 51 ms) hides the recovery too.
    let late = thinned(&|x| !(0.23..0.28).contains(&x));
    inconclusive_on("late", &late, "`sample_gap`");

    // Every 20th row kept from 0.3 s on: 1 ms steps, after the window (t0 + 51 ms).
    let coarse = thinned(&|x| x < 0.3 || ((x / 50e-6).round() as i64) % 20 == 0);
    let r = check(&write_trace(&dir, "coarse", &coarse), 1.3, 0.0);
    assert_eq!(r.class, Class::InsufficientMargin, "{:?}", r.reasons);
    // Exact 1 ms steps from 10 ms after the jump (a recorder's second rate): no gap, though
    // 0.208 − 0.207 exceeds 1e-3 in floating point.
    let two_rate = thinned(&|x| x < 0.21 || ((x / 50e-6).round() as i64) % 20 == 0);
    let r = check(&write_trace(&dir, "two-rate", &two_rate), 1.3, 0.0);
    let gap = r
        .consistency
        .iter()
        .find(|c| c.check.as_str() == "sample_gap")
        .unwrap();
    assert_eq!(gap.outcome, CrossOutcome::Pass, "{}", gap.note);
}

/// A trace on twice the power base with Q mapped: its measured operating point (P = 2 pu) has
/// no steady state on the declared network. That was an input error (exit 2, "raise the
/// SCR"); the declared point is used instead and `p_pre` names the mismatch.
#[test]
fn a_trace_on_another_power_base_is_data_inconsistent() {
    let dir = tmp("base2");
    let mut t = synthetic(1.3, &BoundSettings::default(), 50e-6);
    t.channels[0].values.iter_mut().for_each(|v| *v *= 2.0);
    let n = t.time_s.len();
    t.channels.push(gfmcheck::trace::Channel {
        name: "Q_POI".into(),
        unit: "pu".into(),
        values: vec![0.0; n],
    });
    let path = write_trace(&dir, "base2", &t);
    let text = "[test]\ndtheta_deg = -25.0\njump_time_s = 0.2\ni_max_pu = 1.3\n\
                [operating_point]\np_pre_pu = 1.0\nq_pre_pu = 0.0\np_ref = \"poi\"\nq_ref = \"grid\"\n\
                [trace]\nmap = { p_poi = \"P_POI [pu]\", i2 = \"I2 [pu]\", q_poi = \"Q_POI [pu]\" }\n";
    let input = CheckInput::resolve(CheckRequest {
        trace_path: path,
        flags: Declaration::parse("test", text).unwrap(),
        ..CheckRequest::default()
    })
    .unwrap();
    let r = run(&input).unwrap();
    assert_eq!(r.class, Class::DataInconsistent, "{:?}", r.reasons);
    assert!(r.reasons[0].contains("`p_pre`"), "{:?}", r.reasons);
}
