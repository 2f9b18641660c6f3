//! End-to-end tests of the `gfmcheck` binary: JSON keys fixed by the interface, files written,
//! and exit code 2 with a message naming the flag for bad input.

use serde_json::Value;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn json(args: &[&str]) -> Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn has_keys(v: &Value, keys: &[&str]) {
    for k in keys {
        assert!(v.get(k).is_some(), "missing key {k} in {v}");
    }
}

#[test]
fn dip_json_has_the_interface_keys() {
    let v = json(&[
        "dip", "--dtheta", "-25", "--pq-ref", "grid", "--format", "json",
    ]);
    has_keys(
        &v,
        &[
            "gamma",
            "p_poi_0minus_pu",
            "p_poi_0plus_pu",
            "p_g_0minus_pu",
            "p_g_0plus_pu",
            "p_c_0minus_pu",
            "p_c_0plus_pu",
        ],
    );
    let drop = 1.0 - v["p_g_0plus_pu"].as_f64().unwrap() / v["p_g_0minus_pu"].as_f64().unwrap();
    assert!((drop - (1.0 - 25f64.to_radians().cos())).abs() < 1e-12);
}

#[test]
fn ideal_json_has_the_interface_keys() {
    let v = json(&["ideal", "--format", "json"]);
    has_keys(&v, &["i_max_ideal_pu", "t_peak_s", "t_lim_s"]);
    let none = json(&["ideal", "--dtheta", "20", "--format", "json"]);
    assert!(
        none["t_lim_s"].is_null(),
        "positive jump has no t_lim: {none}"
    );
}

#[test]
fn bound_json_and_trajectory_file() {
    let dir = std::env::temp_dir().join(format!("gfmcheck-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("traj.csv");
    let v = json(&[
        "bound",
        "--i-max",
        "1.3",
        "--step",
        "2e-4",
        "--format",
        "json",
        "--trajectory",
        path.to_str().unwrap(),
    ]);
    has_keys(
        &v,
        &["p_min_ph2_pu", "t_lim_s", "solver_status", "iterations"],
    );
    assert_eq!(v["solver_status"], "Solved");
    let csv = std::fs::read_to_string(&path).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,p_poi_pu,i2_mag_pu,vc_mag_pu,vc_angle_rad,phase"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(
        rows.windows(2).all(|w| w[1][0] >= w[0][0]),
        "time is non-decreasing"
    );
    let p_min = rows
        .iter()
        .filter(|r| r[5] == 2.0)
        .map(|r| r[1])
        .fold(f64::INFINITY, f64::min);
    assert!(p_min <= v["p_min_ph2_pu"].as_f64().unwrap() + 1e-12);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mono_json_status_values() {
    let v = json(&["mono", "--step", "2e-4", "--format", "json"]);
    has_keys(&v, &["i_mono_pu", "status"]);
    assert_eq!(v["status"], "found");
    let v = json(&["mono", "--dtheta", "25", "--format", "json"]);
    assert_eq!(v["status"], "no_limiting_phase");
    assert!(v["i_mono_pu"].is_null());
}

#[test]
fn sweep_rows_carry_inputs_and_result() {
    let out = run(&[
        "sweep",
        "--dtheta-list",
        "-20,-25",
        "--step",
        "2e-4",
        "--format",
        "csv",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for k in [
        "dtheta_deg",
        "i_th_pu",
        "horizon_tau",
        "scr",
        "xr",
        "p_pre_pu",
        "i_mono_pu",
        "status",
    ] {
        assert!(header.contains(&k), "missing column {k}");
    }
    assert_eq!(lines.count(), 2);
    let v = json(&[
        "sweep",
        "--dtheta-list",
        "-25",
        "--step",
        "2e-4",
        "--i-max-list",
        "1.3:1.5:0.1",
        "--format",
        "json",
    ]);
    assert_eq!(v.as_array().unwrap().len(), 3);
    has_keys(&v[0], &["i_max_pu", "p_min_ph2_pu", "solver_status"]);
}

#[test]
fn bad_input_exits_2_naming_the_flag() {
    for (args, needle) in [
        (vec!["dip", "--scr", "0"], "scr"),
        (vec!["dip", "--dtheta", "200"], "dtheta"),
        (vec!["bound", "--i-max", "1.0"], "i-max"),
        (vec!["bound", "--i-max", "1.3", "--step=-1"], "step"),
        (vec!["mono", "--p-pre", "9", "--scr", "1"], "P_pre"),
        (vec!["sweep", "--dtheta-list", "-25,abc"], "--dtheta-list"),
        (vec!["dip", "--no-such-flag"], "no-such-flag"),
        (vec!["dip", "--xr", "NaN"], "xr"),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle),
            "{args:?}: stderr does not name {needle}: {err}"
        );
    }
}

/// Every robustness variation label is a flag with a value the command line accepts (the
/// labels once printed `idealrecovery` for `ideal-recovery`).
#[test]
fn robustness_labels_are_real_flag_values() {
    use gfmcheck::bound::{BoundSettings, RefOrigin, WindowStart};
    use gfmcheck::check::VariationKind;
    use gfmcheck::conditions::{PqReference, TestConditions};
    let mut labels = Vec::new();
    for (pq, w, r) in [
        (
            PqReference::Poi,
            WindowStart::IdealRecovery,
            RefOrigin::Tlim,
        ),
        (PqReference::Grid, WindowStart::Tlim, RefOrigin::Jump),
    ] {
        let mut c = TestConditions::new();
        c = c.with_pq_ref(pq);
        let s = BoundSettings {
            window_start: w,
            ref_origin: r,
            ..BoundSettings::default()
        };
        labels.extend(
            VariationKind::all(&c, &s, 2.0)
                .iter()
                .map(|k| k.to_string()),
        );
    }
    for value in [
        "ideal-recovery",
        "recovery",
        "tlim",
        "jump",
        "grid",
        "terminal",
        "poi",
    ] {
        assert!(
            labels.iter().any(|l| l.ends_with(&format!(" {value}"))),
            "{value} in {labels:?}"
        );
    }
    for label in &labels {
        if label.starts_with("SCR × ") {
            continue;
        }
        let (flag, value) = label.split_once(' ').expect("flag value");
        let out = run(&["dip", &format!("--{flag}"), value, "--format", "json"]);
        assert!(
            out.status.success(),
            "label `{label}`: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A reader that closes the pipe early ends the program quietly with exit 0, and `-` as an
/// output file is standard output.
#[test]
fn closed_pipe_is_quiet_and_dash_is_stdout() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .args(["ideal", "--trajectory", "-", "--t-end", "0.05"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    let mut first = [0u8; 16];
    child
        .stdout
        .take()
        .expect("stdout")
        .read_exact(&mut first)
        .expect("some output");
    // stdout is now closed: the rest of the write hits a broken pipe.
    let out = child.wait_with_output().expect("exits");
    assert!(
        first.starts_with(b"t_s,"),
        "{:?}",
        String::from_utf8_lossy(&first)
    );
    assert!(out.status.success(), "exit {:?}", out.status.code());
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&[
        "bound",
        "--i-max",
        "1.3",
        "--step",
        "2e-4",
        "--trajectory",
        "-",
    ]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("t_s,p_poi_pu"));
}

/// Library errors name library fields; the binary shows the flag that sets them.
#[test]
fn setting_errors_name_the_flag() {
    let out = run(&["bound", "--i-max", "1.3", "--v-max", "0.5"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`--v-max`") && !err.contains("v_max_pu"),
        "{err}"
    );
}

/// `-o` naming an input (the trace, the conditions, the pack, or a link to one of them) is
/// refused with exit 2 naming both, and the input is left byte for byte as it was (issue 9,
/// item 2).
#[test]
fn output_naming_an_input_is_refused_and_the_input_kept() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("gfmcheck-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.csv");
    let cond = dir.join("t.toml");
    let pack = dir.join("p.toml");
    std::fs::copy(root.join("fixtures/demo/compliant.csv"), &trace).unwrap();
    std::fs::copy(root.join("fixtures/demo/compliant.toml"), &cond).unwrap();
    std::fs::copy(root.join("rules/two-tier.toml"), &pack).unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&trace, &link).unwrap();
    let before: Vec<Vec<u8>> = [&trace, &cond, &pack]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    for out in [&trace, &cond, &pack, &link] {
        let o = run(&[
            "check",
            &s(&trace),
            "--conditions",
            &s(&cond),
            "--rules",
            &s(&pack),
            "-o",
            &s(out),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{out:?}: {err}");
        assert!(err.contains("this is the input"), "{err}");
    }
    let after: Vec<Vec<u8>> = [&trace, &cond, &pack]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    assert_eq!(before, after, "no input was touched");
    // A new path is written as before.
    let report = dir.join("report.md");
    let o = run(&[
        "check",
        &s(&trace),
        "--conditions",
        &s(&cond),
        "-o",
        &s(&report),
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert!(std::fs::read_to_string(&report)
        .unwrap()
        .contains("Compliant"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Trace settings outside their range are refused with exit 2 naming the flag, never read as
/// "no filter" or a jump outside the trace (issue 9, item 6); `--filter-ms inf` used to panic.
#[test]
fn trace_settings_out_of_range_are_refused() {
    for (flag, value) in [
        ("--filter-ms", "NaN"),
        ("--filter-ms", "-1"),
        ("--filter-ms", "inf"),
        ("--jump-time", "NaN"),
        ("--jump-time", "inf"),
    ] {
        let o = run(&[
            "check",
            concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/demo/compliant.csv"),
            "--conditions",
            concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/demo/compliant.toml"),
            &format!("{flag}={value}"),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(err.contains(&format!("`{flag}`")), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// An MCAP file with no decodable topic is listed by `inspect` (topics, encodings, message
/// counts and the reason), exit 0, instead of failing (issue 9).
#[test]
fn inspect_lists_the_topics_of_an_undecodable_mcap() {
    let v = json(&[
        "inspect",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fixtures/external/ros2-rosbag2/cdr_test/cdr_test_0.mcap"
        ),
        "--format",
        "json",
    ]);
    assert_eq!(v["samples"], 0);
    let topics = v["topics"].as_array().expect("topics listed");
    assert_eq!(topics.len(), 2, "{v}");
    assert_eq!(topics[0]["topic"], "/test_topic");
    assert_eq!(topics[0]["message_encoding"], "cdr");
    assert_eq!(topics[0]["schema_encoding"], "ros2msg");
    assert_eq!(topics[0]["messages"], 3);
    assert_eq!(topics[0]["decodable"], false);
    assert!(
        v["warnings"][0].as_str().unwrap().contains("not supported"),
        "{v}"
    );
}

/// Completion scripts come from the parser (bash accepts its script; every subcommand is in
/// it), and the man page is roff naming the command and its subcommands.
#[test]
fn completions_and_man_page() {
    for shell in ["bash", "zsh", "fish"] {
        let out = run(&["completions", shell]);
        assert!(out.status.success(), "{shell}");
        let text = String::from_utf8(out.stdout).unwrap();
        for sub in ["check", "audit", "inspect", "rules"] {
            assert!(text.contains(sub), "{shell}: {sub}");
        }
        if shell == "bash" {
            let mut child = Command::new("bash")
                .arg("-n")
                .stdin(std::process::Stdio::piped())
                .spawn()
                .unwrap();
            use std::io::Write;
            child
                .stdin
                .take()
                .unwrap()
                .write_all(text.as_bytes())
                .unwrap();
            assert!(
                child.wait().unwrap().success(),
                "bash -n rejects the script"
            );
        }
    }
    assert_eq!(run(&["completions", "tcsh"]).status.code(), Some(2));
    let man = String::from_utf8(run(&["man"]).stdout).unwrap();
    assert!(
        man.contains(".TH gfmcheck 1"),
        "{}",
        &man[..200.min(man.len())]
    );
    assert!(man.contains("check") && man.contains("audit"));
}

/// `check --help` groups its flags, and the groups hold the flags they name.
#[test]
fn check_help_is_grouped() {
    let help = String::from_utf8(run(&["check", "--help"]).stdout).unwrap();
    let pos = |s: &str| help.find(s).unwrap_or_else(|| panic!("{s} missing"));
    let groups = [
        "Input and output:",
        "Test conditions:",
        "Measurement: trace reading and channel mapping:",
        "Bound conventions:",
        "Advanced solver settings:",
    ];
    for w in groups.windows(2) {
        assert!(pos(w[0]) < pos(w[1]), "{} before {}", w[0], w[1]);
    }
    let within = |flag: &str, group: &str| {
        let g = pos(group);
        let next = groups
            .iter()
            .map(|x| pos(x))
            .filter(|&p| p > g)
            .min()
            .unwrap_or(help.len());
        let f = pos(flag);
        assert!(g < f && f < next, "{flag} is not under {group}");
    };
    within("--dtheta", "Test conditions:");
    within("--map", "Measurement: trace reading and channel mapping:");
    within("--window-tail", "Bound conventions:");
    within("--w-r", "Advanced solver settings:");
    within("--q-radial", "Advanced solver settings:");
    within("--format", "Input and output:");
    assert!(help.contains("Examples:"));
}

/// `-o` naming a file of the trace's set that this run does not read (a PSCAD `.out` that
/// `--keep` skips) is refused too: it is the vendor's data, not a report.
#[test]
fn output_naming_an_unread_companion_is_refused() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("gfmcheck-companion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["SIM3.inf", "SIM3_01.out", "SIM3_02.out", "SIM3_03.out"] {
        std::fs::copy(
            root.join("fixtures/external/cleitoncmf-minicurso-sim3")
                .join(f),
            dir.join(f),
        )
        .unwrap();
    }
    let out = dir.join("SIM3_03.out");
    let before = std::fs::read(&out).unwrap();
    let o = run(&[
        "check",
        dir.join("SIM3.inf").to_str().unwrap(),
        "--keep",
        "Main:Ia:1",
        "--map",
        "p_poi=Main:Ia:1",
        "--i-max",
        "1.5",
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("this is the input"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), before);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `inspect`'s text lists a file's warnings apart (`; `), not run together by a space.
#[test]
fn inspect_text_keeps_warnings_apart() {
    let dir = std::env::temp_dir().join(format!("gfmcheck-inspect-warn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two-warnings.csv");
    let rows: String = (0..50)
        .map(|k| format!("{},1.0,1.0\n", k as f64 * 0.1))
        .collect();
    std::fs::write(&path, format!("time_ms,P,P\n{rows}")).unwrap();
    let out = run(&["inspect", path.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("warnings")).unwrap();
    assert!(
        line.contains("converted to seconds; column 3 header"),
        "{line}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
