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
    let png_path = dir.join("shot.png");
    headless(
        &bin,
        &dir.join("p2"),
        &[&format!("--screenshot={}", png_path.display())],
        &url,
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).expect("screenshot written"),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = &buf[..info.buffer_size()];
    let first = &px[..3];
    let differing = px
        .chunks(info.color_type.samples())
        .filter(|p| &p[..3] != first)
        .count();
    assert!(
        differing > px.len() / info.color_type.samples() / 50,
        "screenshot is (nearly) blank: {differing} non-background pixels"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
