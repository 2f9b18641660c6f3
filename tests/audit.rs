//! `gfmcheck audit` end to end through the library: a synthetic campaign mixing formats
//! (CSV, PSCAD, COMTRADE, MCAP) and classes plus one broken file; shard/merge equality with a
//! single run; a rerun that solves nothing and keeps every row; a case sheet and a manifest
//! giving the same rows as the folders; paths that leave the root refused.

use gfmcheck::audit::{self, AuditOptions, Campaign};
use gfmcheck::report::ReportFormat;
use gfmcheck::synth::campaign::{write, CampaignSize};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfmcheck-audit-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(out: &Path) -> AuditOptions {
    AuditOptions {
        out_dir: out.to_path_buf(),
        formats: vec![ReportFormat::Json],
        rules: None,
        shard: None,
        force: false,
        mono: Default::default(),
    }
}

/// A campaign of 8 tests over 2 condition sets in 2 plants, and one test folder whose trace
/// is garbage.
fn campaign(root: &Path) -> Campaign {
    write(
        root,
        CampaignSize {
            tests: 8,
            condition_sets: 2,
            plants: 2,
        },
    )
    .unwrap();
    let broken = root.join("plant-a/zz-broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("trace.csv"), "time_s,P\n0,abc\n").unwrap();
    std::fs::copy(
        root.join("plant-a/t0000-dth10-p1-scr3-near-optimum/conditions.toml"),
        broken.join("conditions.toml"),
    )
    .unwrap();
    Campaign::load(root, None).unwrap()
}

fn sorted_lines(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    let mut v: Vec<String> = text.lines().map(str::to_string).collect();
    v.sort();
    v
}

#[test]
fn campaign_shards_merge_and_resume() {
    let root = tmp("camp");
    let c = campaign(&root);
    assert_eq!(c.tests.len(), 9);
    let formats: Vec<String> = c
        .tests
        .iter()
        .filter_map(|t| {
            t.trace
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
        })
        .collect();
    for f in ["csv", "inf", "cfg", "mcap"] {
        assert!(formats.iter().any(|x| x == f), "{f} missing: {formats:?}");
    }
    let single = tmp("single");
    let out = audit::run(&c, &opts(&single), &|_| {}).unwrap();
    assert_eq!(out.rows.len(), 9);
    // The broken test is a row with its error; every other test has a class.
    let broken: Vec<_> = out.rows.iter().filter(|r| r.class().is_none()).collect();
    assert_eq!(broken.len(), 1);
    assert_eq!(broken[0].id(), "plant-a/zz-broken");
    let msg = broken[0].audit()["error"]["message"].as_str().unwrap();
    assert!(msg.contains("trace.csv"), "{msg}");
    assert_eq!(
        out.exit_code, 2,
        "an unusable input makes the campaign exit 2"
    );
    let classes: std::collections::BTreeSet<&str> =
        out.rows.iter().filter_map(|r| r.class()).collect();
    assert!(classes.len() >= 3, "{classes:?}");
    // Every checked row carries the check's own keys and its report.
    let ok = out.rows.iter().find(|r| r.class().is_some()).unwrap();
    for k in [
        "test_id",
        "class",
        "reasons",
        "i_mono_pu",
        "traceability",
        "audit",
    ] {
        assert!(ok.0.contains_key(k), "{k}");
    }
    assert!(single
        .join(ok.audit()["reports"]["json"].as_str().unwrap())
        .is_file());

    // Four shards, merged: the rows and the summary of the single run, byte for byte.
    let shard_dirs: Vec<PathBuf> = (1..=4).map(|k| tmp(&format!("shard{k}"))).collect();
    let mut seen = 0;
    for (k, d) in shard_dirs.iter().enumerate() {
        let o = AuditOptions {
            shard: Some((k + 1, 4)),
            ..opts(d)
        };
        seen += audit::run(&c, &o, &|_| {}).unwrap().rows.len();
    }
    assert_eq!(seen, 9, "the shards partition the campaign");
    let merged = tmp("merged");
    let m = audit::merge(&shard_dirs, &merged).unwrap();
    assert_eq!(m.exit_code, out.exit_code);
    assert_eq!(sorted_lines(&merged), sorted_lines(&single));
    for f in ["summary.md", "summary.html", "results.csv"] {
        assert_eq!(
            std::fs::read(merged.join(f)).unwrap(),
            std::fs::read(single.join(f)).unwrap(),
            "{f}"
        );
    }

    // A rerun keeps every row and solves nothing; a changed trace is checked again.
    let again = audit::run(&c, &opts(&single), &|_| {}).unwrap();
    assert_eq!((again.stats.unchanged, again.stats.cache.solved), (9, 0));
    assert_eq!(
        again.stats.cache.disk_hits + again.stats.cache.memory_hits,
        0
    );
    assert_eq!(sorted_lines(&single), {
        let mut v: Vec<String> = again.rows.iter().map(|r| r.to_line()).collect();
        v.sort();
        v
    });
    let t = &c
        .tests
        .iter()
        .find(|t| t.id.ends_with("near-optimum"))
        .unwrap()
        .trace;
    let mut bytes = std::fs::read(t).unwrap();
    bytes.extend_from_slice(b"\n");
    std::fs::write(t, bytes).unwrap();
    let third = audit::run(&c, &opts(&single), &|_| {}).unwrap();
    assert_eq!((third.stats.checked, third.stats.unchanged), (1, 8));
    // Its OCPs come from the disk cache of the first run.
    assert_eq!(third.stats.cache.solved, 0);
    // Other I_mono search settings change results: every test is checked again, and shards
    // run with different settings are not merged.
    let coarse = AuditOptions {
        mono: gfmcheck::mono::MonoSettings {
            grid_step_pu: 0.2,
            ..Default::default()
        },
        ..opts(&single)
    };
    let fourth = audit::run(&c, &coarse, &|_| {}).unwrap();
    assert_eq!((fourth.stats.checked, fourth.stats.unchanged), (9, 0));
    let mixed = [single.clone(), shard_dirs[0].clone()];
    let e = audit::merge(&mixed, &tmp("mixed")).unwrap_err().to_string();
    assert!(e.contains("other I_mono settings"), "{e}");
    let e = audit::merge(&shard_dirs, &shard_dirs[1])
        .unwrap_err()
        .to_string();
    assert!(e.contains("one of the shard folders"), "{e}");
    for d in shard_dirs.iter().chain([&root, &single, &merged]) {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn case_sheet_and_manifest_describe_the_same_tests() {
    let root = tmp("sheet");
    write(
        &root,
        CampaignSize {
            tests: 2,
            condition_sets: 2,
            plants: 1,
        },
    )
    .unwrap();
    let dirs = Campaign::load(&root, None).unwrap();
    // The outputs may go into a subfolder of the campaign (skipped), never into its root.
    let e = Campaign::load(&root, Some(&root)).unwrap_err().to_string();
    assert!(e.contains("output folder is the campaign folder"), "{e}");
    std::fs::create_dir_all(root.join("audit-out/tests/x")).unwrap();
    let with_out = Campaign::load(&root, Some(&root.join("audit-out"))).unwrap();
    assert_eq!(with_out.tests.len(), dirs.tests.len());
    // Nor into a plant or test folder (existing or not): its tests would silently be left
    // out, and a rerun would read the outputs as tests.
    let t = &dirs.tests[0];
    let test_dir = t.trace.parent().unwrap();
    let plant_dir = test_dir.parent().unwrap();
    for (out, why) in [
        (plant_dir.to_path_buf(), "is a plant folder"),
        (test_dir.to_path_buf(), "inside a plant or test folder"),
        (plant_dir.join("new-out"), "inside a plant or test folder"),
    ] {
        let e = Campaign::load(&root, Some(&out)).unwrap_err().to_string();
        assert!(e.contains(why), "{out:?}: {e}");
    }
    let rel = t.trace.strip_prefix(&root).unwrap().display().to_string();
    std::fs::write(
        root.join("sheet.csv"),
        format!("id,plant,trace,conditions,scr\nx/one,x,{rel},plant-a/conditions.toml,3.0\n"),
    )
    .unwrap();
    let sheet = Campaign::load(&root.join("sheet.csv"), None).unwrap();
    assert_eq!(sheet.tests[0].id, "x/one");
    assert!(sheet.tests[0].inline[0].contains("scr = 3.0"));
    let manifest = "schema = \"gfmcheck.campaign/1\"\nrules = \"two-tier\"\n[plants.x]\nconditions = \"plant-a/conditions.toml\"\n[[tests]]\nplant = \"x\"\ntrace = \"plant-a/*/trace.*\"\nconditions = { network = { scr = 3.0 } }\n";
    std::fs::write(root.join("m.toml"), manifest).unwrap();
    let m = Campaign::load(&root.join("m.toml"), None).unwrap();
    assert!(m.tests.len() >= 2, "the glob matches every trace");
    // A path that leaves the root is refused, naming the manifest and the key.
    std::fs::write(
        root.join("bad.toml"),
        "[[tests]]\ntrace = \"../elsewhere.csv\"\n",
    )
    .unwrap();
    let e = Campaign::load(&root.join("bad.toml"), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.toml") && e.contains("leaves the campaign root"),
        "{e}"
    );
    // An unknown case-sheet column is an error naming it.
    std::fs::write(root.join("bad.csv"), format!("trace,scrr\n{rel},3\n")).unwrap();
    let e = Campaign::load(&root.join("bad.csv"), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("scrr"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// Two runs writing one output folder would interleave their rows and reports: the second is
/// refused while the first holds the folder, and may run once it is done.
#[test]
fn one_run_at_a_time_writes_an_output_folder() {
    let d = tmp("lock");
    std::fs::create_dir_all(&d).unwrap();
    let first = gfmcheck::audit::results::lock(&d).unwrap();
    let e = gfmcheck::audit::results::lock(&d)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("another gfmcheck audit is writing"), "{e}");
    drop(first);
    assert!(gfmcheck::audit::results::lock(&d).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}
