//! The HTML report in a real browser: headless Chromium (Debian package `chromium`, installed
//! by `.ci/run`) loads the demo report offline; the rendered DOM must hold both SVG plots with
//! their polylines, and the screenshot must not be blank. Without Chromium the test is skipped
//! locally but fails under CI (`CI` set), so CI cannot pass without running it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file())
}

fn headless(bin: &Path, profile: &Path, extra: &[&str], url: &str) -> std::process::Output {
    Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1200,1800",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs")
}

#[test]
fn html_report_renders_its_plots_in_chromium() {
    let Some(bin) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (.ci/run does)"
        );
        eprintln!("chromium not installed: browser test skipped (run .ci/run or apt-get install chromium)");
        return;
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("gfmcheck-browser-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let html = dir.join("report.html");
    let out = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .current_dir(&root)
        .args([
            "check",
            "fixtures/demo/insufficient_margin.csv",
            "--conditions",
            "fixtures/demo/insufficient_margin.toml",
            "--format",
            "html",
            "-o",
            html.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let url = format!("file://{}", html.display());
    let dom = headless(&bin, &dir.join("p1"), &["--dump-dom"], &url);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert_eq!(
        dom.matches("<svg").count(),
        3,
        "three plots in the rendered DOM (P_poi, |i2|, P_min^ph2 against I_max)"
    );
    assert!(
        dom.matches("<polyline").count() >= 6,
        "measured and bound curves in the time plots, both curves against I_max"
    );
    let (buf, samples) = screenshot(&bin, &dir.join("p2"), &dir.join("shot.png"), &url);
    let px = &buf[..];
    let first = &px[..3];
    let differing = px.chunks(samples).filter(|p| &p[..3] != first).count();
    assert!(
        differing > px.len() / samples / 50,
        "screenshot is (nearly) blank: {differing} non-background pixels"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A headless screenshot of `url` written to `png`, decoded: its pixels and the samples per
/// pixel.
fn screenshot(bin: &Path, profile: &Path, png: &Path, url: &str) -> (Vec<u8>, usize) {
    headless(
        bin,
        profile,
        &[&format!("--screenshot={}", png.display())],
        url,
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png).expect("screenshot written"),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (buf, info.color_type.samples())
}

/// Pixels of exactly `rgb` in an RGB(A) screenshot.
fn count_color(px: &[u8], samples: usize, rgb: [u8; 3]) -> usize {
    px.chunks(samples).filter(|p| p[..3] == rgb).count()
}

#[test]
fn audit_summary_shows_counts_table_and_overlays_in_chromium() {
    let Some(bin) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (.ci/run does)"
        );
        eprintln!("chromium not installed: browser test skipped");
        return;
    };
    let dir = std::env::temp_dir().join(format!("gfmcheck-browser-audit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (campaign, out) = (dir.join("campaign"), dir.join("out"));
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
            .args(args)
            .env("CI", "true")
            .output()
            .unwrap()
    };
    let made = run(&[
        "demo",
        "--campaign",
        "--out",
        campaign.to_str().unwrap(),
        "--tests",
        "8",
        "--condition-sets",
        "2",
        "--plants",
        "2",
    ]);
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let audited = run(&[
        "audit",
        campaign.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&audited.stderr);
    assert!(matches!(audited.status.code(), Some(1 | 3)), "{stderr}");
    assert!(stderr.contains("8 tests: 8 checked"), "{stderr}");
    let bad_shard = run(&[
        "audit",
        campaign.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--shard",
        "0/4",
    ]);
    assert_eq!(bad_shard.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad_shard.stderr).contains("K counts from 1"));

    let url = format!("file://{}", out.join("summary.html").display());
    let dom = headless(&bin, &dir.join("p1"), &["--dump-dom"], &url);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert_eq!(dom.matches("<svg").count(), 2, "one overlay per plant");
    assert!(
        dom.matches("<polyline").count() >= 8,
        "a P_poi line per test"
    );
    let table = &dom[dom.find("<table id=\"tests\"").expect("the tests table")..];
    let body = &table[..table.find("</table>").unwrap()];
    assert_eq!(
        body.matches("<tr>").count(),
        1 + 8,
        "header and one row per test"
    );
    // Every class counted in results.jsonl is a badge at the top of the page.
    let jsonl = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let classes: std::collections::BTreeSet<String> = jsonl
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["class"]
                .as_str()
                .unwrap_or("error")
                .to_string()
        })
        .collect();
    let counts = &dom[dom.find("id=\"counts\"").unwrap()..];
    let counts = &counts[..counts.find("</div>").unwrap()];
    for c in &classes {
        assert!(
            counts.contains(&format!("c-{c}")),
            "{c} missing from the counts"
        );
    }

    let (buf, samples) = screenshot(&bin, &dir.join("p2"), &dir.join("summary.png"), &url);
    let px = &buf[..];
    // The badge colours of the summary's CSS: each class present is painted (a badge is
    // hundreds of pixels; a missing style or an empty page paints none).
    let colours = [
        ("compliant", [46, 125, 50]),
        ("physical_limitation", [21, 101, 192]),
        ("insufficient_margin", [239, 108, 0]),
        ("control_deficiency", [198, 40, 40]),
        ("data_inconsistent", [106, 27, 154]),
        ("inconclusive", [97, 97, 97]),
    ];
    for (class, rgb) in colours.iter().filter(|(c, _)| classes.contains(*c)) {
        let n = count_color(px, samples, *rgb);
        assert!(
            n > 200,
            "{class}: {n} pixels of its badge colour in the screenshot"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
