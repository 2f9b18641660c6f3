//! Rule packs a reviewer can cite (issue 13), end to end through `gfmcheck check` on the demo
//! traces: the current-limit relaxation is keyed on the declared I_max, never on I_th alone; a
//! `warn` the pack maps to a class reaches the class; a trace shorter than a criterion's window
//! is `inconclusive` for that criterion; secondary and unverified thresholds are shown as such.

mod common;

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

/// Runs the binary from the project root.
fn gfmcheck(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// Runs `args` and reads its JSON report and exit code.
fn json(args: &[&str]) -> (Value, i32) {
    let out = gfmcheck(args);
    let v = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&out.stderr)));
    (v, out.status.code().expect("exit code"))
}

fn check(extra: &[&str]) -> (Value, i32) {
    let mut args = vec![
        "check",
        "fixtures/demo/compliant.csv",
        "--conditions",
        "fixtures/demo/compliant.toml",
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    json(&args)
}

fn result(v: &Value, id: &str) -> String {
    v["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == id)
        .unwrap_or_else(|| panic!("no criterion {id}"))["result"]
        .as_str()
        .unwrap()
        .to_string()
}

/// The compliant demo trace peaks at |i2| = 0.998 pu with I_max 1.5 pu. Declared with a
/// limiter threshold I_th of 0.95 pu it crosses I_th, but it never reaches I_max: ERCOT's
/// "when the inverter reaches its current limit" relaxation must not apply.
#[test]
fn limit_reached_means_i_max_never_i_th_alone() {
    let (v, _) = check(&["--rules", "ercot-ags-esr", "--i-th", "0.95"]);
    for id in ["direction", "peak", "rise", "sustain"] {
        assert_eq!(result(&v, id), "pass", "{id} is evaluated, not relaxed");
    }
    assert_eq!(
        result(&v, "damped"),
        "not_applicable",
        "only for current-limited tests"
    );
    // The same under the default pack: tier A is evaluated in full.
    let (v, code) = check(&["--i-th", "0.95"]);
    assert_eq!((v["class"].as_str(), code), (Some("compliant"), 0));
    for id in ["A-direction", "A-peak", "A-rise", "A-sustain"] {
        assert_eq!(result(&v, id), "pass", "{id}");
    }
}

/// Declared I_max 0.99 pu: |i2| is held at ≥ 0.98·I_max for more than 2 ms at P_pre 0.5 pu,
/// so two-tier's `A-no-limit` warns, and the pack maps it to insufficient_margin: the class
/// follows the mapping (before issue 13 it stayed `compliant` with exit 0).
#[test]
fn a_warn_the_pack_maps_reaches_the_class() {
    let (v, code) = check(&["--i-th", "0.9", "--i-max", "0.99"]);
    assert_eq!(result(&v, "A-no-limit"), "warn");
    assert_eq!(v["class"], "insufficient_margin", "{}", v["reasons"]);
    assert_ne!(code, 0);
    let reason = v["reasons"][0].as_str().unwrap();
    assert!(
        reason.contains("A-no-limit") && reason.contains("mapped"),
        "{reason}"
    );
    let a = v["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "A-no-limit")
        .unwrap();
    assert_eq!(a["maps_to"], "insufficient_margin");
}

/// The demo trace runs 0.3 s after the jump. MISO App. H (d) asks the oscillation to be
/// settled by the next jump 5 s later and (e) the distortion to dissipate over 2 × 0.5 s: both
/// are `inconclusive`, and so is the class, although every short criterion passes.
#[test]
fn a_too_short_trace_is_inconclusive_for_the_long_criteria() {
    let (v, code) = check(&["--rules", "miso-bpm015-h"]);
    for id in ["H-direction", "H-peak", "H-rise", "H-settle"] {
        assert_eq!(result(&v, id), "pass", "{id}");
    }
    assert_eq!(result(&v, "H-oscillation"), "inconclusive");
    assert_eq!(result(&v, "H-distortion"), "inconclusive");
    assert_eq!(v["case_check"]["case"], "H-pj10");
    assert_eq!(v["case_check"]["matches"], true);
    assert_eq!((v["class"].as_str(), code), (Some("inconclusive"), 3));
    let reasons = v["reasons"].to_string();
    assert!(
        reasons.contains("H-oscillation") && reasons.contains("H-distortion"),
        "{reasons}"
    );
}

/// Secondary and unverified thresholds are labelled in the report, and they warn.
#[test]
fn reports_show_unverified_and_secondary_criteria_as_such() {
    let out = gfmcheck(&[
        "check",
        "fixtures/demo/compliant.csv",
        "--conditions",
        "fixtures/demo/compliant.toml",
        "--rules",
        "ercot-ags-esr",
        "--format",
        "md",
    ]);
    let md = String::from_utf8(out.stdout).unwrap();
    // The source line of each criterion, beneath the table.
    let row = |id: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("- `{id}`: ")))
            .unwrap_or_else(|| panic!("{id}: {md}"))
            .to_string()
    };
    assert!(row("rise").contains("**unverified** · "), "{}", row("rise"));
    assert!(row("peak").contains("**secondary** · "), "{}", row("peak"));
    assert!(row("stable-return").contains("**unverified** · "));
    assert!(row("damped").contains("`: interpretation · "));
}

/// The DyCoV Underdamped resource, moved in time or cut short, against the matching RTE pack:
/// DyCoV's band on the trace's clock moves with the clock's origin, so a miss with the jump
/// away from t = 0 decides nothing, and a trace shorter than the pack's span is inconclusive,
/// even when it has not settled by its end. Never `control_deficiency`.
#[test]
fn dycov_curve_moved_or_cut_is_never_a_control_deficiency() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join(
        "fixtures/external/dynawo-dycov-gfm-phase-jump/Underdamped_PhaseJump_DeltaP_event.csv",
    ))
    .unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let dir = std::env::temp_dir().join(format!("gfmcheck-pack-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shifted: Vec<String> = std::iter::once(lines[0].to_string())
        .chain(lines[1..].iter().map(|l| {
            let (t, rest) = l.split_once(';').unwrap();
            format!("{:.3e};{rest}", t.parse::<f64>().unwrap() + 2.0)
        }))
        .collect();
    let moved = dir.join("moved.csv");
    std::fs::write(&moved, shifted.join("\n") + "\n").unwrap();
    let cut = dir.join("cut.csv");
    std::fs::write(&cut, lines[..80].join("\n") + "\n").unwrap();
    for (file, jump) in [(&moved, "2.2"), (&cut, "0.2")] {
        let (v, _) = json(&[
            "check",
            file.to_str().unwrap(),
            "--rules",
            "rte-dycov-1c548a69",
            "--i-max",
            "1.5",
            "--dtheta",
            "-8",
            "--jump-time",
            jump,
            "--scr",
            "10",
            "--f-nom",
            "50",
            "--p-pre",
            "0.8",
            "--unit-d",
            "200",
            "--unit-h",
            "10",
            "--unit-xeff",
            "0.06",
            "--format",
            "json",
        ]);
        assert_eq!(v["class"], "inconclusive", "{file:?}: {}", v["reasons"]);
        assert_eq!(result(&v, "envelope"), "inconclusive", "{file:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The @b7576cb0 resource through `check` with the @b7576cb0 pack and the resource's unit: its
/// "Ip PGU" curve lies inside that version's band (the pack's calculator reproduces the
/// version's envelope), and −5° is none of the PCS's steps (±0.3·(Xeff + 1/SCR) rad = ±9.626°
/// at SCR 2 with Xeff 0.06), so the class is `inconclusive`.
#[test]
fn b7576cb0_resource_passes_its_packs_envelope() {
    let args: Vec<&str> = std::iter::once("check")
        .chain(common::DYCOV_B7576CB0.iter().copied())
        .chain(["--format", "json"])
        .collect();
    let (v, _) = json(&args);
    assert_eq!(result(&v, "envelope"), "pass");
    assert_eq!(v["class"], "inconclusive", "{}", v["reasons"]);
    let jump = &v["case_check"]["items"][0];
    assert_eq!(jump["quantity"], "delta_theta_deg");
    assert!(
        jump["required"].as_str().unwrap().contains("-9.626°"),
        "{jump}"
    );
}
