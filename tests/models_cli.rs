//! End to end on the reference-model traces of `fixtures/models/` (fixtures/models/README.md):
//! `check` gives each its documented class, and `simulate` reproduces a fixture byte for byte.

use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfmcheck-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
}

fn fixture(name: &str) -> String {
    format!("{}/fixtures/models/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// `check TRACE --conditions CONDITIONS EXTRA… --format json`: the report's JSON.
fn check_json(trace: &Path, conditions: &Path, extra: &[&str]) -> serde_json::Value {
    let out = bin()
        .arg("check")
        .arg(trace)
        .arg("--conditions")
        .arg(conditions)
        .args(extra)
        .args(["--format", "json"])
        .output()
        .unwrap();
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        let why = String::from_utf8_lossy(&out.stderr);
        panic!("{}: {e}: {why}", trace.display())
    })
}

/// The same with the conditions beside the trace (same name, `.toml`).
fn check_beside(trace: &Path, extra: &[&str]) -> serde_json::Value {
    check_json(trace, &trace.with_extension("toml"), extra)
}

/// The report's `consistency` row of `check` (`null` when it is not there).
fn row(r: &serde_json::Value, check: &str) -> serde_json::Value {
    r["consistency"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["check"] == check)
        .cloned()
        .unwrap_or_default()
}

/// `simulate`'s conditions as a reviewer writes them from the test specification alone:
/// without the unit's internals (source reactance, LC filter) and, unless `phases`, without
/// the POI phase quantities.
fn minimal_declaration(full: &str, phases: bool) -> String {
    full.lines()
        .filter(|l| {
            !["source_x_pu", "source_r_pu", "filter ="]
                .iter()
                .any(|k| l.starts_with(k))
        })
        .map(|l| match phases {
            true => format!("{l}\n"),
            false => {
                l.replace(", i_abc = \"IA [pu],IB [pu],IC [pu]\"", "")
                    .replace(", v_abc = \"VA [pu],VB [pu],VC [pu]\"", "")
                    + "\n"
            }
        })
        .collect()
}

/// The same on a fixture of this folder.
fn check(trace: &str, extra: &[&str]) -> serde_json::Value {
    check_beside(Path::new(&fixture(trace)), extra)
}

/// `simulate ARGS… -o OUT`, which must succeed.
fn simulate(args: &[&str], out: &Path) {
    let st = bin()
        .arg("simulate")
        .args(args)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}: {}",
        out.display(),
        String::from_utf8_lossy(&st.stderr)
    );
}

#[test]
fn every_model_trace_gets_its_documented_class() {
    let cases: [(&str, &[&str], &str); 18] = [
        ("droop-2.0.cfg", &[], "compliant"),
        ("droop-1.4.cfg", &[], "insufficient_margin"),
        // The jump declared a sample early or late (0.2 ms steps): Phase 1 is read and
        // predicted from the sample where P_poi steps (+25° failed initial_excursion before).
        (
            "droop-1.4.cfg",
            &["--jump-time", "0.1998"],
            "insufficient_margin",
        ),
        ("droop-pos25.cfg", &["--jump-time", "0.2002"], "compliant"),
        ("droop-pos25.cfg", &["--jump-time", "0.1998"], "compliant"),
        // Declared 2.0 pu, limited at 1.4: the unused current is a finding, and the reason
        // names the other reading (a limit below the declared one; asserted below).
        ("droop-1.4.cfg", &["--i-max", "2.0"], "control_deficiency"),
        // A mis-declared X/R: the pre-jump |v_poi| the trace maps gives it away (without it
        // the dip would read as unused current).
        ("droop-1.4.cfg", &["--xr", "3"], "data_inconsistent"),
        ("vsm-1.4.cfg", &[], "insufficient_margin"),
        ("vsm-2.0.cfg", &[], "compliant"),
        // With its steady-state limit held at 1.2 pu, the VSM's angle bound asin(Xe·1.2), not
        // the current, makes it dip: a control deficiency (I_eq ≈ 1.37 pu < I_max 1.4 pu).
        ("vsm-ss1.2-1.4.cfg", &[], "control_deficiency"),
        ("vsm-2.0.cfg", &["--dtheta", "-10"], "data_inconsistent"),
        // The wrong sign: the POI power dips alike for ±25°, the current does not.
        ("vsm-2.0.cfg", &["--dtheta", "25"], "data_inconsistent"),
        ("hybrid-2.0.cfg", &[], "compliant"),
        ("hybrid-2.0-short.cfg", &[], "inconclusive"),
        // Its grid-following branch is a current source: it dips less than the
        // voltage-tracking optimum at 1.3 pu allows (a finding), and still dips below the
        // mandate with its current put to use.
        ("hybrid-1.3.mcap", &[], "insufficient_margin"),
        // A positive jump: P must fall, so its fall is no dip, and |i2| settling back at its
        // pre-jump value is no limiter plateau.
        ("droop-pos25.cfg", &[], "compliant"),
        ("droop-pos25.cfg", &["--dtheta", "-25"], "data_inconsistent"),
        (
            "droop-10deg.cfg",
            &[
                "--rules",
                concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/fixtures/demo/strict-direction.toml"
                ),
            ],
            "physical_limitation",
        ),
    ];
    for (trace, extra, class) in cases {
        let r = check(trace, extra);
        assert_eq!(r["class"], class, "{trace} {extra:?}: {}", r["reasons"]);
        if extra.contains(&"--i-max") {
            let why = r["reasons"][0].as_str().unwrap();
            assert!(why.contains("its |i2| peaks at 1.4"), "{why}");
        }
        if class == "insufficient_margin" {
            // The class is made in current: I_eq is stated and not below I_max (within its
            // tolerance, or above it with the finding that the trace beats the optimum).
            let i_eq = r["i_max_equivalent_pu"].as_f64().expect("I_eq stated");
            let i_max = r["i_max_declared_pu"].as_f64().unwrap();
            let tol = r["equivalent"]["tolerance_pu"].as_f64().unwrap();
            assert!(i_eq >= i_max - tol, "{trace}: I_eq {i_eq} vs I_max {i_max}");
            let beats = r["findings"]
                .as_array()
                .unwrap()
                .iter()
                .any(|f| f["finding"] == "beats_gfm_optimum");
            assert_eq!(beats, i_eq > i_max + tol, "{trace}: {}", r["findings"]);
            assert_eq!(beats, trace.starts_with("hybrid-1.3"), "{trace}");
        }
    }
}

#[test]
fn simulate_reproduces_a_fixture_byte_for_byte() {
    let dir = temp_dir("models-regen");
    let out = dir.join("droop-1.4.cfg");
    let run = ["--model", "droop", "--i-max", "1.4", "--dtheta", "-25"];
    simulate(
        &[&run[..], &["--duration", "1", "--output-step", "2e-4"]].concat(),
        &out,
    );
    for ext in ["cfg", "dat"] {
        let made = std::fs::read(out.with_extension(ext)).unwrap();
        let kept = std::fs::read(fixture(&format!("droop-1.4.{ext}"))).unwrap();
        assert!(made == kept, "droop-1.4.{ext} differs from the fixture");
    }
    // The conditions differ only in the command comment (the output path).
    let strip = |t: String| {
        t.lines()
            .filter(|l| !l.starts_with("# Command:"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let made = strip(std::fs::read_to_string(out.with_extension("toml")).unwrap());
    let kept = strip(std::fs::read_to_string(fixture("droop-1.4.toml")).unwrap());
    assert_eq!(made, kept);
}

#[test]
fn simulate_refuses_bad_requests_with_exit_2() {
    let dir = temp_dir("models-bad");
    let cases: [(&[&str], &str); 7] = [
        (
            &["--model", "droop", "--i-max", "1.4", "-o", "x.txt"],
            "unknown output format",
        ),
        (
            &["--model", "statcom", "--i-max", "1.4", "-o", "x.csv"],
            "neither a built-in model",
        ),
        (
            &[
                "--model", "droop", "--i-max", "0.5", "--i-th", "0.5", "-o", "x.csv",
            ],
            "pre-jump current",
        ),
        // A limit `check` would refuse in the conditions file beside the trace.
        (
            &["--model", "droop", "--i-max", "1.15", "-o", "x.csv"],
            "from I_th = 1.2 pu",
        ),
        (
            &["--model", "droop", "--i-max", "1e9", "-o", "x.csv"],
            "to 100 pu",
        ),
        (
            &[
                "--model", "droop", "--i-max", "1.4", "--step", "1e-3", "-o", "x.csv",
            ],
            "--step",
        ),
        (
            &[
                "--model",
                "droop",
                "--i-max",
                "1.4",
                "--filter-ms",
                "nan",
                "-o",
                "x.csv",
            ],
            "--filter-ms",
        ),
    ];
    for (args, want) in cases {
        let out = bin()
            .arg("simulate")
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn every_output_format_reads_back_through_check_alike() {
    // The same run written as CSV, PSCAD, COMTRADE and MCAP: `check` reads each with the
    // conditions written beside it and gives one class and one equivalent current.
    let dir = temp_dir("models-formats");
    let mut seen = Vec::new();
    for ext in ["csv", "inf", "cfg", "mcap"] {
        let out = dir.join(format!("run.{ext}"));
        let run = ["--model", "droop", "--i-max", "1.4", "--duration", "0.6"];
        simulate(&[&run[..], &["--output-step", "1e-4"]].concat(), &out);
        let j = check_beside(&out, &[]);
        seen.push((ext, j["class"].clone(), j["i_max_equivalent_pu"].as_f64()));
    }
    let (_, class, i_eq) = seen[0].clone();
    assert_eq!(class, "insufficient_margin", "{seen:?}");
    for (ext, c, i) in &seen {
        assert_eq!(c, &class, "{ext}: {seen:?}");
        // COMTRADE stores FLOAT32 samples: the same I_eq to 1e-4 pu.
        assert!((i.unwrap() - i_eq.unwrap()).abs() < 1e-4, "{ext}: {seen:?}");
    }
}

/// Ripple of ±0.4 % and ±1.5 % on P_poi, Q_poi and |i2| (switching ripple, measurement
/// noise) does not change a model trace's class: the damping ratio reads half-waves, not
/// ripple extrema (read from local extrema the VSM at 2.0 pu failed `B-damped` and became a
/// control deficiency), and the noise floor is the pre-jump ripple. At ±1.5 % the noise hides
/// the Proposition-1 step (0.07 pu): the jump instant is not cross-checked (it was "found"
/// on a noise step 2–6 ms late and the trace called data_inconsistent).
#[test]
fn ripple_does_not_change_a_model_trace_s_class() {
    let dir = temp_dir("models-ripple");
    for (model, i_max, class, amp) in [
        ("vsm", "2.0", "compliant", 0.004),
        ("droop", "1.4", "insufficient_margin", 0.004),
        ("vsm", "2.0", "compliant", 0.015),
    ] {
        let out = dir.join(format!("{model}-{amp}.csv"));
        let run = ["--model", model, "--i-max", i_max, "--dtheta", "-25"];
        simulate(
            &[&run[..], &["--duration", "1.5", "--output-step", "1e-4"]].concat(),
            &out,
        );
        let text = std::fs::read_to_string(&out).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        let noisy_cols: Vec<usize> = header
            .split(',')
            .enumerate()
            .filter(|(_, h)| ["P_POI [pu]", "Q_POI [pu]", "I2 [pu]"].contains(h))
            .map(|(k, _)| k)
            .collect();
        let mut s = 99u64;
        let mut ripple = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            amp * (2.0 * (s >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
        };
        let mut noisy = String::from(header);
        for line in lines {
            let cells: Vec<String> = line
                .split(',')
                .enumerate()
                .map(|(k, c)| match noisy_cols.contains(&k) {
                    true => format!("{:e}", c.parse::<f64>().unwrap() + ripple()),
                    false => c.to_string(),
                })
                .collect();
            noisy.push('\n');
            noisy.push_str(&cells.join(","));
        }
        std::fs::write(&out, noisy).unwrap();
        let r = check_beside(&out, &[]);
        assert_eq!(r["class"], class, "{model} ±{amp}: {}", r["reasons"]);
        let jump = row(&r, "jump_time");
        let hidden = if amp > 0.01 { "not_evaluated" } else { "pass" };
        assert_eq!(jump["outcome"], hidden, "{model} ±{amp}: {}", jump["note"]);
    }
}

/// At −60° the droop limited at 1.3 pu reaches I_th 0.37 ms after the jump, inside the
/// Proposition-1 dip (which lasts 1.15 ms behind its source impedance), and the limiter's
/// action (the filter ringing it excites) shows in the filtered P_poi before the filtered
/// |i2| reaches I_th. The geometric dip is therefore read only until the frozen current
/// reaches I_th: there it matches its frozen-voltage prediction within the pack's tolerance,
/// and the equivalent current's tolerance stays the pack's 0.02 pu plus the noise term.
/// Read until the filtered |i2| reached I_th, the "geometric" dip was 0.548 pu against a
/// prediction of 0.154 pu, and the miss widened that tolerance to 0.428 pu (now 0.105 against
/// 0.112 pu, tolerance 0.027 pu).
#[test]
fn a_limiter_inside_the_geometric_dip_is_not_geometry() {
    let dir = temp_dir("models-large-jump");
    let out = dir.join("droop-60.csv");
    let run = ["--model", "droop", "--i-max", "1.3", "--dtheta", "-60"];
    simulate(
        &[&run[..], &["--duration", "0.6", "--output-step", "5e-5"]].concat(),
        &out,
    );
    let r = check_beside(&out, &[]);
    let (pred, meas) = (
        r["geometric_dip_predicted_pu"].as_f64().unwrap(),
        r["geometric_dip_measured_pu"].as_f64().unwrap(),
    );
    assert!((meas - pred).abs() <= 0.15 * pred, "{pred} vs {meas}");
    let tol = r["equivalent"]["tolerance_pu"].as_f64().unwrap();
    assert!(tol < 0.05, "tolerance {tol}: {}", r["reasons"]);
    assert_eq!(r["class"], "insufficient_margin", "{}", r["reasons"]);
}

/// The conditions a reviewer would write from the test specification alone: the network,
/// the operating point, Δθ and I_max, none of the unit's internals (its LC filter, the
/// reactance behind which its voltage is stiff). The VSM's voltage is stiff behind its Xe =
/// 0.1 pu, so read through the 1 ms filter it dips about twice as much over Phase 1 as the
/// terminal-stiff prediction, as a |Δθ| twice the declared one would.
/// - With the phase voltages mapped, their settled angle shift confirms Δθ (−25°), the source
///   reactance that explains Phase 1 is inferred (the model's own 0.1 pu, within 0.01) and
///   the class is the fully declared trace's. Before, the trace was `data_inconsistent`
///   ("is |Δθ| right?"); with that check loosened, the terminal-stiff geometric dip ended too
///   early, its filtered tail read as a Phase-2 dip, and the VSM at 2.0 pu was a control
///   deficiency.
/// - Without them, Phase 1 of P_poi and |i2| read together confirms Δθ (the current tells a
///   larger jump from a larger reactance: it rises faster after the one, slower behind the
///   other), and the class and the reactance are the same. The same reading takes over when
///   the voltages are mapped on a trace that ends before the unit is back at P_pre.
/// - On P_poi alone the two explanations cannot be told apart: `initial_excursion` fails and
///   names both, with the fix, and the test is `inconclusive` (no contradiction is shown).
/// - A wrong Δθ is caught by the angle or by Phase 1, whatever the impedances. A |Δθ| of
///   −35° on this −25° trace passed `initial_excursion` before (the terminal-stiff
///   prediction at −35° dips about as much as this unit at −25°) and made the VSM a finding.
#[test]
fn an_undeclared_source_reactance_is_inferred_once_the_angle_confirms_the_jump() {
    let dir = temp_dir("models-source");
    let out = dir.join("vsm.csv");
    let run = ["--model", "vsm", "--i-max", "2.0", "--dtheta", "-25"];
    simulate(
        &[&run[..], &["--duration", "1", "--output-step", "1e-4"]].concat(),
        &out,
    );
    let full = std::fs::read_to_string(out.with_extension("toml")).unwrap();
    let minimal = minimal_declaration(&full, true);
    assert!(minimal.contains("v_abc"), "{minimal}");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let r = check_json(&out, &write("minimal.toml", &minimal), &[]);
    assert_eq!(r["class"], "compliant", "{}", r["reasons"]);
    assert_eq!(row(&r, "jump_angle")["outcome"], "pass");
    assert!((row(&r, "jump_angle")["measured"].as_f64().unwrap() + 25.0).abs() < 0.5);
    assert_eq!(row(&r, "initial_excursion")["outcome"], "pass");
    let xs = r["conditions"]["source_x_pu"].as_f64().unwrap();
    assert!((xs - 0.1).abs() < 0.01, "inferred {xs}");

    let no_angle = minimal_declaration(&full, false);
    let phase1 = write("no-angle.toml", &no_angle);
    let r = check_json(&out, &phase1, &[]);
    assert_eq!(r["class"], "compliant", "{}", r["reasons"]);
    let ja = row(&r, "jump_angle");
    assert_eq!(ja["outcome"], "pass", "{ja}");
    assert!(ja["note"].as_str().unwrap().starts_with("Phase 1"), "{ja}");
    assert!(
        (ja["measured"].as_f64().unwrap() + 25.0).abs() < 0.5,
        "{ja}"
    );
    let xs = r["conditions"]["source_x_pu"].as_f64().unwrap();
    assert!((xs - 0.1).abs() < 0.01, "inferred {xs}");
    for wrong in ["-15", "-35"] {
        let r = check_json(&out, &phase1, &["--dtheta", wrong]);
        assert_eq!(r["class"], "data_inconsistent", "{wrong}: {}", r["reasons"]);
        let ja = row(&r, "jump_angle");
        assert_eq!(ja["outcome"], "fail", "{wrong}: {ja}");
        assert!(
            (ja["measured"].as_f64().unwrap() + 25.0).abs() < 0.5,
            "{ja}"
        );
    }

    // The jump declared a sample early or two late (well inside the 1 ms `jump_time`
    // tolerance): read at the sample where P_poi steps, as on the right instant (at 0.1 ms
    // early the reading at the declared instant was off by 2.5°); with a wrong Δθ it fails.
    for (at, dtheta, outcome) in [
        ("0.1999", "-25", "pass"),
        ("0.2002", "-25", "pass"),
        ("0.2002", "-28", "fail"),
    ] {
        let r = check_json(&out, &phase1, &["--jump-time", at, "--dtheta", dtheta]);
        let ja = row(&r, "jump_angle");
        assert_eq!(ja["outcome"], outcome, "{at} {dtheta}: {ja}");
        assert!(
            (ja["measured"].as_f64().unwrap() + 25.0).abs() < 0.5,
            "{ja}"
        );
    }

    // On P_poi alone nothing reads the angle: a wrong |Δθ| and the undeclared reactance
    // explain the excursion alike, so no contradiction is shown (inconclusive, with the fix).
    let r = check_json(&out, &phase1, &["--no-current"]);
    assert_eq!(r["class"], "inconclusive");
    let ie = row(&r, "initial_excursion");
    assert_eq!(ie["outcome"], "fail");
    let note = ie["note"].as_str().unwrap();
    assert!(note.contains("network.source_x_pu") && note.contains("map the phase voltages"));
    assert_eq!(r["conditions"]["source_x_pu"], 0.0);

    // Mapped but unreadable: 150 ms after the jump the VSM is not back at P_pre; Phase 1
    // takes over and says why the voltages could not.
    let short = dir.join("short.csv");
    simulate(
        &[&run[..], &["--duration", "0.35", "--output-step", "1e-4"]].concat(),
        &short,
    );
    let r = check_json(&short, &dir.join("minimal.toml"), &[]);
    let ja = row(&r, "jump_angle");
    assert_eq!(ja["outcome"], "pass", "{ja}");
    let note = ja["note"].as_str().unwrap();
    assert!(
        note.starts_with("the phase voltages cannot confirm Δθ (P_poi over the last"),
        "{note}"
    );

    // A jump declared 0.9 ms late, which `jump_time` accepts, stays out of the pre-jump
    // window (it bent the bus-offset correction to a false −22.4° before).
    let r = check_json(&out, &dir.join("minimal.toml"), &["--jump-time", "0.2009"]);
    let ja = row(&r, "jump_angle");
    assert_eq!(ja["outcome"], "pass", "{ja}");
    assert!(
        (ja["measured"].as_f64().unwrap() + 25.0).abs() < 0.5,
        "{ja}"
    );

    let r = check_json(&out, &dir.join("minimal.toml"), &["--dtheta", "-15"]);
    assert_eq!(r["class"], "data_inconsistent");
    assert_eq!(row(&r, "jump_angle")["outcome"], "fail");
}

/// With the POI phase currents mapped beside the voltages, the grid impedance the trace
/// shows is held against the declared SCR and X/R (`grid_impedance`). On the droop's run at
/// SCR 3, X/R 6 (Lg = 1/3 pu): the fit is within 0.5 % of it. Declared SCR 4, 2.5 or X/R 3,
/// each of which passes every other check on this trace, is `data_inconsistent` naming the
/// impedance; a wrong SCR moved the bound and made the class a finding before.
#[test]
fn a_mis_declared_grid_is_caught_by_the_phase_quantities() {
    let dir = temp_dir("models-grid");
    let out = dir.join("droop.csv");
    simulate(
        &[
            "--model",
            "droop",
            "--i-max",
            "1.6",
            "--dtheta",
            "-25",
            "--duration",
            "0.6",
            "--output-step",
            "5e-5",
        ],
        &out,
    );
    let declared = std::fs::read_to_string(out.with_extension("toml")).unwrap();
    assert!(declared.contains("i_abc"), "{declared}");
    let grid = |r: &serde_json::Value| row(r, "grid_impedance");
    let r = check_beside(&out, &[]);
    let g = grid(&r);
    assert_eq!(g["outcome"], "pass", "{g}");
    let z = (1.0f64 / 3.0).hypot(1.0 / 18.0);
    assert!(
        (g["measured"].as_f64().unwrap() - z).abs() < 0.005 * z,
        "{g}"
    );
    for wrong in [["--scr", "4"], ["--scr", "2.5"], ["--xr", "3"]] {
        let r = check_beside(&out, &wrong);
        assert_eq!(r["class"], "data_inconsistent", "{wrong:?}");
        assert_eq!(grid(&r)["outcome"], "fail", "{wrong:?}: {}", grid(&r));
    }
}

/// A COMTRADE trace whose cfg states a line frequency other than the declared f_nom gets a
/// trace warning naming both; `simulate` states the f_nom it ran at, so its own does not.
#[test]
fn a_stated_line_frequency_other_than_f_nom_is_warned() {
    let dir = temp_dir("models-lf");
    let cfg = std::fs::read_to_string(fixture("droop-2.0.cfg")).unwrap();
    let lines: Vec<&str> = cfg.split("\r\n").collect();
    // The lf line follows the 2 header lines and the analog lines (no digital channels).
    let analogs: usize = lines[1].split(',').next().unwrap().parse().unwrap();
    let lf = 2 + analogs;
    assert_eq!(lines[lf], "60", "{cfg}");
    std::fs::copy(fixture("droop-2.0.dat"), dir.join("run.dat")).unwrap();
    let warned = |r: &serde_json::Value| {
        r["trace_warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("line frequency of 50 Hz"))
    };
    for (stated, expect) in [("60", false), ("50", true)] {
        let mut edited = lines.clone();
        edited[lf] = stated;
        std::fs::write(dir.join("run.cfg"), edited.join("\r\n")).unwrap();
        let r = check_json(
            &dir.join("run.cfg"),
            Path::new(&fixture("droop-2.0.toml")),
            &[],
        );
        assert_eq!(warned(&r), expect, "{stated}: {}", r["trace_warnings"]);
    }
}

/// The VSM at 1.4 pu exported every 0.5 ms: too coarse for the geometric-dip window
/// (`sampling` fails), and the dip read between its samples puts I_eq 0.04 pu under I_max
/// (0.1 ms: within the tolerance, `insufficient_margin`). No finding against the unit rests on
/// that: `inconclusive`, saying why. The same run every 0.1 ms keeps its class.
#[test]
fn a_coarse_export_makes_no_control_deficiency() {
    let dir = temp_dir("models-coarse");
    let run = ["--model", "vsm", "--i-max", "1.4", "--dtheta", "-25"];
    let class = |step: &str| {
        let out = dir.join(format!("vsm-{step}.csv"));
        simulate(&[&run[..], &["--output-step", step]].concat(), &out);
        check_beside(&out, &[])
    };
    let coarse = class("5e-4");
    assert_eq!(coarse["class"], "inconclusive", "{}", coarse["reasons"]);
    assert!(
        coarse["reasons"][0]
            .as_str()
            .unwrap()
            .contains("cannot resolve the geometric-dip window"),
        "{}",
        coarse["reasons"]
    );
    let fine = class("1e-4");
    assert_eq!(fine["class"], "insufficient_margin", "{}", fine["reasons"]);
}

/// A 50 Hz run declared at 60 Hz: before the jump the POI voltages are no positive-sequence
/// set at the declared f_nom, which is the declaration's error (`jump_angle` fails; it fell
/// back to Phase 1 and passed before). Declared at 50 Hz it reads the jump.
#[test]
fn a_wrong_nominal_frequency_fails_the_angle() {
    let dir = temp_dir("models-fnom");
    let out = dir.join("d50.csv");
    simulate(
        &[
            "--model",
            "droop",
            "--i-max",
            "1.3",
            "--dtheta",
            "-25",
            "--f-nom",
            "50",
            "--duration",
            "0.8",
        ],
        &out,
    );
    let angle = |r: &serde_json::Value| row(r, "jump_angle");
    let wrong = check_beside(&out, &["--f-nom", "60"]);
    assert_eq!(wrong["class"], "data_inconsistent", "{}", wrong["reasons"]);
    let ja = angle(&wrong);
    assert_eq!(ja["outcome"], "fail", "{ja}");
    assert!(
        ja["note"].as_str().unwrap().contains("f_nom = 60 Hz"),
        "{ja}"
    );
    let right = check_beside(&out, &[]);
    assert_eq!(angle(&right)["outcome"], "pass", "{}", angle(&right));
}

/// The minimal declaration (no phase quantities mapped, no source reactance, no LC filter)
/// of the droop at 2.0 pu exported every 0.2 ms: Phase 1 holds 5 samples, too few to read
/// the angle, so the excursion twice the terminal-stiff prediction is explained by a wrong
/// |Δθ| or the undeclared reactance alike: `inconclusive`, naming the fix (it was
/// `data_inconsistent`, a correct declaration called contradictory). Every 0.1 ms the angle
/// is read and the run is `compliant`.
#[test]
fn a_minimal_declaration_the_trace_cannot_complete_is_inconclusive() {
    let dir = temp_dir("models-minimal-coarse");
    let class = |step: &str| {
        let out = dir.join(format!("droop-{step}.csv"));
        simulate(
            &[
                "--model",
                "droop",
                "--i-max",
                "2.0",
                "--dtheta",
                "-25",
                "--output-step",
                step,
            ],
            &out,
        );
        let full = std::fs::read_to_string(out.with_extension("toml")).unwrap();
        let minimal = minimal_declaration(&full, false);
        assert!(!minimal.contains("v_abc"), "{minimal}");
        let cond = dir.join(format!("minimal-{step}.toml"));
        std::fs::write(&cond, minimal).unwrap();
        check_json(&out, &cond, &[])
    };
    let coarse = class("2e-4");
    assert_eq!(coarse["class"], "inconclusive", "{}", coarse["reasons"]);
    let why = coarse["reasons"][0].as_str().unwrap();
    assert!(
        why.contains("`initial_excursion`") && why.contains("network.source_x_pu"),
        "{why}"
    );
    let fine = class("1e-4");
    assert_eq!(fine["class"], "compliant", "{}", fine["reasons"]);
}

/// At SCR 5 and X/R 10 every model limited at 2.0 pu climbs out of its geometric dip a few
/// hundredths of a millisecond after the frozen-voltage prediction of its end, and has no
/// Phase-2 dip. Read from that predicted end, the climb (0.0035 pu for the droop) read as
/// I_eq 1.57 against a measured I_mono of 1.99 pu, itself inflated by the optimum's own climb:
/// a `control_deficiency` against a unit that behaves like the optimum. With the geometric
/// dip's tail left out (`geometric_tail_s`, 0.1 ms; they are 0.02–0.05 ms late), no trace
/// dips, the measured I_mono is at most the paper's, and the class is no finding (the test is
/// off the pack's cases: `inconclusive`).
#[test]
fn a_late_climb_out_of_the_geometric_dip_is_no_finding() {
    let dir = temp_dir("late-climb");
    for model in ["droop", "vsm", "hybrid"] {
        let out = dir.join(format!("{model}.csv"));
        let args = ["--model", model, "--i-max", "2.0", "--dtheta", "-25"];
        simulate(
            &[&args[..], &["--scr", "5", "--xr", "10", "--filter-ms", "1"]].concat(),
            &out,
        );
        let r = check_beside(&out, &[]);
        let dip = r["dip_measured_pu"].as_f64().unwrap();
        assert!(dip < 1e-4, "{model}: dip {dip}");
        let (raw, seen) = (
            r["i_mono_pu"].as_f64().unwrap(),
            r["i_mono_measured_pu"].as_f64().unwrap(),
        );
        assert!(
            seen <= raw + 1e-3,
            "{model}: measured I_mono {seen} vs {raw}"
        );
        assert_eq!(r["class"], "inconclusive", "{model}: {}", r["reasons"]);
    }
}

/// After +25° at SCR 5 and X/R 10 the frozen-voltage |i2| barely moves in Phase 1 (−0.0035
/// pu: the second-order rise nearly cancels the first-order fall) while the opposite jump's
/// rises by 0.2 pu, and no Proposition-1 dip is predicted at all. The droop model's |i2| (1
/// ms filter) rose by 0.0014 pu: `initial_current` called that "the opposite sign" and
/// `sampling` found 1 sample in a window of 1e-12 s, so a right declaration was
/// `data_inconsistent`. The hybrid's unfiltered |i2| moves against the prediction by 2 % of
/// the opposite's, more than a model-error share of 1.5 % allowed. Now neither fails, and the
/// droop's trace declared at −25° still is `data_inconsistent`.
#[test]
fn a_positive_jump_whose_current_barely_moves_is_not_contradictory() {
    let dir = temp_dir("positive-scr5");
    for (model, filter) in [("droop", &["--filter-ms", "1"][..]), ("hybrid", &[][..])] {
        let out = dir.join(format!("{model}.csv"));
        let args = ["--model", model, "--i-max", "1.3", "--dtheta", "25"];
        simulate(
            &[&args[..], &["--scr", "5", "--xr", "10"], filter].concat(),
            &out,
        );
        let r = check_beside(&out, &[]);
        let ic = row(&r, "initial_current");
        assert_eq!(ic["outcome"], "not_evaluated", "{model}: {ic}");
        assert_eq!(
            row(&r, "sampling")["outcome"],
            "pass",
            "{model}: {}",
            row(&r, "sampling")
        );
        assert_eq!(r["class"], "inconclusive", "{model}: {}", r["reasons"]);
    }
    let out = dir.join("droop.csv");
    let toml = std::fs::read_to_string(out.with_extension("toml")).unwrap();
    let wrong = dir.join("wrong.toml");
    std::fs::write(
        &wrong,
        toml.replace("dtheta_deg = 25.0", "dtheta_deg = -25.0"),
    )
    .unwrap();
    assert_eq!(check_json(&out, &wrong, &[])["class"], "data_inconsistent");
}

/// The climb left out as the geometric dip's tail starts no deeper than the predicted dip
/// and is back at P_pre within 0.1 ms. Injected into the droop at 2.0 pu (a pack case,
/// `compliant`; knots in ms after the jump : P_poi in pu, linear between them):
/// - a 0.3 pu dip at the Phase-2 window's start (0.97 at 1 ms, 0.70 at 1.5 ms, back at 1.9
///   ms), about 10× the 0.036 pu geometric dip;
/// - P held at the geometric dip's floor (0.965) until the window starts at 1.5 ms and back
///   at P_pre 0.45 ms later.
///
/// Each is a Phase-2 dip, `control_deficiency`, as before the allowance existed; reviews found
/// the first `compliant` with the allowance unbounded in depth, the second with 0.5 ms.
#[test]
fn a_dip_at_the_window_start_is_no_geometric_tail() {
    let dir = temp_dir("deep-start");
    let out = dir.join("droop.csv");
    let args = ["--model", "droop", "--i-max", "2.0", "--dtheta", "-25"];
    simulate(&[&args[..], &["--filter-ms", "1"]].concat(), &out);
    let text = std::fs::read_to_string(&out).unwrap();
    let deep = [(1.0, 0.9699), (1.25, 0.75), (1.5, 0.70), (1.9, 1.0)];
    let late = [(0.7, 0.96457), (1.5, 0.965), (1.95, 1.0), (2.15, 1.06926)];
    for knots in [&deep[..], &late[..]] {
        let dip_at = |ms: f64| {
            let k = knots.windows(2).find(|w| ms >= w[0].0 && ms <= w[1].0)?;
            let f = (ms - k[0].0) / (k[1].0 - k[0].0);
            Some(k[0].1 + f * (k[1].1 - k[0].1))
        };
        let edited: String = text
            .lines()
            .enumerate()
            .map(|(n, line)| {
                let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
                let ms = cells[0].parse::<f64>().map(|t| (t - 0.2) * 1e3);
                if let (true, Ok(ms)) = (n > 0, ms) {
                    if let Some(p) = dip_at(ms) {
                        cells[1] = format!("{p:e}");
                    }
                }
                cells.join(",") + "\n"
            })
            .collect();
        std::fs::write(&out, edited).unwrap();
        let r = check_beside(&out, &[]);
        let floor = knots.iter().map(|k| k.1).fold(f64::INFINITY, f64::min);
        let dip = r["dip_measured_pu"].as_f64().unwrap();
        assert!(dip > 0.9 * (1.0 - floor), "{knots:?}: {dip}");
        assert_eq!(
            r["class"], "control_deficiency",
            "{knots:?}: {}",
            r["reasons"]
        );
    }
}

/// A wrong sign of Δθ stays `data_inconsistent` when the current channel lags (a vendor's
/// 0.5 ms filter on top of the 1 ms one): the hybrid's −10° run declared +10° from the test
/// specification alone (no phase quantities, so `jump_angle` cannot read the angle), where
/// `initial_excursion` passes the wrong sign (the POI power dips alike for ±Δθ) and only the
/// current shows it. Its |i2| moves the wrong way by 7 % of the larger frozen-voltage response
/// to ±Δθ, well beyond the model error; a rule that asked a tenth of the opposite jump's
/// response let it through as `inconclusive`.
#[test]
fn a_wrong_sign_shows_in_a_lagged_current() {
    let dir = temp_dir("lagged-sign");
    let out = dir.join("hybrid.csv");
    let args = ["--model", "hybrid", "--i-max", "1.6", "--dtheta", "-10"];
    simulate(&[&args[..], &["--filter-ms", "1"]].concat(), &out);
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let col = header.split(',').position(|h| h == "I2 [pu]").unwrap();
    let (mut y, mut t_prev) = (None::<f64>, 0.0);
    let mut edited = format!("{header}\n");
    for line in lines {
        let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
        let (t, x) = (
            cells[0].parse::<f64>().unwrap(),
            cells[col].parse::<f64>().unwrap(),
        );
        let v = y.map_or(x, |v| v + (1.0 - (-(t - t_prev) / 0.5e-3).exp()) * (x - v));
        (y, t_prev) = (Some(v), t);
        cells[col] = format!("{v:e}");
        edited += &(cells.join(",") + "\n");
    }
    std::fs::write(&out, edited).unwrap();
    let full = std::fs::read_to_string(out.with_extension("toml")).unwrap();
    let wrong = dir.join("wrong.toml");
    let declared =
        minimal_declaration(&full, false).replace("dtheta_deg = -10.0", "dtheta_deg = 10.0");
    std::fs::write(&wrong, declared).unwrap();
    let r = check_json(&out, &wrong, &[]);
    assert_eq!(
        row(&r, "initial_current")["outcome"],
        "fail",
        "{}",
        row(&r, "initial_current")
    );
    assert_eq!(r["class"], "data_inconsistent", "{}", r["reasons"]);
}

/// Exported every 0.5 ms, the hybrid at +10° and P_pre 0.2 has 3 samples in Phase 1: too few
/// to read Δθ, and too few to fit the source reactance it is stiff behind (the LC ringing
/// aliased into them defeats the fit). Declared from the test specification alone, its
/// initial excursion is twice the terminal-stiff prediction, as a larger |Δθ| or that
/// reactance would make it: either declaration fits, so the test is `inconclusive`, naming
/// both; it was `data_inconsistent` ("is |Δθ| right?").
#[test]
fn too_few_phase1_samples_to_fit_a_reactance_are_no_contradiction() {
    let dir = temp_dir("few-phase1");
    let out = dir.join("hybrid.csv");
    let args = ["--model", "hybrid", "--i-max", "1.3", "--dtheta", "10"];
    simulate(
        &[&args[..], &["--p-pre", "0.2", "--output-step", "0.0005"]].concat(),
        &out,
    );
    let full = std::fs::read_to_string(out.with_extension("toml")).unwrap();
    let minimal = dir.join("minimal.toml");
    std::fs::write(&minimal, minimal_declaration(&full, false)).unwrap();
    let r = check_json(&out, &minimal, &[]);
    let ie = row(&r, "initial_excursion");
    assert_eq!(ie["outcome"], "fail", "{ie}");
    assert!(
        ie["note"].as_str().unwrap().contains("too few to tell"),
        "{ie}"
    );
    assert_eq!(r["class"], "inconclusive", "{}", r["reasons"]);
}
