//! Rule packs: every shipped pack loads; malformed packs are errors naming the key;
//! applicability, unit scaling and the metrics behave as `rules/README.md` documents.
//! Measurements are built by hand (all fields are public): these tests exercise the rules,
//! not src/measure.rs.

use gfmcheck::envelope::{self, Compat, EnvelopeParams};
use gfmcheck::measure::{MeasureSpec, Measurements};
use gfmcheck::rules::{
    self, Context, CriterionResult, DeclaredTest, ItemResult, OnFail, Outcome, RulePack,
    SourceStatus,
};
use gfmcheck::InputError;

// ---- helpers ---------------------------------------------------------------------------------

fn pack(id: &str) -> RulePack {
    let (file, text) = rules::builtin(id).expect("shipped pack");
    RulePack::from_toml(file, text).unwrap_or_else(|e| panic!("{e}"))
}

fn text(id: &str) -> &'static str {
    rules::builtin(id).expect("shipped pack").1
}

/// Loads `text` expecting an error.
fn load_err(text: &str) -> InputError {
    match RulePack::from_toml("test.toml", text) {
        Ok(_) => panic!("the pack should not load"),
        Err(e) => e,
    }
}

/// Replaces exactly one occurrence of `from` (so a test cannot silently edit nothing).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once");
    text.replacen(from, to, 1)
}

/// A response that meets the ERCOT criteria at P_pre 1 pu: opposes, peaks 0.6 pu, rises in
/// 12 ms, stays displaced, settles in 1 s, does not limit.
fn good() -> Measurements {
    Measurements {
        t0_s: 1.0,
        p_pre_pu: 1.0,
        initial_excursion_pu: 0.03,
        t_lim_s: None,
        p_min_window_pu: 1.0,
        phase2_from_s: 0.001,
        dip_window_pu: 0.0,
        i2_max_pu: Some(1.15),
        peak_opposing_change_pu: 0.6,
        t_peak_s: 0.02,
        initial_change_pu: 0.6,
        rise_time_s: Some(0.012),
        displaced_s: Some(0.2),
        settling_time_s: Some(1.0),
        damping_ratio: Some(0.5),
        damping_half_waves: 4,
        min_i2_pu: Some(0.9),
        momentary_cessation: Some(false),
        returns: true,
    }
}

fn ctx(m: &Measurements, dtheta_deg: f64, p_pre_pu: f64, limited: bool) -> Context<'_> {
    Context {
        m,
        dtheta_deg,
        p_pre_pu,
        current_limited: Some(limited),
        f_nom_hz: 60.0,
        i_max_declared_pu: 1.2,
        dip_bound_pu: None,
        geometric_dip_predicted_pu: 0.03,
        scr: Some(3.0),
        time_s: &[],
        p_poi_pu: &[],
        i2_pu: &[],
        ideal_i2_pu: &[],
        unit: Default::default(),
    }
}

fn result<'a>(results: &'a [CriterionResult], id: &str) -> &'a CriterionResult {
    results
        .iter()
        .find(|r| r.id == id)
        .unwrap_or_else(|| panic!("no criterion `{id}`"))
}

fn outcomes(results: &[CriterionResult]) -> Vec<(String, Outcome)> {
    results.iter().map(|r| (r.id.clone(), r.result)).collect()
}

// ---- shipped packs -----------------------------------------------------------------------------

#[test]
fn every_shipped_pack_loads_and_matches_its_file() {
    let ids = rules::builtin_list();
    assert_eq!(ids[0], rules::DEFAULT_PACK);
    assert_eq!(ids.len(), 9);
    for id in ids {
        let (file, embedded) = rules::builtin(id).expect("listed");
        let p = pack(id);
        assert_eq!(p.id(), id, "a shipped pack's id is its file stem");
        assert!(!p.version().is_empty() && !p.name().is_empty());
        assert!(!p.criteria().is_empty());
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("rules")
            .join(file);
        let on_disk = std::fs::read_to_string(&path).expect("shipped file");
        assert_eq!(on_disk, embedded, "{file}: the embedded text is the file");
        assert_eq!(RulePack::load(&path).expect("loads from disk").id(), id);
        assert_eq!(RulePack::resolve(id).expect("resolves").id(), id);
    }
    assert!(rules::builtin("nope").is_none());
}

#[test]
fn shipped_packs_have_the_documented_criteria_counts() {
    let counts: Vec<(&str, usize)> = rules::builtin_list()
        .into_iter()
        .map(|id| (id, pack(id).criteria().len()))
        .collect();
    assert_eq!(
        counts,
        [
            ("two-tier", 12),
            ("ercot-ags-esr", 7),
            ("aemo-gfm", 7),
            ("miso-bpm015-h", 7),
            ("miso-bpm015-i", 5),
            ("neso-gfm", 5),
            ("entsoe-tg-gfc", 3),
            ("rte-dycov-1c548a69", 3),
            ("rte-dycov-b7576cb0", 3)
        ]
    );
}

#[test]
fn resolve_rejects_an_unknown_id_and_lists_the_built_ins() {
    let e = RulePack::resolve("ercot").unwrap_err();
    assert!(
        e.fix.contains("ercot-ags-esr") && e.fix.contains("two-tier"),
        "{e}"
    );
    assert_eq!(
        RulePack::resolve("two-tier.toml")
            .expect("stem with extension")
            .id(),
        "two-tier"
    );
}

// ---- load errors name the key -----------------------------------------------------------------

#[test]
fn unknown_key_in_a_criterion_is_an_error_naming_it() {
    let bad = edit(
        text("ercot-ags-esr"),
        "id = \"peak\"\n",
        "id = \"peak\"\ncolour = \"red\"\n",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[1].colour", "{e}");
    assert!(e.message.contains("colour"), "{e}");
    assert!(e.line().is_some(), "{e}");
    assert!(e.to_string().contains("test.toml"), "{e}");
}

#[test]
fn unknown_key_in_an_inline_table_and_in_pack_is_an_error_naming_it() {
    let bad = edit(
        text("ercot-ags-esr"),
        "tolerance = { scr_rel = 0.05,",
        "tolerance = { scr_rell = 0.05,",
    );
    assert_eq!(load_err(&bad).key, "test_network.tolerance.scr_rell");
    let bad = edit(
        text("ercot-ags-esr"),
        "status = \"draft\"\n",
        "status = \"draft\"\nowner = \"me\"\n",
    );
    assert_eq!(load_err(&bad).key, "pack.owner");
}

#[test]
fn unknown_metric_parameter_is_an_error_naming_it() {
    let bad = edit(
        text("ercot-ags-esr"),
        "params = { window = { value = 0.5, unit = \"s\" } }",
        "params = { windw = 0.5 }",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[1].params.windw", "{e}");
    assert!(
        e.fix.contains("window"),
        "the hint lists the metric's parameters: {e}"
    );
}

#[test]
fn unknown_metric_is_an_error_naming_the_key() {
    let bad = edit(
        text("ercot-ags-esr"),
        "metric = \"rise_time\"",
        "metric = \"rise_tme\"",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[2].metric", "{e}");
    assert!(e.message.contains("rise_tme"), "{e}");
}

#[test]
fn unknown_unit_is_an_error_naming_the_key() {
    let bad = edit(
        text("ercot-ags-esr"),
        "threshold = { max = { value = 1.0, unit = \"cycle\" } }",
        "threshold = { max = { value = 1.0, unit = \"cycles\" } }",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[2].threshold.max.unit", "{e}");
    assert!(e.message.contains("cycles"), "{e}");
}

#[test]
fn unit_that_does_not_fit_the_metric_is_an_error() {
    let bad = edit(
        text("ercot-ags-esr"),
        "{ min = { value = 0.02, unit = \"pu_per_deg\" } }",
        "{ min = { value = 0.02, unit = \"s\" } }",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[1].threshold.min.unit", "{e}");
    assert!(e.fix.contains("pu_per_deg"), "{e}");
}

#[test]
fn wrong_or_missing_schema_version_is_an_error_naming_schema() {
    let bad = edit(
        text("two-tier"),
        "schema = \"gfmcheck.rulepack/1\"",
        "schema = \"gfmcheck.rulepack/2\"",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "schema", "{e}");
    assert!(e.message.contains("rulepack/2"), "{e}");
    let e = load_err(&edit(
        text("two-tier"),
        "schema = \"gfmcheck.rulepack/1\"\n",
        "",
    ));
    assert_eq!((e.key.as_str(), e.message.as_str()), ("schema", "missing"));
}

#[test]
fn verbatim_needs_a_read_source_and_a_quote() {
    let t = text("ercot-ags-esr");
    // `direction` cites the paper (read); moved to the unread Test Requirement, it cannot be
    // verbatim (nor a paraphrase).
    let unread = edit(
        t,
        "status = \"secondary\"\nsource = \"paper\"\nlocator = \"Sec. I\"\nquote = \"the active-power",
        "status = \"verbatim\"\nsource = \"ercot-test-req\"\nlocator = \"Sec. I\"\nquote = \"the active-power",
    );
    assert_eq!(load_err(&unread).key, "criteria[0].status");
    let paraphrase = unread.replacen("status = \"verbatim\"", "status = \"paraphrase\"", 1);
    assert_eq!(load_err(&paraphrase).key, "criteria[0].status");
    // Read, but verbatim without a quote.
    let no_quote = edit(
        t,
        "status = \"secondary\"\nsource = \"paper\"\nlocator = \"Sec. I\"\nquote = \"the active-power must change to oppose the phase jump\"",
        "status = \"verbatim\"\nsource = \"paper\"\nlocator = \"Sec. I\"",
    );
    assert_eq!(load_err(&no_quote).key, "criteria[0].quote");
    // The old key is refused, naming it.
    let old = t.replacen("status = \"secondary\"", "provenance = \"paper\"", 1);
    let e = load_err(&old);
    assert!(
        e.key.contains("provenance") && e.fix.contains("now `status`"),
        "{e}"
    );
}

#[test]
fn secondary_and_unverified_thresholds_warn_unless_the_pack_says_fail() {
    let p = pack("ercot-ags-esr");
    let on_fail = |id: &str| {
        p.criteria()
            .iter()
            .find(|c| c.id == id)
            .map(|c| (c.status, c.on_fail()))
            .unwrap()
    };
    assert_eq!(on_fail("peak"), (SourceStatus::Secondary, OnFail::Warn));
    assert_eq!(on_fail("rise"), (SourceStatus::Unverified, OnFail::Warn));
    assert_eq!(
        on_fail("stable-return"),
        (SourceStatus::Unverified, OnFail::Warn)
    );
    assert_eq!(
        on_fail("damped"),
        (SourceStatus::Interpretation, OnFail::Warn),
        "explicit"
    );
    let miso = pack("miso-bpm015-h");
    let settle = miso.criteria().iter().find(|c| c.id == "H-settle").unwrap();
    assert_eq!(
        (settle.status, settle.on_fail()),
        (SourceStatus::Interpretation, OnFail::Fail),
        "interpretation defaults to fail"
    );
    let forced = edit(
        text("ercot-ags-esr"),
        "status = \"unverified\"\nsource = \"paper\"\nlocator = \"Sec. I\"\nquote = \"the rise time",
        "on_fail = \"fail\"\nstatus = \"unverified\"\nsource = \"paper\"\nlocator = \"Sec. I\"\nquote = \"the rise time",
    );
    let p = RulePack::from_toml("forced.toml", &forced).unwrap();
    let rise = p.criteria().iter().find(|c| c.id == "rise").unwrap();
    assert_eq!(rise.on_fail(), OnFail::Fail, "the pack says otherwise");
}

#[test]
fn unknown_source_threshold_misuse_and_bad_classification_are_errors() {
    let t = text("ercot-ags-esr");
    let e = load_err(&edit(
        t,
        "source = \"paper\"\nlocator = \"Sec. V",
        "source = \"papr\"\nlocator = \"Sec. V",
    ));
    assert_eq!(e.key, "criteria[6].source", "{e}");
    let e = load_err(&edit(t, "metric = \"ocp_bound_consistency\"\n", "metric = \"ocp_bound_consistency\"\nthreshold = { max = { value = 1.0, unit = \"ratio\" } }\n"));
    assert_eq!(e.key, "criteria[6].threshold", "{e}");
    let e = load_err(&edit(
        t,
        "control_deficiency = [\"direction\",",
        "control_deficiency = [\"directon\",",
    ));
    assert_eq!(e.key, "classification.control_deficiency", "{e}");
}

#[test]
fn conflicting_measurement_parameters_are_a_load_error() {
    // A-rise asks for a 10 ms exemption while A-direction asks for half a cycle (8.33 ms).
    let bad = edit(
        text("two-tier"),
        "params = { fraction = 0.9, reference = \"first_peak\", exempt_initial = { value = 0.5, unit = \"cycle\" } }",
        "params = { fraction = 0.9, reference = \"first_peak\", exempt_initial = { value = 10.0, unit = \"ms\" } }",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[3].params", "{e}");
    assert!(e.message.contains("exempt_s"), "{e}");
}

// ---- measurement overrides and current limiting -----------------------------------------------

#[test]
fn measurement_overrides_follow_the_pack_and_apply_to_the_spec() {
    let o = pack("two-tier").measurement_overrides(60.0);
    assert!((o.exempt_s.expect("set") - 0.5 / 60.0).abs() < 1e-15);
    assert_eq!(o.initial_window_s, o.exempt_s);
    assert_eq!(o.peak_window_s, Some(0.5));
    assert_eq!(o.settle_band_pu, Some(0.02));
    assert_eq!(o.displaced_band_pu, Some(0.0));
    assert_eq!(o.cessation_pu, Some(0.05));
    assert!((o.pre_window_s.expect("set") - 0.1).abs() < 1e-15);
    assert_eq!(o.filter_tau_s, Some(0.001));
    let mut spec = MeasureSpec::new(-0.2, 60.0, 1.2, 0.0, 0.1);
    spec.peak_window_s = 9.0;
    o.apply(&mut spec);
    assert_eq!(spec.peak_window_s, 0.5);
    // At 50 Hz half a cycle is 10 ms.
    let o50 = pack("two-tier").measurement_overrides(50.0);
    assert!((o50.exempt_s.expect("set") - 0.01).abs() < 1e-15);
}

#[test]
fn current_limited_by_fraction_needs_the_minimum_duration() {
    let p = pack("two-tier"); // i_fraction, 0.98, 2 ms
    let m = good(); // t_lim_s = None, t0 = 1 s
    let time: Vec<f64> = (0..3000).map(|k| k as f64 * 1e-3).collect();
    let run = |from: usize, len: usize| -> Vec<f64> {
        (0..3000)
            .map(|k| {
                if (from..from + len).contains(&k) {
                    1.19
                } else {
                    1.0
                }
            })
            .collect()
    };
    assert!(
        p.current_limited(&m, 1.2, &time, &run(1100, 4)) == Some(true),
        "1.19 ≥ 0.98·1.2 for 3 ms"
    );
    assert!(
        p.current_limited(&m, 1.2, &time, &run(1100, 2)) == Some(false),
        "only 1 ms"
    );
    assert!(
        p.current_limited(&m, 1.2, &time, &run(500, 50)) == Some(false),
        "before the jump"
    );
    // Reaching the limiter threshold I_th (t_lim set) is not reaching the limit I_max.
    let mut at_ith = good();
    at_ith.t_lim_s = Some(0.004);
    assert_eq!(
        p.current_limited(&at_ith, 1.2, &time, &run(1100, 0)),
        Some(false),
        "I_th alone relaxes nothing"
    );
    assert_eq!(
        p.current_limited(&at_ith, 1.2, &[], &[]),
        None,
        "no |i2|: unknown"
    );
    assert_eq!(p.current_limited(&m, f64::NAN, &time, &run(1100, 4)), None);
}

#[test]
fn the_old_detection_rules_keyed_on_i_th_are_refused() {
    for old in ["either", "declared"] {
        let bad = edit(
            text("two-tier"),
            "detection = \"i_fraction\"",
            &format!("detection = \"{old}\""),
        );
        let e = load_err(&bad);
        assert_eq!(e.key, "current_limit.detection", "{e}");
        assert!(e.message.contains("I_max"), "{e}");
    }
}

// ---- applicability ------------------------------------------------------------------------------

const APPLICABILITY: &str = r#"
schema = "gfmcheck.rulepack/1"
[pack]
id = "applicability"
name = "applicability test"
version = "0.0.1"
code_document = "test"
code_revision = "1"
code_date = "2026"
status = "draft"
nominal_frequency_hz = 60.0
power_base = "rated_active_power"
[[pack.sources]]
id = "t"
title = "test"
read = false
[[criteria]]
id = "low-p"
metric = "peak_opposing_change"
threshold = { min = { value = 0.1, unit = "pu" } }
when = { p_pre_pu = { max = 0.5 } }
status = "interpretation"
source = "t"
[[criteria]]
id = "small-jump"
metric = "peak_opposing_change"
threshold = { min = { value = 0.1, unit = "pu" } }
when = { abs_delta_theta_deg = { min = 9.5, max = 10.5 } }
status = "interpretation"
source = "t"
[[criteria]]
id = "limited"
metric = "peak_opposing_change"
threshold = { min = { value = 0.1, unit = "pu" } }
when = { current_limited = true }
status = "interpretation"
source = "t"
[[criteria]]
id = "negative"
metric = "peak_opposing_change"
threshold = { min = { value = 0.1, unit = "pu" } }
when = { sign = "neg" }
status = "interpretation"
source = "t"
"#;

#[test]
fn applicability_selects_criteria() {
    let p =
        RulePack::from_toml("applicability.toml", APPLICABILITY).unwrap_or_else(|e| panic!("{e}"));
    let m = good();
    let na = Outcome::NotApplicable;
    let run = |dtheta: f64, p_pre: f64, limited: bool| {
        outcomes(&p.evaluate(&ctx(&m, dtheta, p_pre, limited)))
    };
    let expect = |v: [Outcome; 4]| -> Vec<(String, Outcome)> {
        ["low-p", "small-jump", "limited", "negative"]
            .iter()
            .map(|s| s.to_string())
            .zip(v)
            .collect()
    };
    use Outcome::Pass;
    assert_eq!(run(-10.0, 0.5, true), expect([Pass, Pass, Pass, Pass]));
    assert_eq!(
        run(-10.0, 0.51, true),
        expect([na, Pass, Pass, Pass]),
        "p_pre above the range"
    );
    assert_eq!(
        run(-25.0, 0.5, true),
        expect([Pass, na, Pass, Pass]),
        "|Δθ| outside [9.5, 10.5]"
    );
    assert_eq!(
        run(10.0, 0.5, false),
        expect([Pass, Pass, na, na]),
        "not limited, positive jump"
    );
    let r = p.evaluate(&ctx(&m, 10.0, 0.5, false));
    assert!(
        result(&r, "negative").note.contains("negative jumps"),
        "the reason is given"
    );
    assert_eq!(result(&r, "negative").value, None);
}

// ---- units ----------------------------------------------------------------------------------------

#[test]
fn pu_per_deg_scales_with_the_jump() {
    let p = pack("ercot-ags-esr");
    let mut m = good();
    m.peak_opposing_change_pu = 0.49;
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, false));
    let peak = result(&r, "peak");
    assert_eq!(peak.threshold, "≥ 0.5 pu (0.02 pu/deg × 25°)");
    assert_eq!(peak.result, Outcome::Warn, "secondary: warns");
    m.peak_opposing_change_pu = 0.51;
    assert_eq!(
        result(&p.evaluate(&ctx(&m, -25.0, 1.0, false)), "peak").result,
        Outcome::Pass
    );
    // 0.02 pu/deg × 10° = 0.2 pu exactly meets "≥ 0.2 pu".
    m.peak_opposing_change_pu = 0.2;
    let r = p.evaluate(&ctx(&m, 10.0, 1.0, false));
    assert_eq!(result(&r, "peak").threshold, "≥ 0.2 pu (0.02 pu/deg × 10°)");
    assert_eq!(result(&r, "peak").result, Outcome::Pass);
}

#[test]
fn cycle_is_one_over_the_nominal_frequency() {
    let p = pack("ercot-ags-esr");
    let mut m = good();
    m.rise_time_s = Some(0.0166);
    let r = p.evaluate(&ctx(&m, -10.0, 1.0, false));
    assert_eq!(
        result(&r, "rise").threshold,
        "≤ 0.01667 s (1 cycle at 60 Hz)"
    );
    assert_eq!(result(&r, "rise").result, Outcome::Pass);
    assert_eq!(result(&r, "rise").value_unit, "s");
    m.rise_time_s = Some(0.0168);
    assert_eq!(
        result(&p.evaluate(&ctx(&m, -10.0, 1.0, false)), "rise").result,
        Outcome::Warn
    );
    // At 50 Hz one cycle is 20 ms.
    let mut c = ctx(&m, -10.0, 1.0, false);
    c.f_nom_hz = 50.0;
    assert_eq!(result(&p.evaluate(&c), "rise").result, Outcome::Pass);
    assert_eq!(
        result(&p.evaluate(&c), "sustain").threshold,
        "≥ 0.06 s (3 cycles at 50 Hz)"
    );
}

#[test]
fn milliseconds_convert_to_seconds() {
    let p = pack("miso-bpm015-h");
    let mut m = good();
    m.p_pre_pu = 0.5;
    m.peak_opposing_change_pu = 0.25;
    m.rise_time_s = Some(0.014);
    let r = p.evaluate(&ctx(&m, -10.0, 0.5, false));
    assert_eq!(result(&r, "H-rise").threshold, "≤ 0.015 s (15 ms)");
    assert_eq!(result(&r, "H-rise").result, Outcome::Pass);
    assert_eq!(result(&r, "H-peak").result, Outcome::Pass);
    let i = pack("miso-bpm015-i").evaluate(&ctx(&m, -10.0, 0.5, false));
    assert_eq!(
        result(&i, "I-damped").result,
        Outcome::NotApplicable,
        "App. I is for ±25°"
    );
}

// ---- ERCOT ----------------------------------------------------------------------------------------

#[test]
fn ercot_response_meeting_every_criterion_passes_all() {
    let p = pack("ercot-ags-esr");
    let m = good();
    for dtheta in [-10.0, 10.0, -25.0, 25.0] {
        let r = p.evaluate(&ctx(&m, dtheta, 1.0, false));
        assert_eq!(r.len(), 7);
        for x in &r {
            let expected = if x.id == "damped" {
                Outcome::NotApplicable
            } else {
                Outcome::Pass
            };
            assert_eq!(x.result, expected, "{dtheta}°: {x:?}");
        }
        assert_eq!(p.classify(&r), None);
    }
}

#[test]
fn ercot_response_with_a_low_peak_fails_exactly_peak() {
    let p = pack("ercot-ags-esr");
    let mut m = good();
    m.peak_opposing_change_pu = 0.3; // needs 0.5 pu at 25°
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, false));
    let missed: Vec<&str> = r
        .iter()
        .filter(|x| x.decides())
        .map(|x| x.id.as_str())
        .collect();
    assert_eq!(missed, ["peak"]);
    let peak = result(&r, "peak");
    assert_eq!((peak.value, peak.result), (Some(0.3), Outcome::Warn));
    assert_eq!(peak.status.as_str(), "secondary");
    assert_eq!(peak.source, "paper");
    assert_eq!(peak.maps_to, Some("control_deficiency"));
    assert!(!peak.quote.is_empty() && !peak.source_title.is_empty());
    assert_eq!(p.classify(&r), Some("control_deficiency"));
}

/// ζ = 0.2 against the 0.3 threshold fails when it rests on two or more amplitude ratios or the
/// trace has settled; on one ratio of a trace that ends unsettled it is inconclusive, and a
/// growing oscillation (ζ < 0) fails however short the trace.
#[test]
fn one_ratio_of_an_unsettled_trace_leaves_damping_undecided() {
    let p = pack("miso-bpm015-i");
    let damped = |z: f64, half_waves: usize, settled: bool| {
        let mut m = good();
        m.damping_ratio = Some(z);
        m.damping_half_waves = half_waves;
        m.settling_time_s = settled.then_some(1.0);
        let r = p.evaluate(&ctx(&m, -25.0, 1.0, true));
        result(&r, "I-damped").result
    };
    assert_eq!(damped(0.2, 2, false), Outcome::Inconclusive);
    let mut m = good();
    (m.damping_ratio, m.damping_half_waves, m.settling_time_s) = (Some(0.2), 2, None);
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, true));
    assert!(!result(&r, "I-damped").trace_too_short, "never short");
    assert_eq!(damped(0.2, 3, false), Outcome::Fail);
    assert_eq!(damped(0.2, 2, true), Outcome::Fail);
    assert_eq!(damped(-0.05, 2, false), Outcome::Fail);
    assert_eq!(damped(0.5, 2, false), Outcome::Pass);
    // Not back near P_pre at the end: no decaying oscillation to wait for.
    let mut m = good();
    (m.damping_ratio, m.damping_half_waves) = (Some(0.2), 2);
    (m.settling_time_s, m.returns) = (None, false);
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, true));
    assert_eq!(result(&r, "I-damped").result, Outcome::Fail);
    assert!(!result(&r, "I-damped").trace_too_short);
}

/// An undecided criterion whose miss would not decide the class (AEMO's borrowed damping
/// ratio: `warn`, unmapped) does not make the class `inconclusive`; ERCOT's, mapped to
/// `control_deficiency`, does.
#[test]
fn only_a_deciding_criterion_left_undecided_makes_the_class_inconclusive() {
    use gfmcheck::verdict::{classify, Class, Evidence};
    let mut m = good();
    (m.damping_ratio, m.damping_half_waves, m.settling_time_s) = (Some(0.2), 2, None);
    let evidence = Evidence {
        i_max_declared_pu: 1.2,
        i_mono_pu: Some(1.5),
        i_mono_status: None,
        i_mono_measured_pu: None,
        filtered: false,
        dip_measured_pu: 0.0,
        limiting_phase: true,
        equivalent: None,
        geometric_dip_predicted_pu: 0.03,
        geometric_dip_measured_pu: 0.03,
        geometric_resolved: true,
        i2_max_pu: None,
        dtheta_unconfirmed: None,
        late_non_opposing_pu: 0.0,
        settles: true,
        momentary_cessation: Some(false),
        noise_pu: 1e-4,
        tol_rel: 0.15,
        case_mismatches: vec![],
        envelope_governs: false,
    };
    for (id, damped, undecided) in [
        ("aemo-gfm", "damped", false),
        ("ercot-ags-esr", "damped", true),
    ] {
        let r = pack(id).evaluate(&ctx(&m, -25.0, 1.0, true));
        assert_eq!(result(&r, damped).result, Outcome::Inconclusive, "{id}");
        let v = classify(&evidence, &[], &r, None);
        let names_it = v.reasons.iter().any(|x| x.contains(&format!("`{damped}`")));
        assert_eq!(names_it, undecided, "{id}: {:?} {:?}", v.class, v.reasons);
        assert_eq!(
            v.class == Class::Inconclusive,
            undecided,
            "{id}: {:?}",
            v.reasons
        );
    }
}

#[test]
fn ercot_current_limited_test_is_judged_on_stable_return_only() {
    let p = pack("ercot-ags-esr");
    let mut m = good();
    m.peak_opposing_change_pu = 0.1;
    m.rise_time_s = None;
    m.displaced_s = None;
    m.damping_ratio = Some(0.1);
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, true));
    let o = |id| result(&r, id).result;
    for id in ["direction", "peak", "rise", "sustain"] {
        assert_eq!(o(id), Outcome::NotApplicable, "{id}");
    }
    assert_eq!(o("stable-return"), Outcome::Pass);
    assert_eq!(o("damped"), Outcome::Warn, "on_fail = warn");
}

// ---- two-tier -------------------------------------------------------------------------------------

#[test]
fn two_tier_picks_tier_a_at_reduced_dispatch() {
    let p = pack("two-tier");
    let mut m = good();
    m.p_pre_pu = 0.5;
    let r = p.evaluate(&ctx(&m, -10.0, 0.5, false));
    for x in &r {
        let expected = if x.id.starts_with("A-") || x.id == "bound-sanity" {
            Outcome::Pass
        } else {
            Outcome::NotApplicable
        };
        assert_eq!(x.result, expected, "{x:?}");
    }
}

#[test]
fn two_tier_picks_tier_b_at_rated_dispatch() {
    let p = pack("two-tier");
    let mut m = good();
    m.t_lim_s = Some(0.003);
    m.i2_max_pu = Some(1.2);
    m.dip_window_pu = 0.11;
    m.peak_opposing_change_pu = 0.05; // would fail tier A: irrelevant at rated dispatch
    let time: Vec<f64> = (0..3000).map(|k| k as f64 * 1e-3).collect();
    let p_poi = vec![1.0; 3000];
    let i2 = vec![1.0; 3000];
    let mut c = ctx(&m, -25.0, 1.0, true);
    c.dip_bound_pu = Some(0.1);
    (c.time_s, c.p_poi_pu, c.i2_pu) = (&time, &p_poi, &i2);
    let r = p.evaluate(&c);
    for x in &r {
        let expected = if x.id.starts_with("B-") || x.id == "bound-sanity" {
            Outcome::Pass
        } else {
            Outcome::NotApplicable
        };
        assert_eq!(x.result, expected, "{x:?}");
    }
    let ratio = result(&r, "B-dip-vs-bound");
    assert!((ratio.value.expect("ratio") - 1.1).abs() < 1e-12);
    assert_eq!(ratio.threshold, "≤ 1.15");
    assert_eq!(p.tolerance_rel(), 0.15);
    // A dip 30 % deeper than the bound: a warning, reported only (the class is made in
    // current, src/verdict.rs), so the pack maps it to no class.
    let deeper = Measurements {
        dip_window_pu: 0.13,
        ..m.clone()
    };
    let r = p.evaluate(&Context { m: &deeper, ..c });
    assert_eq!(result(&r, "B-dip-vs-bound").result, Outcome::Warn);
    assert_eq!(result(&r, "B-dip-vs-bound").maps_to, None);
    assert_eq!(p.classify(&r), None);
}

#[test]
fn two_tier_limiting_at_reduced_dispatch_is_a_margin_warning() {
    let p = pack("two-tier");
    let mut m = good();
    m.p_pre_pu = 0.5;
    let r = p.evaluate(&ctx(&m, -25.0, 0.5, true));
    assert_eq!(result(&r, "A-no-limit").result, Outcome::Warn);
    assert_eq!(result(&r, "A-peak").result, Outcome::NotApplicable);
    assert_eq!(p.classify(&r), Some("insufficient_margin"));
}

// ---- bound, trip, cessation -----------------------------------------------------------------------

#[test]
fn data_beating_the_bound_or_the_declared_current_is_inconsistent() {
    let p = pack("two-tier");
    let m = Measurements {
        dip_window_pu: 0.05,
        ..good()
    };
    let mut c = ctx(&m, -25.0, 1.0, true);
    c.dip_bound_pu = Some(0.1);
    let r = p.evaluate(&c);
    let s = result(&r, "bound-sanity");
    assert_eq!(s.result, Outcome::Warn, "reported only");
    assert!((s.value.expect("shortfall") - 0.05).abs() < 1e-12);
    assert_eq!(p.classify(&r), None);
    // Within the 0.01 pu tolerance of the bound, but 0.05 pu above the declared I_max.
    let over = Measurements {
        dip_window_pu: 0.095,
        i2_max_pu: Some(1.25),
        ..m.clone()
    };
    assert_eq!(
        result(&p.evaluate(&Context { m: &over, ..c }), "bound-sanity").result,
        Outcome::Warn
    );
    let within = Measurements {
        i2_max_pu: Some(1.205),
        ..over.clone()
    };
    assert_eq!(
        result(&p.evaluate(&Context { m: &within, ..c }), "bound-sanity").result,
        Outcome::Pass
    );
}

#[test]
fn dip_vs_bound_is_not_applicable_without_a_bound() {
    let p = pack("two-tier");
    let m = good();
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, true));
    assert_eq!(result(&r, "B-dip-vs-bound").result, Outcome::NotApplicable);
}

#[test]
fn a_trip_and_a_current_block_are_detected_from_the_series() {
    let p = pack("miso-bpm015-i");
    let m = good();
    let time: Vec<f64> = (0..3000).map(|k| k as f64 * 1e-3).collect();
    let p_poi = vec![1.0; 3000];
    let mut i2 = vec![1.0; 3000];
    let mut c = ctx(&m, -25.0, 1.0, false);
    (c.time_s, c.p_poi_pu, c.i2_pu) = (&time, &p_poi, &i2);
    let r = p.evaluate(&c);
    assert_eq!(result(&r, "I-no-trip").result, Outcome::Pass);
    assert_eq!(result(&r, "I-no-mc").result, Outcome::Pass);
    // The plant disconnects 2.5 s into the trace.
    i2[2500..].iter_mut().for_each(|x| *x = 0.0);
    let mut tripped = m.clone();
    tripped.min_i2_pu = Some(0.0);
    tripped.momentary_cessation = Some(true);
    let mut c = ctx(&tripped, -25.0, 1.0, false);
    (c.time_s, c.p_poi_pu, c.i2_pu) = (&time, &p_poi, &i2);
    let r = p.evaluate(&c);
    assert_eq!(result(&r, "I-no-trip").result, Outcome::Fail);
    assert_eq!(result(&r, "I-no-mc").result, Outcome::Fail);
    // Without the series no_trip cannot be judged: inconclusive (never a silent pass).
    let r = p.evaluate(&ctx(&m, -25.0, 1.0, false));
    assert_eq!(result(&r, "I-no-trip").result, Outcome::Inconclusive);
    assert!(result(&r, "I-no-trip").note.contains("not evaluated"));
}

/// P not back at the end, the current flowing: a fail on a trace running 2 s past the jump,
/// inconclusive on one that ends 0.3 s after it (before `return_within`, 0.5 s by default),
/// and a fail on that short trace again once |i2| shows the trip.
#[test]
fn p_not_back_on_a_short_trace_is_no_trip() {
    let p = pack("miso-bpm015-i");
    let away = Measurements {
        returns: false,
        ..good()
    };
    let outcome = |n: usize, i2: &[f64]| {
        let time: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let p_poi = vec![1.0; n];
        let mut c = ctx(&away, -25.0, 1.0, false);
        (c.time_s, c.p_poi_pu, c.i2_pu) = (&time, &p_poi, &i2[..n]);
        result(&p.evaluate(&c), "I-no-trip").result
    };
    let flowing = vec![1.0; 3000];
    assert_eq!(outcome(3000, &flowing), Outcome::Fail);
    assert_eq!(outcome(1300, &flowing), Outcome::Inconclusive);
    let mut cut = flowing.clone();
    cut[1150..].iter_mut().for_each(|x| *x = 0.0);
    assert_eq!(outcome(1300, &cut), Outcome::Fail);
}

#[test]
fn info_criteria_warn_but_never_classify() {
    let p = pack("aemo-gfm");
    let mut m = good();
    m.p_pre_pu = 0.5;
    m.rise_time_s = Some(0.03); // misses the secondary 15 ms
    let r = p.evaluate(&ctx(&m, -10.0, 0.5, false));
    let rise = result(&r, "rise-10");
    assert_eq!((rise.result, rise.severity), (Outcome::Warn, OnFail::Warn));
    assert_eq!(rise.maps_to, None, "AEMO's criteria decide no class");
    assert_eq!(p.classify(&r), None);
    let e = pack("rte-dycov-1c548a69").evaluate(&ctx(&m, -6.0, 0.5, false));
    let physical = result(&e, "envelope-physical");
    assert_eq!(physical.severity, OnFail::Info);
    assert_eq!(p.classify(&e), None);
}

// ---- envelope -------------------------------------------------------------------------------------

/// The RTE pack's envelope parameters for a −6.0161° jump at SCR 10 from P0 = 0.5 pu, with
/// the event at `te` on a 1 ms axis to `t_end`.
fn rte_envelope(te: f64, t_end: f64) -> envelope::Envelope {
    let p = EnvelopeParams {
        d: 152.0,
        h_s: 2.0,
        xeff_pu: 0.25,
        scr: 10.0,
        dtheta_rad: (-6.0161f64).to_radians(),
        p0_pu: 0.5,
        ratio_min: 0.9,
        ratio_max: 1.1,
        margin_high: 0.5,
        margin_low: 0.5,
        tunnel_pn_pu: 0.02,
        tunnel_variation: 0.05,
        p_min_pu: -1.0,
        p_max_pu: 1.0,
        event_time_s: te,
        emt_delay_s: 0.02,
        wb_rad_s: envelope::DYCOV_WB_RAD_S,
        u0_pu: 1.0,
        ugr_pu: 1.0,
    };
    envelope::compute(&p, t_end, 1e-3, Compat::Physical).expect("valid envelope")
}

fn envelope_ctx<'a>(
    m: &'a Measurements,
    env: &'a envelope::Envelope,
    p_poi: &'a [f64],
    i2: &'a [f64],
) -> Context<'a> {
    let mut c = ctx(m, -6.0161, 0.5, false);
    (c.scr, c.f_nom_hz) = (Some(10.0), 50.0);
    (c.time_s, c.p_poi_pu, c.i2_pu) = (&env.time_s, p_poi, i2);
    c.unit = gfmcheck::declaration::UnitSection {
        d: Some(152.0),
        h_s: Some(2.0),
        xeff_pu: Some(0.25),
        phase_jump_power_pu: None,
    };
    c
}

#[test]
fn envelope_passes_on_its_nominal_curve_and_fails_outside() {
    let p = pack("rte-dycov-1c548a69");
    let env = rte_envelope(1.0, 11.0);
    let mut m = good();
    (m.t0_s, m.p_pre_pu) = (1.0, 0.5);
    let i2 = vec![0.5; env.time_s.len()];
    let r = p.evaluate(&envelope_ctx(&m, &env, &env.p_pcc_pu, &i2));
    let e = result(&r, "envelope-physical");
    assert_eq!(e.result, Outcome::Pass, "{e:?}");
    assert_eq!(e.value, Some(0.0));
    assert!(
        e.threshold.contains("t0 + 0.02 s to t0 + 10 s"),
        "{}",
        e.threshold
    );
    // 0.4 pu too low from 1.2 s to 1.3 s (0.2-0.3 s after the jump): below P0 − tunnel.
    let mut pushed = env.p_pcc_pu.clone();
    for (p, &t) in pushed.iter_mut().zip(&env.time_s) {
        if (1.2..1.3).contains(&t) {
            *p -= 0.4;
        }
    }
    let r = p.evaluate(&envelope_ctx(&m, &env, &pushed, &i2));
    let e = result(&r, "envelope-physical");
    assert_eq!(e.result, Outcome::Warn, "{e:?}");
    assert!(e.value.expect("worst excursion") > 0.0);
    assert!(e.note.contains("first violation t0 + 0.2"), "{}", e.note);
}

/// A trace that ends before the envelope's horizon is inconclusive for it, even when every
/// sample it has lies inside the band; a miss inside the trace is still a miss.
#[test]
fn a_trace_shorter_than_the_horizon_is_inconclusive() {
    let p = pack("rte-dycov-1c548a69");
    let env = rte_envelope(1.0, 1.3);
    let mut m = good();
    (m.t0_s, m.p_pre_pu) = (1.0, 0.5);
    let i2 = vec![0.5; env.time_s.len()];
    let r = p.evaluate(&envelope_ctx(&m, &env, &env.p_pcc_pu, &i2));
    let e = result(&r, "envelope-physical");
    assert_eq!(e.result, Outcome::Inconclusive, "{e:?}");
    assert!(
        e.note.contains("before the span the pack requires (1 s)"),
        "{}",
        e.note
    );
    let mut pushed = env.p_pcc_pu.clone();
    pushed.iter_mut().skip(1200).for_each(|p| *p -= 0.4);
    let r = p.evaluate(&envelope_ctx(&m, &env, &pushed, &i2));
    assert_eq!(result(&r, "envelope-physical").result, Outcome::Warn);
}

#[test]
fn the_envelope_is_the_units_own_or_inconclusive() {
    let p = pack("rte-dycov-1c548a69");
    let env = rte_envelope(1.0, 11.0);
    let mut m = good();
    (m.t0_s, m.p_pre_pu) = (1.0, 0.5);
    let i2 = vec![0.5; env.time_s.len()];
    let mut c = envelope_ctx(&m, &env, &env.p_pcc_pu, &i2);
    c.unit.h_s = None;
    let r = p.evaluate(&c);
    for id in ["envelope", "envelope-physical"] {
        let e = result(&r, id);
        assert_eq!(e.result, Outcome::Inconclusive, "{e:?}");
        assert!(e.note.contains("--unit-h"), "{}", e.note);
    }
}

#[test]
fn envelope_without_a_series_is_not_a_silent_pass() {
    let p = pack("rte-dycov-1c548a69");
    let m = good();
    let r = p.evaluate(&ctx(&m, -6.0161, 0.5, false));
    assert_eq!(result(&r, "envelope").result, Outcome::Inconclusive);
    assert_eq!(
        result(&r, "envelope-physical").result,
        Outcome::Inconclusive
    );
}

#[test]
fn envelope_parameters_are_validated_at_load() {
    let bad = edit(
        text("rte-dycov-1c548a69"),
        "id = \"envelope\"\nmetric = \"envelope\"\nparams = { ratio_min = 0.9,",
        "id = \"envelope\"\nmetric = \"envelope\"\nparams = { h_s = 0.0, ratio_min = 0.9,",
    );
    let e = load_err(&bad);
    assert_eq!(e.key, "criteria[0].params.h_s", "{e}");
}

fn declared(f: f64, scr: f64, xr: f64, p_pre: f64, dtheta: f64) -> DeclaredTest {
    DeclaredTest {
        f_nom_hz: f,
        scr,
        x_over_r: xr,
        p_pre_pu: p_pre,
        q_pre_pu: 0.0,
        dtheta_deg: dtheta,
        measurement_point: Some(gfmcheck::conditions::MeasurementPoint::Pom),
        xeff_pu: None,
    }
}

fn item(c: &rules::CaseCheck, q: &str) -> ItemResult {
    c.items.iter().find(|i| i.quantity == q).unwrap().result
}

#[test]
fn case_check_compares_every_declared_condition_with_the_case() {
    let p = pack("miso-bpm015-i");
    let ok = p.case_check(&declared(60.0, 3.0, 5.0, 1.0, -25.0));
    assert!(ok.matches, "{ok:?}");
    assert_eq!((ok.case.as_deref(), ok.step), (Some("I-pj25"), Some(1)));
    // App. I specifies X/R 5: a run at X/R 6 is not App. I's test, and says so.
    let xr6 = p.case_check(&declared(60.0, 3.0, 6.0, 1.0, 25.0));
    assert!(!xr6.matches);
    assert_eq!(item(&xr6, "x_over_r"), ItemResult::Mismatch);
    assert_eq!(item(&xr6, "delta_theta_deg"), ItemResult::Match);
    assert_eq!(xr6.step, Some(2));
    assert_eq!(xr6.mismatches(), ["x_over_r 6 vs 5 ± 10 % (case I-pj25)"]);
    // Everything off at once.
    let all = p.case_check(&DeclaredTest {
        measurement_point: Some(gfmcheck::conditions::MeasurementPoint::Poi),
        q_pre_pu: 0.2,
        ..declared(50.0, 2.0, 6.0, 0.3, -30.0)
    });
    let bad: Vec<&str> = all
        .items
        .iter()
        .filter(|i| i.result == ItemResult::Mismatch)
        .map(|i| i.quantity)
        .collect();
    assert_eq!(
        bad,
        [
            "delta_theta_deg",
            "f_nom_hz",
            "scr",
            "x_over_r",
            "p_pre_pu",
            "q_pre_pu",
            "measurement_point"
        ]
    );
    // Not declared is reported, not counted as a mismatch.
    let undeclared = p.case_check(&DeclaredTest {
        measurement_point: None,
        ..declared(60.0, 3.0, 5.0, 1.0, -25.0)
    });
    assert!(undeclared.matches);
    assert_eq!(
        item(&undeclared, "measurement_point"),
        ItemResult::NotDeclared
    );
}

#[test]
fn rte_cases_size_the_jump_from_x_tot() {
    // DeltaPhase = k·(Xeff + 1/SCR) rad with the PCS's Xeff 0.25 at @1c548a69: +0.3 at SCR 10
    // is 0.3·0.35 rad = 6.0161°, −0.3 at SCR 2 is −0.3·0.75 rad = −12.8916°.
    let p = pack("rte-dycov-1c548a69");
    let rte = |scr: f64, p0: f64, dtheta: f64, xeff: Option<f64>| {
        p.case_check(&DeclaredTest {
            measurement_point: Some(gfmcheck::conditions::MeasurementPoint::Poi),
            xeff_pu: xeff,
            ..declared(50.0, scr, 6.0, p0, dtheta)
        })
    };
    let s1 = rte(10.0, 0.5, (0.3f64 * 0.35).to_degrees(), Some(0.25));
    assert!(s1.matches, "{s1:?}");
    assert_eq!(s1.case.as_deref(), Some("S_VolAngStep1.OC2"));
    let s3 = rte(2.0, -0.95, -(0.3f64 * 0.75).to_degrees(), Some(0.25));
    assert!(s3.matches, "{s3:?}");
    assert_eq!(s3.case.as_deref(), Some("S_VolAngStep3.OC7"));
    // The unit's Xeff differs from the PCS's: reported against the case.
    let other = rte(10.0, 0.5, (0.3f64 * 0.35).to_degrees(), Some(0.06));
    assert_eq!(item(&other, "xeff_pu"), ItemResult::Mismatch);
    // A jump that is no step of the PCS at SCR 10 is compared with the nearest step.
    let off = rte(10.0, 0.5, 8.0, Some(0.25));
    assert_eq!(item(&off, "delta_theta_deg"), ItemResult::Mismatch);
    assert_eq!(off.case.as_deref(), Some("S_VolAngStep1.OC2"));
    let neg = rte(10.0, 0.5, -5.0, Some(0.25));
    assert_eq!(
        neg.case.as_deref(),
        Some("S_VolAngStep2.OC2"),
        "−6.016°, not +6.016°"
    );
}

/// A table header followed by a comment still places the error on its line (the old text
/// scanner missed it).
#[test]
fn header_with_a_comment_keeps_its_line() {
    let (file, text) = rules::builtin("two-tier").unwrap();
    let _ = file;
    let bad = text.replacen(
        "[classification]",
        "[classification] # the verdict lists",
        1,
    ) + "";
    let bad = bad.replacen("tolerance_rel = 0.15", "tolerance_rel = 7.0", 1);
    let e = load_err(&bad);
    let line = bad
        .lines()
        .position(|l| l.contains("tolerance_rel = 7.0"))
        .map(|i| i + 1);
    assert_eq!(e.key, "classification.tolerance_rel", "{e}");
    assert_eq!(e.line(), line, "{e}");
}

/// rules/README.md tabulates every shipped criterion with its status and the version of its
/// source that was read; the table is the packs' own data.
#[test]
fn readme_status_table_matches_the_packs() {
    let readme = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("rules/README.md"),
    )
    .unwrap();
    let start = readme.find("<!-- status-table -->").expect("marker");
    let end = readme.find("<!-- /status-table -->").expect("marker");
    let table: Vec<&str> = readme[start..end]
        .lines()
        .filter(|l| l.starts_with("| `"))
        .collect();
    let mut want = Vec::new();
    for id in rules::builtin_list() {
        let p = pack(id);
        for c in p.criteria() {
            let s = p.source(&c.source).unwrap();
            let rev = if s.revision.is_empty() {
                "—"
            } else {
                &s.revision
            };
            want.push(format!(
                "| `{id}` | `{}` | {} | `{}` | {rev} |",
                c.id, c.status, c.source
            ));
        }
    }
    assert_eq!(table, want);
}

// ---- late-response and current metrics, on series with known answers -------------------------

const SERIES_PACK: &str = r#"
schema = "gfmcheck.rulepack/1"
[pack]
id = "series"
name = "series metrics"
version = "0.0.1"
code_document = "test"
code_revision = "1"
code_date = "2026"
status = "draft"
nominal_frequency_hz = 50.0
power_base = "rated_active_power"
[[pack.sources]]
id = "t"
title = "test"
read = false
[[criteria]]
id = "settled"
metric = "oscillation_settled"
threshold = { max = { value = 0.02, unit = "pu" } }
params = { at = { value = 3.0, unit = "s" }, window = { value = 0.5, unit = "s" } }
status = "interpretation"
source = "t"
[[criteria]]
id = "distortion"
metric = "distortion_dissipates"
threshold = { max = { value = 0.5, unit = "ratio" } }
params = { window = { value = 0.5, unit = "s" }, exempt_initial = { value = 0.0, unit = "s" } }
status = "interpretation"
source = "t"
[[criteria]]
id = "pjp"
metric = "phase_jump_power"
threshold = { min = { value = 0.9, unit = "ratio" } }
params = { window = { value = 5.0, unit = "ms" } }
status = "interpretation"
source = "t"
[[criteria]]
id = "recording"
metric = "sample_interval"
threshold = { max = { value = 1.0, unit = "ms" } }
status = "interpretation"
source = "t"
[[criteria]]
id = "response"
metric = "current_response"
threshold = { min = { value = 0.5, unit = "ratio" } }
params = { window = { value = 10.0, unit = "ms" } }
status = "interpretation"
source = "t"
[[criteria]]
id = "clipping"
metric = "limit_duration"
threshold = { max = { value = 40.0, unit = "ms" } }
status = "interpretation"
source = "t"
"#;

/// A 4 s trace at 0.5 ms with the jump at t0 = 1 s: P = 0.5 + A(t)·sin(2π·100 t) after the
/// jump (a 100 Hz ripple, two per 50 Hz cycle, whose one-cycle mean is 0) with
/// A = 0.1·e^{−(t−t0)/τ}; |i2| rises to 1.3 pu (held 30 ms at the 1.2 pu limit), the ideal
/// rises twice as far.
fn series_case(tau: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..8001).map(|k| k as f64 * 5e-4).collect();
    let amp = |x: f64| {
        if x < 1.0 {
            0.0
        } else {
            0.1 * (-(x - 1.0) / tau).exp()
        }
    };
    let p = t
        .iter()
        .map(|&x| 0.5 + amp(x) * (2.0 * std::f64::consts::PI * 100.0 * x).sin())
        .collect();
    let i2 = t
        .iter()
        .map(|&x| match x - 1.0 {
            d if d < 0.0 => 0.5,
            d if d < 0.004 => 0.5 + 0.7 * d / 0.004,
            d if d < 0.034 => 1.2,
            _ => 0.6,
        })
        .collect();
    let ideal = t
        .iter()
        .map(|&x| {
            if x < 1.0 {
                0.5
            } else {
                0.5 + 2.0 * 0.7 * ((x - 1.0) / 0.004).min(1.0)
            }
        })
        .collect();
    (t, p, i2, ideal)
}

#[test]
fn late_and_current_metrics_read_known_answers() {
    let p = RulePack::from_toml("series.toml", SERIES_PACK).unwrap_or_else(|e| panic!("{e}"));
    let mut m = good();
    (m.t0_s, m.p_pre_pu) = (1.0, 0.5);
    let run = |tau: f64, unit: gfmcheck::declaration::UnitSection| {
        let (t, pw, i2, ideal) = series_case(tau);
        let mut c = ctx(&m, -5.0, 0.5, false);
        c.f_nom_hz = 50.0;
        (c.time_s, c.p_poi_pu, c.i2_pu, c.ideal_i2_pu) = (&t, &pw, &i2, &ideal);
        c.unit = unit;
        p.evaluate(&c)
    };
    let unit = gfmcheck::declaration::UnitSection {
        phase_jump_power_pu: Some(0.1),
        ..Default::default()
    };
    let r = run(0.2, unit);
    // Settled over t0 + [2.5, 3] s: the ripple's amplitude there starts at 0.1·e^{−2.5/τ}, and
    // a 100 Hz crest and trough follow within 10 ms: peak-to-peak ≈ 2·0.1·e^{−12.5}.
    let settled = result(&r, "settled");
    assert_eq!(settled.result, Outcome::Pass);
    let want = 2.0 * 0.1 * (-2.5f64 / 0.2).exp();
    assert!(
        (settled.value.unwrap() / want - 1.0).abs() < 0.05,
        "{settled:?}"
    );
    // RMS of A·sin over a window ∝ sqrt(mean A²): the last window (t0 + [2.5, 3] s) over the
    // first (t0 + [0, 0.5] s), both 0.5 s long, is e^{−2.5/τ}, to the moving average's edge
    // effect at the jump (a few %).
    let d = result(&r, "distortion");
    assert_eq!(d.result, Outcome::Pass);
    assert!(
        (d.value.unwrap() / (-2.5f64 / 0.2).exp() - 1.0).abs() < 0.05,
        "{d:?}"
    );
    // A slowly decaying ripple does not dissipate.
    let slow = run(50.0, unit);
    assert_eq!(result(&slow, "distortion").result, Outcome::Fail);
    assert_eq!(result(&slow, "settled").result, Outcome::Fail);
    // Phase jump power: the opposing change within 5 ms is the ripple's crest, 0.1·e^{−t/τ}
    // near t − t0 = 2.5 ms (sin = 1): ratio ≈ 0.1·e^{−0.0125}/0.1.
    let pjp = result(&r, "pjp");
    assert!(
        (pjp.value.unwrap() - (-0.0025f64 / 0.2).exp()).abs() < 1e-3,
        "{pjp:?}"
    );
    assert_eq!(pjp.result, Outcome::Pass);
    let undeclared = run(0.2, Default::default());
    assert_eq!(result(&undeclared, "pjp").result, Outcome::Inconclusive);
    let step = result(&r, "recording").value.unwrap();
    assert!((step - 5e-4).abs() < 1e-12, "{step}");
    // |i2| rises 0.7 pu within 10 ms, the ideal capped at I_max (1.2) 0.7 pu too: ratio 1; the
    // 30 ms at 1.2 pu (≥ 0.98·1.2) is the clipping time.
    let resp = result(&r, "response");
    assert!((resp.value.unwrap() - 1.0).abs() < 1e-9, "{resp:?}");
    let clip = result(&r, "clipping");
    assert!((clip.value.unwrap() - 0.030).abs() < 1.1e-3, "{clip:?}");
    assert_eq!(clip.result, Outcome::Pass);
}

#[test]
fn late_metrics_on_a_short_trace_are_inconclusive() {
    let p = RulePack::from_toml("series.toml", SERIES_PACK).unwrap();
    let mut m = good();
    (m.t0_s, m.p_pre_pu) = (1.0, 0.5);
    let (t, pw, i2, ideal) = series_case(0.2);
    let n = 4001; // to 2 s: before `at` = 3 s, and too short for two 0.5 s windows after 1 s
    let mut c = ctx(&m, -5.0, 0.5, false);
    (c.time_s, c.p_poi_pu, c.i2_pu, c.ideal_i2_pu) = (&t[..n], &pw[..n], &i2[..n], &ideal[..n]);
    let r = p.evaluate(&c);
    assert_eq!(result(&r, "settled").result, Outcome::Inconclusive);
    assert!(result(&r, "settled").note.contains("before t0 + 3 s"));
    let short = 2601; // 1.3 s: one window after the jump, not two
    (c.time_s, c.p_poi_pu, c.i2_pu, c.ideal_i2_pu) =
        (&t[..short], &pw[..short], &i2[..short], &ideal[..short]);
    assert_eq!(
        result(&p.evaluate(&c), "distortion").result,
        Outcome::Inconclusive
    );
}

/// Without |i2| the current-limit state is unknown: a criterion keyed on it keeps its pass (it
/// applies, or it does not count), and a miss is `inconclusive` (it may not count).
#[test]
fn unknown_current_limit_keeps_passes_and_makes_misses_inconclusive() {
    let p = pack("ercot-ags-esr");
    let m = good();
    let mut c = ctx(&m, -25.0, 1.0, false);
    c.current_limited = None;
    let r = p.evaluate(&c);
    assert_eq!(result(&r, "peak").result, Outcome::Pass);
    assert_eq!(result(&r, "damped").result, Outcome::Pass, "ζ 0.5 ≥ 0.3");
    let low = Measurements {
        peak_opposing_change_pu: 0.3,
        damping_ratio: Some(0.1),
        damping_half_waves: 4,
        ..good()
    };
    let r = p.evaluate(&Context { m: &low, ..c });
    for id in ["peak", "damped"] {
        let x = result(&r, id);
        assert_eq!(x.result, Outcome::Inconclusive, "{x:?}");
        assert!(
            x.note
                .contains("cannot be told whether the test reached I_max"),
            "{}",
            x.note
        );
    }
    assert_eq!(
        result(&r, "stable-return").result,
        Outcome::Pass,
        "not keyed on the limit"
    );
}

#[test]
fn classification_lists_each_deciding_criterion_once() {
    let t = text("ercot-ags-esr");
    let twice = edit(
        t,
        "control_deficiency = [\"direction\", \"peak\", \"damped\"]",
        "control_deficiency = [\"direction\", \"peak\", \"damped\"]\ninsufficient_margin = [\"peak\"]",
    );
    assert!(load_err(&twice).message.contains("listed twice"));
    let info = edit(
        text("rte-dycov-1c548a69"),
        "control_deficiency = [\"envelope\"]",
        "control_deficiency = [\"envelope\", \"envelope-physical\"]",
    );
    assert!(load_err(&info).message.contains("never decides"));
    let bound = edit(
        t,
        "control_deficiency = [\"direction\", \"peak\", \"damped\"]",
        "control_deficiency = [\"direction\", \"peak\", \"damped\", \"bound-sanity\"]",
    );
    assert!(load_err(&bound).message.contains("cannot decide a class"));
    let span = text("rte-dycov-1c548a69").replacen(
        "min_span = { value = 1.0, unit = \"s\" }",
        "min_span = { value = 11.0, unit = \"s\" }",
        1,
    );
    assert_eq!(load_err(&span).key, "criteria[0].params.min_span");
}

/// A miss that a longer trace could turn into a pass is `inconclusive`; the same miss on a
/// trace that covers the criterion's window is a miss. The response: P rises 0.1 pu by
/// t0 + 20 ms and holds there until the end of the trace.
#[test]
fn misses_inside_a_short_trace_are_inconclusive() {
    let p = pack("ercot-ags-esr");
    let m = Measurements {
        peak_opposing_change_pu: 0.1, // needs 0.5 pu at 25°, over a 0.5 s window
        rise_time_s: None,            // never reached 90 % (needs ≤ 1 cycle)
        displaced_s: Some(0.29),      // from the rise... none
        settling_time_s: None,        // not settled at the end (needs ≤ 5 s)
        ..good()
    };
    let run = |end_s: f64| {
        let time: Vec<f64> = (0..=((end_s - 0.9) / 1e-3).round() as usize)
            .map(|k| 0.9 + k as f64 * 1e-3)
            .collect();
        let flat = vec![1.0; time.len()];
        let mut c = ctx(&m, -25.0, 1.0, false);
        (c.time_s, c.p_poi_pu, c.i2_pu) = (&time, &flat, &flat);
        p.evaluate(&c)
            .into_iter()
            .map(|r| (r.id, r.result, r.trace_too_short))
            .collect::<Vec<_>>()
    };
    let get = |rows: &[(String, Outcome, bool)], id: &str| {
        rows.iter().find(|r| r.0 == id).map(|r| (r.1, r.2)).unwrap()
    };
    // t0 = 1 s; the trace ends 0.2 s after the jump: inside the peak window and the 5 s
    // settling limit, past the one-cycle rise limit.
    let short = run(1.2);
    assert_eq!(get(&short, "peak"), (Outcome::Inconclusive, true));
    assert_eq!(get(&short, "stable-return"), (Outcome::Inconclusive, true));
    assert_eq!(
        get(&short, "rise"),
        (Outcome::Warn, false),
        "one cycle is inside the trace"
    );
    // Past every window: the misses are misses.
    let long = run(7.0);
    assert_eq!(get(&long, "peak"), (Outcome::Warn, false));
    assert_eq!(get(&long, "stable-return"), (Outcome::Warn, false));
}

/// `[consistency]` tolerances are finite and ≥ 0 (the jump angle's > 0): a NaN source-range
/// or a zero angle tolerance is refused at load, naming the key, not met mid-check.
#[test]
fn consistency_tolerances_are_validated_at_load() {
    for (line, key) in [
        ("jump_angle_deg = 0.0", "consistency.jump_angle_deg"),
        ("source_x_max_pu = nan", "consistency.source_x_max_pu"),
        ("i_eq_pu = -0.02", "consistency.i_eq_pu"),
    ] {
        let bad = format!("{}\n[consistency]\n{line}\n", text("ercot-ags-esr"));
        let e = load_err(&bad);
        assert_eq!(e.key, key, "{e}");
    }
    let ok = format!(
        "{}\n[consistency]\njump_angle_deg = 3.0\n",
        text("ercot-ags-esr")
    );
    assert_eq!(
        RulePack::from_toml("t.toml", &ok)
            .unwrap()
            .consistency()
            .jump_angle_deg,
        3.0
    );
}
