//! End-to-end tests of `gfmcheck check` on the demo fixtures (one per class), on the same
//! trace written in the other readers' formats, and on hostile inputs.

use gfmcheck::rules;
use gfmcheck::trace::{comtrade, delimited, mcap, pscad, ReadOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("binary runs")
}

fn check_json(trace: &str, conditions: &str, extra: &[&str]) -> (Value, i32) {
    let mut args = vec![
        "check",
        trace,
        "--conditions",
        conditions,
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{args:?}: {e}; stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (v, out.status.code().unwrap_or(-1))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfmcheck-e2e-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_demo_class_with_its_exit_code() {
    for (case, class, code, pack) in [
        ("compliant", "compliant", 0, "two-tier"),
        (
            "physical_limitation",
            "physical_limitation",
            0,
            "fixtures/demo/strict-direction.toml",
        ),
        ("insufficient_margin", "insufficient_margin", 1, "two-tier"),
        ("control_deficiency", "control_deficiency", 1, "two-tier"),
        ("data_inconsistent", "data_inconsistent", 1, "two-tier"),
        ("inconclusive", "inconclusive", 3, "two-tier"),
    ] {
        let (v, got) = check_json(
            &format!("fixtures/demo/{case}.csv"),
            &format!("fixtures/demo/{case}.toml"),
            &["--rules", pack],
        );
        assert_eq!(v["class"], class, "{case}: {}", v["reasons"]);
        assert_eq!(got, code, "{case}");
        for k in gfmcheck::check::FIXED_KEYS {
            assert!(v.get(k).is_some(), "{case}: key {k}");
        }
    }
}

#[test]
fn two_tier_applies_tier_a_at_reduced_and_tier_b_at_rated_dispatch() {
    let ids = |v: &Value| -> Vec<String> {
        v["criteria"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["result"] != "not_applicable")
            .map(|c| c["id"].as_str().unwrap().to_string())
            .collect()
    };
    let (reduced, _) = check_json(
        "fixtures/demo/compliant.csv",
        "fixtures/demo/compliant.toml",
        &[],
    );
    let (rated, _) = check_json(
        "fixtures/demo/insufficient_margin.csv",
        "fixtures/demo/insufficient_margin.toml",
        &[],
    );
    assert!(
        ids(&reduced).iter().any(|i| i.starts_with("A-"))
            && !ids(&reduced).iter().any(|i| i.starts_with("B-")),
        "{:?}",
        ids(&reduced)
    );
    assert!(
        ids(&rated).iter().any(|i| i.starts_with("B-"))
            && !ids(&rated).iter().any(|i| i.starts_with("A-")),
        "{:?}",
        ids(&rated)
    );
}

#[test]
fn the_same_trace_in_every_reader_format_gets_the_same_class() {
    let src = root().join("fixtures/demo/control_deficiency.csv");
    let t = delimited::parse_bytes(
        "cd.csv",
        &std::fs::read(&src).unwrap(),
        &ReadOptions::default(),
    )
    .unwrap();
    let dir = tmp("formats");
    let (inf, outs) = pscad::write(&t, "cd");
    std::fs::write(dir.join("cd.inf"), inf).unwrap();
    for (n, text) in outs {
        std::fs::write(dir.join(n), text).unwrap();
    }
    let (cfg, dat) = comtrade::write(&t, "DEMO", comtrade::DatFormat::Float32);
    std::fs::write(dir.join("cd.cfg"), cfg).unwrap();
    std::fs::write(dir.join("cd.dat"), dat).unwrap();
    std::fs::write(dir.join("cd.mcap"), mcap::write_json(&t, "/poi", true)).unwrap();
    let cond = root().join("fixtures/demo/control_deficiency.toml");
    let cond = cond.to_str().unwrap();
    let cases: [(&str, Vec<&str>); 3] = [
        (
            "cd.inf",
            vec![
                "--map",
                "p_poi=Main:P_POI [pu]",
                "--map",
                "i2=Main:I2 [pu]",
                "--p-unit",
                "pu",
                "--i-unit",
                "pu",
            ],
        ),
        (
            "cd.cfg",
            vec!["--map", "p_poi=P_POI [pu]", "--map", "i2=I2 [pu]"],
        ),
        (
            "cd.mcap",
            vec![
                "--map",
                "p_poi=/poi.P_POI [pu]",
                "--map",
                "i2=/poi.I2 [pu]",
                "--mcap-time-field",
                "t",
                "--p-unit",
                "pu",
                "--i-unit",
                "pu",
            ],
        ),
    ];
    for (file, extra) in cases {
        let (v, code) = check_json(dir.join(file).to_str().unwrap(), cond, &extra);
        assert_eq!(v["class"], "control_deficiency", "{file}: {}", v["reasons"]);
        assert_eq!(code, 1);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn hostile_names_are_escaped_and_bad_inputs_exit_2() {
    let dir = tmp("hostile");
    let src = std::fs::read_to_string(root().join("fixtures/demo/compliant.csv")).unwrap();
    let hostile = src.replacen("P_POI [pu]", "<script>alert(1)</script> [pu]", 1);
    let trace = dir.join("<img src=x onerror=alert(1)>.csv");
    std::fs::write(&trace, hostile).unwrap();
    let cond = root().join("fixtures/demo/compliant.toml");
    let out = run(&[
        "check",
        trace.to_str().unwrap(),
        "--conditions",
        cond.to_str().unwrap(),
        "--map",
        "p_poi=<script>alert(1)</script> [pu]",
        "--format",
        "html",
    ]);
    let html = String::from_utf8(out.stdout).unwrap();
    assert!(
        html.contains("&lt;script&gt;") && !html.contains("<script>alert"),
        "channel name escaped"
    );
    assert!(
        !html.contains("<img src=x") && html.contains("&lt;img src=x"),
        "path escaped"
    );
    // Huge values: i2 far above the declared I_max is a finding, not a crash.
    let huge = src
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 3000 {
                let mut c: Vec<&str> = l.split(',').collect();
                c[2] = "1e300";
                c.join(",")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    let huge_path = dir.join("huge.csv");
    std::fs::write(&huge_path, huge).unwrap();
    let (v, code) = check_json(huge_path.to_str().unwrap(), cond.to_str().unwrap(), &[]);
    assert_eq!(
        (v["class"].as_str().unwrap(), code),
        ("data_inconsistent", 1)
    );
    // A trace that ends at the jump: a 0-sample window is inconclusive, exit 3.
    let short: String = src.lines().take(2001).collect::<Vec<_>>().join("\n") + "\n";
    let short_path = dir.join("short.csv");
    std::fs::write(&short_path, short).unwrap();
    let (v, code) = check_json(short_path.to_str().unwrap(), cond.to_str().unwrap(), &[]);
    assert_eq!((v["class"].as_str().unwrap(), code), ("inconclusive", 3));
    // Bad declarations and usage: exit 2 naming the problem.
    let bad_cond = dir.join("bad.toml");
    std::fs::write(&bad_cond, "[test]\ndtheta_deg = -25\nbogus_key = 1\n").unwrap();
    for (args, needle) in [
        (
            vec![
                "check",
                "fixtures/demo/compliant.csv",
                "--conditions",
                bad_cond.to_str().unwrap(),
            ],
            "bogus_key",
        ),
        (
            vec!["check", "fixtures/demo/compliant.csv", "--jump-time", "0.2"],
            "I_max",
        ),
        (
            vec![
                "check",
                "fixtures/demo/compliant.csv",
                "--conditions",
                cond.to_str().unwrap(),
                "--rules",
                "no-such-pack",
            ],
            "no-such-pack",
        ),
        (
            vec![
                "check",
                "fixtures/demo/compliant.csv",
                "--conditions",
                cond.to_str().unwrap(),
                "--map",
                "p_poi=NOPE",
            ],
            "NOPE",
        ),
        (
            vec![
                "check",
                "no/such/file.csv",
                "--conditions",
                cond.to_str().unwrap(),
            ],
            "no/such/file.csv",
        ),
    ] {
        let out = run(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(needle),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rules_subcommands() {
    let out = run(&["rules", "list"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for id in [
        "two-tier",
        "ercot-ags-esr",
        "aemo-gfm",
        "miso-bpm015-h",
        "miso-bpm015-i",
        "neso-gfm",
        "entsoe-tg-gfc",
        "rte-dycov-1c548a69",
        "rte-dycov-b7576cb0",
    ] {
        assert!(text.contains(id), "{id} listed");
    }
    // `rules show` lists the status of every criterion, and `--toml` prints the text.
    for id in rules::builtin_list() {
        let out = run(&["rules", "show", id]);
        assert!(out.status.success(), "{id}");
        let shown = String::from_utf8(out.stdout).unwrap();
        let pack = rules::RulePack::resolve(id).unwrap();
        for c in pack.criteria() {
            let row = shown
                .lines()
                .find(|l| l.split_whitespace().next() == Some(c.id.as_str()))
                .unwrap_or_else(|| panic!("{id}: no row for {}", c.id));
            assert!(row.contains(c.status.as_str()), "{id}: {row}");
        }
        let toml = run(&["rules", "show", id, "--toml"]);
        assert_eq!(
            toml.stdout,
            rules::builtin(id).unwrap().1.as_bytes(),
            "{id}"
        );
    }
    // A retired id names what replaced it, with exit 2.
    let out = run(&["rules", "show", "miso-bpm015"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("miso-bpm015-h"));
    let files: Vec<String> = std::fs::read_dir(root().join("rules"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    let mut args = vec!["rules", "validate"];
    args.extend(files.iter().map(String::as_str));
    assert!(run(&args).status.success());
    let dir = tmp("rules");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(root().join("rules/two-tier.toml"))
            .unwrap()
            .replacen("metric = \"rise_time\"", "metric = \"rise_tme\"", 1),
    )
    .unwrap();
    let out = run(&["rules", "validate", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("rise_tme"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn envelope_command_prints_the_csv_interface() {
    let out = run(&[
        "envelope", "--d", "152", "--h", "2", "--xeff", "0.25", "--scr", "10", "--dtheta", "-5",
        "--p0", "0.5", "--t-end", "0.1", "--dt", "0.005", "--format", "csv",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "time_s,p_pcc_pu,p_down_pu,p_up_pu"
    );
    assert_eq!(text.lines().count(), 22);
    let out = run(&[
        "envelope", "--d", "152", "--h", "0", "--xeff", "0.25", "--scr", "10", "--dtheta", "-5",
        "--p0", "0.5",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn demo_writes_reports_for_every_class() {
    let dir = tmp("demo");
    let out = run(&["demo", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for case in [
        "compliant",
        "physical_limitation",
        "insufficient_margin",
        "control_deficiency",
        "data_inconsistent",
        "inconclusive",
    ] {
        for ext in ["md", "html", "json"] {
            assert!(dir.join(format!("{case}.{ext}")).is_file(), "{case}.{ext}");
        }
        let v: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{case}.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(v["class"], case);
        // Each verdict is printed once (one check per case, rendered three ways).
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            stderr.matches(&format!("gfmcheck: {case} (")).count(),
            1,
            "{case}: {stderr}"
        );
        // JSON gives the jump in degrees beside radians, without binary noise.
        let c = &v["conditions"];
        assert!(
            (c["dtheta_deg"].as_f64().unwrap().to_radians() - c["dtheta_rad"].as_f64().unwrap())
                .abs()
                < 1e-15
        );
        // The demo's jumps are whole degrees: tidy keeps them whole (no 29.999999999999996).
        assert!(
            c["dtheta_deg"].as_f64().unwrap().fract() == 0.0,
            "{}",
            c["dtheta_deg"]
        );
    }
    assert!(String::from_utf8_lossy(&out.stdout).contains(&dir.display().to_string()));
    std::fs::remove_dir_all(Path::new(&dir)).unwrap();
}

/// A value out of range in the conditions file is shown in the file (its name, the key and
/// its line; exit 2), and the flag that overrides it is named as the other fix; the same
/// value given by the flag is shown with the flag.
#[test]
fn an_out_of_range_value_is_placed_where_it_was_declared() {
    let dir = tmp("placed");
    let good = std::fs::read_to_string(root().join("fixtures/demo/compliant.toml")).unwrap();
    let trace = root().join("fixtures/demo/compliant.csv");
    // The exit code and stderr of `check` on the trace under `cond` (and `extra` flags).
    let refused = |cond: &Path, extra: &[&str]| {
        let mut args = vec![
            "check",
            trace.to_str().unwrap(),
            "--conditions",
            cond.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{err}");
        err
    };
    for (from, to, key, line, flag) in [
        ("scr = 3.0", "scr = 0.0", "network.scr", 11, "--scr"),
        (
            "i_max_pu = 1.5",
            "i_max_pu = -1.5",
            "test.i_max_pu",
            7,
            "--i-max",
        ),
        (
            "dtheta_deg = -10.0",
            "dtheta_deg = 0.0",
            "test.dtheta_deg",
            5,
            "--dtheta",
        ),
        (
            "i_th_pu = 1.2",
            "i_th_pu = 1.7",
            "test.i_th_pu",
            8,
            "--i-th",
        ),
        (
            "f_nom_hz = 60.0",
            "f_nom_hz = 5000.0",
            "network.f_nom_hz",
            14,
            "--f-nom",
        ),
    ] {
        assert!(good.contains(from));
        let cond = dir.join(format!("{}.toml", key.replace('.', "-")));
        std::fs::write(&cond, good.replace(from, to)).unwrap();
        let err = refused(&cond, &[]);
        let place = format!("{}: line {line}, key `{key}`: ", cond.display());
        assert!(err.contains(&place), "{place} in {err}");
        assert!(err.contains(&format!("`{flag}`")), "{err}");
    }
    // A bound setting of the file's `[bound]` section, placed the same way.
    let text = format!("{good}\n[bound]\ngeometric_tail_s = 0.002\n");
    let line = text
        .lines()
        .position(|l| l.starts_with("geometric_tail_s"))
        .unwrap()
        + 1;
    let cond = dir.join("bound.toml");
    std::fs::write(&cond, &text).unwrap();
    let err = refused(&cond, &[]);
    let place = format!(
        "{}: line {line}, key `bound.geometric_tail_s`: ",
        cond.display()
    );
    assert!(
        err.contains(&place) && err.contains("`--geometric-tail`"),
        "{place} in {err}"
    );
    // Declared by the flag, the flag is named and no file is.
    let err = refused(
        &root().join("fixtures/demo/compliant.toml"),
        &["--scr", "0"],
    );
    assert!(
        err.contains("`--scr` = 0") && !err.contains("compliant.toml"),
        "{err}"
    );
}

/// Settings away from their defaults, from the conditions file or from flags, are listed as
/// a finding beside the class (a large `dip_tol_pu` hides dips); with the defaults there is
/// no such finding.
#[test]
fn settings_away_from_their_defaults_are_a_finding() {
    let findings = |v: &Value| -> Vec<String> {
        v["findings"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["finding"] == "non_default_settings")
            .map(|f| f["text"].as_str().unwrap().to_string())
            .collect()
    };
    let (trace, conditions) = (
        "fixtures/demo/compliant.csv",
        "fixtures/demo/compliant.toml",
    );
    let (v, _) = check_json(trace, conditions, &[]);
    assert!(findings(&v).is_empty(), "{:?}", findings(&v));
    let text = std::fs::read_to_string(root().join(conditions)).unwrap();
    let dir = tmp("non-default");
    let edited = dir.join("edited.toml");
    std::fs::write(&edited, format!("{text}\n[bound]\ndip_tol_pu = 0.05\n")).unwrap();
    let (v, _) = check_json(
        trace,
        edited.to_str().unwrap(),
        &["--geometric-tail", "0.0002"],
    );
    let listed = findings(&v);
    assert_eq!(listed.len(), 1, "{listed:?}");
    assert!(
        listed[0].contains("dip_tol_pu = 0.05 (default 0.0001)"),
        "{}",
        listed[0]
    );
    assert!(
        listed[0].contains("geometric_tail_s = 0.0002 (default 0.0001)"),
        "{}",
        listed[0]
    );
}
