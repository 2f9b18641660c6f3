//! Regression tests of the hostile-input review (issue 9): every reproduction it lists, run
//! through the binary, asserting the exit code and the message. Item 2 (`-o` over an input)
//! and part of item 6 are in `tests/cli.rs`.

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn demo(name: &str) -> String {
    root()
        .join("fixtures/demo")
        .join(name)
        .to_str()
        .unwrap()
        .to_string()
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("binary runs")
}

/// Runs and asserts exit `code` and that stderr contains every one of `needles`.
fn refused(args: &[&str], code: i32, needles: &[&str]) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: expected {n:?} in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfmcheck-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// A FIFO at `path` fed with `bytes` by a thread (the writer blocks until the binary opens it).
fn fifo(path: &Path, bytes: Vec<u8>) -> std::thread::JoinHandle<()> {
    let _ = std::fs::remove_file(path);
    let ok = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(ok.success());
    let p = path.to_path_buf();
    std::thread::spawn(move || {
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(&p) {
            let _ = f.write_all(&bytes);
        }
    })
}

fn inspect_json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Item 1: a trace through a FIFO is read whole (all 5001 samples, not 4889) and its report
/// carries the SHA-256 of the bytes sent, not of the empty file; conditions from a FIFO work.
#[test]
fn item1_piped_trace_is_read_whole_and_hashed_truly() {
    let csv = std::fs::read(demo("insufficient_margin.csv")).unwrap();
    let path = tmp("trace.fifo");
    let w = fifo(&path, csv.clone());
    let v = inspect_json(&["inspect", path.to_str().unwrap(), "--format", "json"]);
    w.join().unwrap();
    assert_eq!(v["samples"], 5001, "{v}");

    let expected = gfmcheck::trace::source::sha256_hex(&csv);
    let cond = tmp("cond.fifo");
    let w1 = fifo(&path, csv);
    let w2 = fifo(
        &cond,
        std::fs::read(demo("insufficient_margin.toml")).unwrap(),
    );
    let o = run(&[
        "check",
        path.to_str().unwrap(),
        "--conditions",
        cond.to_str().unwrap(),
        "--format",
        "json",
    ]);
    w1.join().unwrap();
    w2.join().unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(&expected),
        "hash of the piped bytes in {text}"
    );
    assert!(!text.contains("e3b0c44298fc1c149afbf4c8996fb924"), "{text}");

    // A rule pack from a FIFO is read once and reported by its path, not as a built-in.
    let pack = tmp("pack.fifo");
    let w = fifo(
        &pack,
        std::fs::read(root().join("rules/two-tier.toml")).unwrap(),
    );
    let o = run(&[
        "check",
        &demo("compliant.csv"),
        "--conditions",
        &demo("compliant.toml"),
        "--rules",
        pack.to_str().unwrap(),
        "--format",
        "json",
    ]);
    w.join().unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["traceability"]["pack_source"],
        pack.to_str().unwrap(),
        "{v}"
    );
}

/// Item 3: a window tail that leaves no Phase-2 window is refused, not a `compliant` verdict.
#[test]
fn item3_window_tail_cannot_flip_a_finding() {
    refused(
        &[
            "check",
            &demo("insufficient_margin.csv"),
            "--conditions",
            &demo("insufficient_margin.toml"),
            "--window-tail",
            "0.0599",
        ],
        2,
        &["`--window-tail`", "half the horizon"],
    );
}

/// Item 4: resource caps, each refused at once with the setting named.
#[test]
fn item4_memory_is_bounded() {
    let start = Instant::now();
    refused(
        &["bound", "--i-max", "1.3", "--step", "1e-9"],
        2,
        &["`--step`", "1e-9", "at least 1 µs"],
    );
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "refused before any allocation"
    );
    refused(
        &[
            "bound",
            "--i-max",
            "1.3",
            "--horizon",
            "1000",
            "--grading",
            "1e9",
        ],
        2,
        &["`--horizon`"],
    );
    refused(
        &[
            "bound",
            "--i-max",
            "1.3",
            "--horizon",
            "1",
            "--step",
            "1e-6",
            "--grading",
            "1",
        ],
        2,
        &["`--step`", "100,000 OCP intervals"],
    );
    let cond = tmp("fine.toml");
    std::fs::write(
        &cond,
        std::fs::read_to_string(demo("insufficient_margin.toml")).unwrap()
            + "\n[bound]\nstep_s = 1e-9\n",
    )
    .unwrap();
    refused(
        &[
            "check",
            &demo("insufficient_margin.csv"),
            "--conditions",
            cond.to_str().unwrap(),
        ],
        2,
        &["1e-9", "at least 1 µs"],
    );
    let list = (1..=100).map(|k| format!("-{k}")).collect::<Vec<_>>();
    let list = list.join(",");
    refused(
        &[
            "sweep",
            &format!("--dtheta-list={list}"),
            "--scr-list",
            "1:100:1",
            "--xr-list",
            "1:100:1",
        ],
        2,
        &["`sweep_cases`", "split the sweep"],
    );
    for args in [
        vec!["inspect", "--input-format", "csv", "/dev/zero"],
        vec!["check", &demo("compliant.csv"), "--conditions", "/dev/zero"],
        vec!["rules", "validate", "/dev/zero"],
    ] {
        refused(&args, 2, &["/dev/zero", "is a device"]);
    }
    let link = tmp("zero-link");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    refused(&["inspect", link.to_str().unwrap()], 2, &["is a device"]);
    refused(&["inspect", "/tmp"], 2, &["is a directory"]);
    refused(
        &[
            "envelope", "--d", "0.5", "--h", "5", "--xeff", "0.3", "--scr", "3", "--dtheta", "-25",
            "--p0", "1", "--dt", "1e-7", "--format", "json",
        ],
        2,
        &["`--dt`", "1000000 samples"],
    );
    let long = tmp("long-line.csv");
    let mut body = b"time,".to_vec();
    body.resize(17 << 20, b'x');
    body.extend_from_slice(b"\n0,1\n");
    std::fs::write(&long, body).unwrap();
    refused(
        &["inspect", long.to_str().unwrap()],
        2,
        &["line 1", "longer than 16 MiB"],
    );
}

/// Item 5: a search grid that would take unbounded time is refused.
#[test]
fn item5_time_is_bounded() {
    refused(
        &["mono", "--mono-grid", "1e-9"],
        2,
        &["`--mono-grid`", "1e-9"],
    );
}

/// Item 6: values accepted that should be refused.
#[test]
fn item6_out_of_range_values_are_refused() {
    let check = |extra: &[&str], needles: &[&str]| {
        let mut a = vec![
            "check".to_string(),
            demo("insufficient_margin.csv"),
            "--conditions".into(),
            demo("insufficient_margin.toml"),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        refused(&a, 2, needles);
    };
    check(&["--dtheta", "0"], &["`--dtheta`", "0° < |Δθ| < 180°"]);
    check(&["--jump-time=NaN"], &["`--jump-time`"]);
    refused(
        &["sweep", "--dtheta-list", "400"],
        2,
        &["`--dtheta-list`", "400"],
    );
    // A negative current magnitude is a data error, not "momentary cessation".
    let csv = std::fs::read_to_string(demo("insufficient_margin.csv")).unwrap();
    let mut lines = csv.lines();
    let mut neg = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let (head, i2) = l.rsplit_once(',').unwrap();
        neg.push_str(&format!("{head},-{i2}\n"));
    }
    let path = tmp("negative-i2.csv");
    std::fs::write(&path, neg).unwrap();
    refused(
        &[
            "check",
            path.to_str().unwrap(),
            "--conditions",
            &demo("insufficient_margin.toml"),
        ],
        2,
        &["record 1", "never negative"],
    );
}

/// Item 7: control characters from an input are shown escaped on stderr.
#[test]
fn item7_terminal_escapes_are_escaped() {
    let pack = tmp("escape.toml");
    std::fs::write(&pack, "schema = \"\\u001b[2J\"\n").unwrap();
    let err = refused(
        &["rules", "validate", pack.to_str().unwrap()],
        2,
        &["\\u{1b}[2J"],
    );
    assert!(!err.contains('\u{1b}'), "raw ESC reached stderr: {err:?}");
    let name = tmp("bell\u{7}name.csv");
    std::fs::write(&name, "not a trace").unwrap();
    let err = refused(&["inspect", name.to_str().unwrap()], 2, &["\\u{7}"]);
    assert!(!err.contains('\u{7}'), "{err:?}");
}

/// Item 8: the messages name the right setting, in the user's unit, readably.
#[test]
fn item8_messages_name_the_setting_the_user_typed() {
    refused(&["mono", "--mono-tol", "0"], 2, &["`--mono-tol` = 0"]);
    refused(
        &["mono", "--i-max-hi", "1.0"],
        2,
        &["`--i-max-hi` = 1", "I_th"],
    );
    let base = [
        "check".to_string(),
        demo("insufficient_margin.csv"),
        "--conditions".into(),
        demo("insufficient_margin.toml"),
    ];
    let check = |extra: &[&str], code: i32, needles: &[&str]| {
        let mut a: Vec<&str> = base.iter().map(String::as_str).collect();
        a.extend_from_slice(extra);
        refused(&a, code, needles)
    };
    check(
        &["--i-max-hi", "1.25"],
        2,
        &["`--i-max-hi` = 1.25", "declared I_max = 1.3"],
    );
    check(&["--jump-time", "100"], 1, &["outside the trace"]);
    check(
        &["--jump-time", "-0.05"],
        1,
        &["-0.05 s is outside the trace"],
    );
    check(
        &["--p-base-mw=-100"],
        2,
        &["`--p-base-mw` = -100", "> 0 MW"],
    );
    let err = refused(
        &["bound", "--i-max", "1.3", "--step", "1e308"],
        2,
        &["1e308"],
    );
    assert!(!err.contains("0000000000"), "{err}");
    refused(
        &[
            "envelope",
            "--d",
            "0.5",
            "--h",
            "5",
            "--xeff",
            "0.3",
            "--scr",
            "3",
            "--p0",
            "1",
            "--dt",
            "1e-3",
            "--dtheta=-720",
        ],
        2,
        &["`--dtheta` = -720", "±180°"],
    );
    // A .cff byte count that is not a size is named as such.
    let cff =
        std::fs::read(root().join("fixtures/external/dparrini-python-comtrade/sample_float32.cff"))
            .unwrap();
    for (count, why) in [
        ("100000000000000000000", "larger than any file"),
        ("-5", "is negative"),
    ] {
        let bad = tmp(&format!("count{count}.cff"));
        // The binary section is not UTF-8: splice the header bytes.
        let pos = cff
            .windows(17)
            .position(|w| w == b"DAT FLOAT32: 4214")
            .unwrap();
        let mut b = cff[..pos].to_vec();
        b.extend_from_slice(format!("DAT FLOAT32: {count}").as_bytes());
        b.extend_from_slice(&cff[pos + 17..]);
        std::fs::write(&bad, b).unwrap();
        refused(&["inspect", bad.to_str().unwrap()], 2, &["line 23", why]);
    }
    // A data row with NUL bytes is an error, never a second header row.
    let csv = std::fs::read_to_string(demo("compliant.csv")).unwrap();
    let (header, rest) = csv.split_once('\n').unwrap();
    let (_, rest) = rest.split_once('\n').unwrap();
    let nul = tmp("nul.csv");
    std::fs::write(&nul, format!("{header}\n0e0,\0\0,1\n{rest}")).unwrap();
    refused(
        &["inspect", nul.to_str().unwrap()],
        2,
        &["line 2", "control characters"],
    );
    // `inspect --format csv` is CSV: one row per channel.
    let o = run(&["inspect", "--format", "csv", &demo("compliant.csv")]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    let mut rows = out.lines();
    assert_eq!(
        rows.next(),
        Some("file,format,samples,t_start_s,t_end_s,channel,unit")
    );
    assert_eq!(rows.count(), 2, "{out}");
}

/// Declarations that cannot describe a test are refused with exit 2 naming the setting: a
/// limiter that engages above its own limit (it read as `compliant`: no limiting phase), and
/// a nominal frequency no grid has (it gave a control deficiency).
#[test]
fn contradictory_or_absurd_declarations_are_refused() {
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/demo/compliant");
    let (csv, toml) = (format!("{demo}.csv"), format!("{demo}.toml"));
    let base = ["check", csv.as_str(), "--conditions", toml.as_str()];
    let with = |extra: &[&'static str]| {
        base.iter()
            .copied()
            .chain(extra.iter().copied())
            .collect::<Vec<_>>()
    };
    refused(
        &with(&["--i-th", "2.0"]),
        2,
        &[
            "`--i-th` = 2",
            "must not exceed the declared I_max = 1.5 pu",
        ],
    );
    refused(
        &with(&["--f-nom", "1e9"]),
        2,
        &["`--f-nom`", "from 1 to 1000 Hz"],
    );
    refused(&with(&["--f-nom", "0.5"]), 2, &["`--f-nom`"]);
}
