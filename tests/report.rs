//! The report renderer: a hand-built `CheckReport` rendered as Markdown, HTML and JSON. Checks
//! the first screen, self-containment, escaping of input text, determinism, the JSON keys and
//! edge cases (huge values, empty series, no bound, a 1M-sample trace).

use gfmcheck::bound::BoundSettings;
use gfmcheck::check::{
    BoundSummary, CheckReport, Robustness, Series, Traceability, Variation, SCHEMA_VERSION,
};
use gfmcheck::conditions::TestConditions;
use gfmcheck::dip::proposition1;
use gfmcheck::measure::Measurements;
use gfmcheck::plant::Plant;
use gfmcheck::report::{render, ReportFormat};
use gfmcheck::rules::{CaseCheck, CriterionResult, OnFail, Outcome, SourceStatus};
use gfmcheck::verdict::Class;

const XSS: &str = "<script>alert(1)</script>";

fn criterion(
    id: &str,
    metric: &str,
    result: Outcome,
    value: Option<f64>,
    status: SourceStatus,
) -> CriterionResult {
    CriterionResult {
        id: id.into(),
        metric: serde_json::from_value(serde_json::json!(metric)).unwrap(),
        result,
        value,
        value_unit: "pu".into(),
        threshold: "≥ 0.2 pu per 10°".into(),
        status,
        source: "ercot-ags-esr".into(),
        source_title: "ERCOT AGS-ESR test requirement".into(),
        locator: "phase-jump test".into(),
        quote: "active power must change to oppose the phase jump".into(),
        note: String::new(),
        severity: OnFail::Fail,
        maps_to: None,
        trace_too_short: false,
        band: None,
    }
}

fn measurements() -> Measurements {
    Measurements {
        t0_s: 1.0,
        p_pre_pu: 1.0,
        initial_excursion_pu: 0.029,
        t_lim_s: Some(0.004),
        p_min_window_pu: 0.88,
        phase2_from_s: 0.001,
        dip_window_pu: 0.12,
        i2_max_pu: Some(1.2),
        peak_opposing_change_pu: 0.6,
        t_peak_s: 0.03,
        initial_change_pu: 0.55,
        rise_time_s: Some(0.012),
        displaced_s: Some(0.05),
        settling_time_s: Some(0.4),
        damping_ratio: Some(0.3),
        damping_half_waves: 4,
        min_i2_pu: Some(0.9),
        momentary_cessation: Some(false),
        returns: true,
    }
}

/// A small synthetic response: 10 kHz from −50 ms to +150 ms, a dip around 30 ms.
fn series(n_bound: usize) -> Series {
    let t_s: Vec<f64> = (0..2000).map(|k| -0.05 + k as f64 * 1e-4).collect();
    let p_poi_pu = t_s
        .iter()
        .map(|&t| {
            if t < 0.0 {
                1.0
            } else {
                1.0 - 0.12 * (-(t - 0.03f64).powi(2) / 1e-4).exp()
            }
        })
        .collect();
    let i2_pu = t_s
        .iter()
        .map(|&t| {
            if t < 0.0 {
                1.0
            } else {
                1.0 + 0.2 * (1.0 - (-t / 0.004).exp())
            }
        })
        .collect();
    let bound_t_s: Vec<f64> = (0..n_bound)
        .map(|k| k as f64 * 0.07 / n_bound.max(1) as f64)
        .collect();
    let bound_p_poi_pu = bound_t_s
        .iter()
        .map(|&t| 1.0 - 0.11 * (-(t - 0.03f64).powi(2) / 1e-4).exp())
        .collect();
    let bound_i2_pu = bound_t_s.iter().map(|_| 1.2).collect();
    Series {
        t_s,
        p_poi_pu,
        i2_pu,
        bound_t_s,
        bound_p_poi_pu,
        bound_i2_pu,
    }
}

fn report() -> CheckReport {
    let conditions = TestConditions::new();
    let dip = proposition1(&Plant::new(&conditions).unwrap());
    CheckReport {
        schema_version: SCHEMA_VERSION,
        class: Class::InsufficientMargin,
        reasons: vec![
            "a Phase-2 dip of 0.1200 pu is within 15 % of the bound's 0.1100 pu".into(),
            "remedy: current capability ≥ I_mono".into(),
        ],
        i_max_declared_pu: 1.2,
        i_mono_pu: Some(1.45),
        i_mono_status: Some(gfmcheck::mono::MonoStatus::Found),
        i_mono_measured_pu: Some(1.43),
        i_max_equivalent_pu: Some(1.19),
        equivalent: None,
        margin_pu: Some(0.23),
        consistency: vec![],
        findings: vec![],
        operating_point: "declared: P_pre = 1 pu at the poi, Q_pre = 0 pu at the poi".into(),
        dip_curve: vec![],
        dip_measured_pu: Some(0.12),
        dip_bound_pu: Some(0.11),
        filter_ms: Some(1.0),
        geometric_dip_predicted_pu: 0.028,
        geometric_dip_measured_pu: Some(0.029),
        p_pre_pu: Some(1.0),
        proposition1: dip,
        criteria: vec![
            criterion(
                "ercot.opposing",
                "opposing_direction",
                Outcome::Pass,
                Some(0.6),
                SourceStatus::Secondary,
            ),
            criterion(
                "ercot.rise",
                "rise_time",
                Outcome::Fail,
                Some(0.012),
                SourceStatus::Unverified,
            ),
            criterion(
                "ercot.settle",
                "settles_to_pre",
                Outcome::NotApplicable,
                None,
                SourceStatus::Interpretation,
            ),
        ],
        robustness: Robustness {
            class_stable: false,
            variations: vec![
                Variation {
                    variation: "SCR × 0.9".into(),
                    physical: true,
                    class: Class::InsufficientMargin,
                    i_mono_pu: Some(1.5),
                    i_mono_used_pu: Some(1.48),
                },
                Variation {
                    variation: "pq-ref grid".into(),
                    physical: true,
                    class: Class::ControlDeficiency,
                    i_mono_pu: None,
                    i_mono_used_pu: None,
                },
            ],
            band: gfmcheck::check::Band {
                i_mono_pu: Some(1.43),
                low_pu: Some(1.43),
                high_pu: Some(1.48),
                most_sensitive: Some("SCR × 0.9".into()),
            },
        },
        traceability: Traceability {
            gfmcheck_version: "0.1.0".into(),
            git_commit: "0123abc".into(),
            inputs: vec![(
                "fixtures/run3.csv".into(),
                "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855".into(),
            )],
            pack_id: "ercot-ags-esr".into(),
            pack_version: "0.1.0".into(),
            pack_source: "builtin:ercot-ags-esr".into(),
            solver_status: Some(gfmcheck::bound::solve::SolveStatus::Solved),
            solver_iterations: Some(23),
        },
        measurements: Some(measurements()),
        bound: Some(BoundSummary {
            status: gfmcheck::check::BoundStatus::Solved,
            solver_status: Some(gfmcheck::bound::solve::SolveStatus::Solved),
            iterations: Some(23),
            t_lim_s: Some(0.004),
            p_pre_pu: 1.0,
            p_min_ph2_pu: Some(0.89),
            window_s: (0.0083, 0.064),
            notes: vec!["v_max active at 3 samples".into()],
        }),
        conditions,
        conventions: BoundSettings::default(),
        provenance: vec!["p_poi ← column P_meas (MW / 100 MW)".into()],
        trace_warnings: vec![],
        case_check: CaseCheck {
            case: None,
            matches: true,
            step: None,
            items: vec![],
        },
        series: Some(series(600)),
        timings: Default::default(),
    }
}

fn html(r: &CheckReport) -> String {
    render(r, ReportFormat::Html).unwrap()
}

/// The lines of the HTML after `<body>`.
fn body_lines(html: &str) -> Vec<&str> {
    html.split_once("<body>")
        .expect("a <body>")
        .1
        .lines()
        .collect()
}

#[test]
fn html_first_screen_has_class_reasons_and_mandate() {
    let r = report();
    let page = html(&r);
    let first = body_lines(&page)[..40].join("\n");
    assert!(first.contains("insufficient_margin"), "{first}");
    for reason in &r.reasons {
        assert!(
            first.contains(&reason.replace('\'', "&#x27;")),
            "missing reason {reason}\n{first}"
        );
    }
    assert!(
        first.contains("the overload a voltage-source inverter needs to recover monotonically"),
        "{first}"
    );
    assert!(
        first.contains("1.450 pu") && first.contains("1.200 pu"),
        "{first}"
    );
    assert!(first.contains("Exit code 1"), "{first}");
    assert!(
        first.contains("voltage-tracking"),
        "caveat missing: {first}"
    );
}

#[test]
fn html_is_self_contained_with_its_plots() {
    let page = html(&report());
    // Overview, zoom and |i2|; no P_min^ph2 curve without its points.
    assert_eq!(page.matches("<svg").count(), 3, "three plots");
    assert!(
        !page.contains("http://") && !page.contains("https://"),
        "no URL at all"
    );
    for bad in ["<script", "<link", "src=", "@import", "url("] {
        assert!(!page.contains(bad), "found {bad}");
    }
    // Links only within the page (a measurement to its definition).
    assert_eq!(
        page.matches("href=").count(),
        page.matches("href=\"#def-").count()
    );
    assert!(
        page.matches("href=\"#def-").count() > 5,
        "measurements link their definitions"
    );
    assert!(page.contains("<style>"), "inline CSS");
    // The plots carry their axis labels and a legend.
    for label in [
        "time after the jump (ms)",
        "P_poi (pu)",
        "|i2| (pu)",
        "measured P_poi",
        "OCP bound P_poi",
        "P_pre",
        "I_th",
        "I_max declared",
        "geometric-dip window",
        "Phase-2 window",
    ] {
        assert!(page.contains(label), "plot label {label}");
    }
}

#[test]
fn input_text_is_escaped_in_html_and_markdown() {
    let mut r = report();
    r.provenance.push(format!("p_poi ← column {XSS}"));
    r.criteria[0].status = SourceStatus::Verbatim;
    r.criteria[0].quote = XSS.into();
    r.criteria[1].id = format!("id{XSS}");
    r.reasons.push(XSS.into());
    r.traceability
        .inputs
        .push((format!("dir/{XSS}.csv"), "00".into()));
    r.trace_warnings.push(XSS.into());
    for format in [ReportFormat::Html, ReportFormat::Md] {
        let out = render(&r, format).unwrap();
        assert!(!out.contains("<script"), "{format:?}: raw <script>");
        assert!(
            out.contains("&lt;script&gt;"),
            "{format:?}: the text is kept, escaped"
        );
    }
}

#[test]
fn markdown_table_cells_cannot_be_broken_by_input() {
    let mut r = report();
    r.criteria[0].note = "a | b\nc".into();
    let md = render(&r, ReportFormat::Md).unwrap();
    assert!(md.contains("a \\| b c"), "{md}");
}

#[test]
fn rendering_is_deterministic() {
    let r = report();
    for format in [ReportFormat::Md, ReportFormat::Html, ReportFormat::Json] {
        assert_eq!(
            render(&r, format).unwrap(),
            render(&r.clone(), format).unwrap(),
            "{format:?}"
        );
    }
}

#[test]
fn markdown_has_the_criteria_table_and_every_id() {
    let mut r = report();
    r.criteria[2].result = Outcome::Warn;
    r.criteria[2].severity = OnFail::Info;
    let md = render(&r, ReportFormat::Md).unwrap();
    assert!(
        md.contains("| id | what | result | value | threshold |"),
        "{md}"
    );
    for c in &r.criteria {
        assert!(
            md.contains(&format!(
                "| {} | {} |",
                c.id,
                c.metric.as_str().replace('_', " ")
            )),
            "{}",
            c.id
        );
    }
    assert!(md.contains("`insufficient_margin`"));
    // Secondary and unverified thresholds are set off (bold) in the sources beneath the
    // table; the others are plain.
    assert!(
        md.contains("- `ercot.opposing`: **secondary** · ")
            && md.contains("- `ercot.rise`: **unverified** · ")
            && md.contains("- `ercot.settle`: interpretation · "),
        "{md}"
    );
    assert!(md.contains("| **warn** (info) |"), "severity info is shown");
    assert!(
        md.contains("ercot-ags-esr (ERCOT AGS-ESR test requirement), phase-jump test"),
        "source beside the result"
    );
    assert!(
        md.contains("“active power must change to oppose the phase jump”"),
        "quote beside the result"
    );
    assert!(md.contains("the overload a voltage-source inverter needs to recover monotonically"));
    assert!(
        md.contains("| SCR × 0.9 | insufficient_margin | 1.500 pu | 1.480 pu | yes |"),
        "{md}"
    );
    assert!(md.contains("e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"));
}

#[test]
fn json_has_the_fixed_keys() {
    let r = report();
    let json = render(&r, ReportFormat::Json).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    for key in gfmcheck::check::FIXED_KEYS {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["class"], "insufficient_margin");
    assert_eq!(v["schema_version"], SCHEMA_VERSION);
    let criteria = v["criteria"].as_array().unwrap();
    assert_eq!(criteria.len(), 3);
    for c in criteria {
        for key in ["id", "result", "value", "threshold", "status"] {
            assert!(c.get(key).is_some(), "criterion missing {key}: {c}");
        }
    }
    assert_eq!(criteria[1]["result"], "fail");
    assert_eq!(criteria[1]["status"], "unverified");
    assert!(
        v.get("series").is_none(),
        "plot series stay out of the JSON"
    );
}

#[test]
fn edge_cases_render_without_panicking() {
    let mut huge = report();
    huge.i_max_declared_pu = 1e300;
    huge.dip_measured_pu = Some(1e300);
    huge.criteria[0].value = Some(-1e300);
    if let Some(s) = huge.series.as_mut() {
        s.p_poi_pu[100] = 1e300;
        s.i2_pu[200] = -1e300;
        s.p_poi_pu[300] = f64::INFINITY;
    }
    let mut empty = report();
    empty.series = Some(series(0));
    empty.bound = None;
    empty.dip_bound_pu = None;
    empty.i_mono_pu = None;
    empty.i_mono_status = None;
    let mut bare = report();
    bare.class = Class::Inconclusive;
    bare.series = None;
    bare.measurements = None;
    bare.criteria.clear();
    bare.robustness.variations.clear();
    let mut zero_window = report();
    if let Some(b) = zero_window.bound.as_mut() {
        b.window_s = (0.02, 0.02);
    }
    zero_window.series.as_mut().unwrap().t_s.truncate(0);
    for r in [huge, empty, bare, zero_window] {
        for format in [ReportFormat::Md, ReportFormat::Html, ReportFormat::Json] {
            let out = render(&r, format).unwrap();
            assert!(!out.is_empty());
        }
        assert_eq!(html(&r).matches("<svg").count(), 3);
    }
}

#[test]
fn a_million_samples_give_a_small_svg() {
    let mut r = report();
    let n = 1_000_000;
    let t_s: Vec<f64> = (0..n).map(|k| -0.05 + k as f64 * 2e-7).collect();
    let s = r.series.as_mut().unwrap();
    s.p_poi_pu = t_s.iter().map(|&t| 1.0 + 0.01 * (t * 2e4).sin()).collect();
    s.i2_pu = t_s.iter().map(|&t| 1.1 + 0.01 * (t * 3e4).cos()).collect();
    s.t_s = t_s;
    let page = html(&r);
    assert!(page.len() < 400_000, "{} bytes", page.len());
}
