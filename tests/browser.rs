//! The HTML report in a real browser: headless Chromium (Debian package `chromium`, installed
//! by `.ci/run`) loads the demo report offline; the rendered DOM must hold both SVG plots with
//! their polylines, and the screenshot must not be blank. Without Chromium the test is skipped
//! locally but fails under CI (`CI` set), so CI cannot pass without running it.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The Chromium binary; without one the test is skipped, except under CI (`CI` set), which
/// must have it.
fn chromium() -> Option<PathBuf> {
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file());
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (.ci/run does)"
        );
        eprintln!("chromium not installed: browser test skipped (run .ci/run or apt-get install chromium)");
    }
    found
}

fn headless(bin: &Path, profile: &Path, extra: &[&str], url: &str) -> std::process::Output {
    headless_sized(bin, profile, (1200, 1800), extra, url)
}

fn headless_sized(
    bin: &Path,
    profile: &Path,
    size: (u32, u32),
    extra: &[&str],
    url: &str,
) -> std::process::Output {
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
        ])
        .arg(format!("--window-size={},{}", size.0, size.1))
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs")
}

#[test]
fn html_report_renders_its_plots_in_chromium() {
    let Some(bin) = chromium() else { return };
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
        4,
        "four plots in the rendered DOM (P_poi overview and zoom, |i2|, P_min^ph2 against I_max)"
    );
    assert!(
        dom.matches("<polyline").count() >= 8,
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
    screenshot_sized(bin, profile, (1200, 1800), png, url).0
}

/// [`screenshot`] in a window of `size`; also returns the image width.
fn screenshot_sized(
    bin: &Path,
    profile: &Path,
    size: (u32, u32),
    png: &Path,
    url: &str,
) -> ((Vec<u8>, usize), usize) {
    headless_sized(
        bin,
        profile,
        size,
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
    ((buf, info.color_type.samples()), info.width as usize)
}

/// Pixels of exactly `rgb` in an RGB(A) screenshot.
fn count_color(px: &[u8], samples: usize, rgb: [u8; 3]) -> usize {
    px.chunks(samples).filter(|p| p[..3] == rgb).count()
}

#[test]
fn audit_summary_shows_counts_table_and_overlays_in_chromium() {
    let Some(bin) = chromium() else { return };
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

/// The `<svg>…</svg>` elements of an HTML page, in order.
fn svgs(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(a) = rest.find("<svg") {
        let b = a + rest[a..].find("</svg>").expect("closed svg") + "</svg>".len();
        out.push(&rest[a..b]);
        rest = &rest[b..];
    }
    out
}

/// The data region `data-plot-area="x0 y0 x1 y1"` of a plot.
fn plot_area(svg: &str) -> [usize; 4] {
    let a = svg.find("data-plot-area=\"").expect("data-plot-area") + 16;
    let v: Vec<usize> = svg[a..a + svg[a..].find('"').unwrap()]
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    [v[0], v[1], v[2], v[3]]
}

/// A pixel within `tol` (summed over the channels) of `rgb`.
fn near(p: &[u8], rgb: [u8; 3], tol: i32) -> bool {
    (0..3)
        .map(|k| (p[k] as i32 - rgb[k] as i32).abs())
        .sum::<i32>()
        <= tol
}

const MEASURED: [u8; 3] = [31, 119, 180];

/// What is wrong with a screenshot of one plot drawn at (0, 0): the measured curve must show
/// in at least 90 % of the data region's columns (a blank plot, or a legend or anything else
/// drawn over the data, fails), a grid must be visible in it (grey pixels), and the legend
/// (its measured-curve glyph) must sit right of the data region.
fn plot_problems(px: &[u8], samples: usize, width: usize, area: [usize; 4]) -> Vec<String> {
    let at = |x: usize, y: usize| &px[(y * width + x) * samples..][..3];
    let [x0, y0, x1, y1] = area;
    let mut problems = Vec::new();
    let columns = (x0 + 1..x1).filter(|&x| (y0..y1).any(|y| near(at(x, y), MEASURED, 40)));
    let (shown, total) = (columns.count(), x1 - x0 - 1);
    if shown * 10 < total * 9 {
        problems.push(format!("measured curve in {shown} of {total} data columns"));
    }
    let grey = (x0 + 1..x1)
        .flat_map(|x| (y0 + 1..y1).map(move |y| (x, y)))
        .filter(|&(x, y)| {
            let p = at(x, y);
            p[0] == p[1] && p[1] == p[2] && (150..=245).contains(&p[0])
        })
        .count();
    if grey < total {
        problems.push(format!(
            "no visible grid: {grey} grey pixels in the data region"
        ));
    }
    let legend = (x1 + 10..width.min(x1 + 240))
        .flat_map(|x| (0..y1).map(move |y| (x, y)))
        .any(|(x, y)| near(at(x, y), MEASURED, 40));
    if !legend {
        problems.push("no legend entry for the measured curve right of the data".into());
    }
    problems
}

/// Screenshots `svg` alone at the page's origin (optionally with a white box over part of
/// its data region) and returns the problems [`plot_problems`] finds.
fn screenshot_problems(bin: &Path, dir: &Path, name: &str, svg: &str, cover: bool) -> Vec<String> {
    let area = plot_area(svg);
    let cover = match cover {
        true => format!(
            "<div style=\"position:absolute;left:{}px;top:{}px;width:{}px;height:{}px;background:#fff\"></div>",
            area[2] - (area[2] - area[0]) / 4,
            area[1],
            (area[2] - area[0]) / 4,
            area[3] - area[1]
        ),
        false => String::new(),
    };
    let page = dir.join(format!("{name}.html"));
    std::fs::write(
        &page,
        format!("<!DOCTYPE html><html><body style=\"margin:0\">{svg}{cover}</body></html>"),
    )
    .unwrap();
    let url = format!("file://{}", page.display());
    let png = dir.join(format!("{name}.png"));
    let ((px, samples), width) =
        screenshot_sized(bin, &dir.join(format!("p-{name}")), (1000, 420), &png, &url);
    plot_problems(&px, samples, width, area)
}

fn check_html(root: &Path, args: &[&str], html: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .current_dir(root)
        .arg("check")
        .args(args)
        .args(["--format", "html", "-o", html.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        matches!(out.status.code(), Some(0 | 1 | 3)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(html).unwrap()
}

/// The overview, the zoom and the |i2| plot of the demo report show their data over the
/// whole data region, a grid, and the legend outside; the same check fails on a blank plot
/// and on one with a quarter of its data region covered. An envelope pack's band is drawn.
#[test]
fn plots_show_data_grid_legend_outside_and_envelope_in_chromium() {
    let Some(bin) = chromium() else { return };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("gfmcheck-browser-plots-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let html = check_html(
        &root,
        &[
            "fixtures/demo/insufficient_margin.csv",
            "--conditions",
            "fixtures/demo/insufficient_margin.toml",
        ],
        &dir.join("report.html"),
    );
    let plots = svgs(&html);
    assert_eq!(
        plots.len(),
        4,
        "overview, zoom, |i2|, P_min^ph2 against I_max"
    );
    for (name, svg) in ["overview", "zoom", "current"].iter().zip(&plots) {
        let problems = screenshot_problems(&bin, &dir, name, svg, false);
        assert!(problems.is_empty(), "{name}: {problems:?}");
    }
    let covered = screenshot_problems(&bin, &dir, "covered", plots[0], true);
    assert!(
        covered.iter().any(|p| p.starts_with("measured curve")),
        "a covered data region must fail: {covered:?}"
    );
    let blank = plots[0].replace("<polyline", "<polyline visibility=\"hidden\"");
    let blank = screenshot_problems(&bin, &dir, "blank", &blank, false);
    assert!(blank.len() >= 2, "a blank plot must fail: {blank:?}");

    // The DyCoV resource through its pack: the band is drawn as a filled polygon under the
    // trace, named in the legend.
    let html = check_html(&root, common::DYCOV_B7576CB0, &dir.join("envelope.html"));
    let overview = svgs(&html)[0];
    assert!(
        overview.contains("<polygon"),
        "the band is a filled polygon"
    );
    assert!(
        overview.contains("envelope band"),
        "the band is in the legend"
    );
    assert!(
        !overview.contains("outside the band"),
        "this trace is inside"
    );
    let problems = screenshot_problems(&bin, &dir, "envelope", overview, false);
    assert!(problems.is_empty(), "envelope overview: {problems:?}");

    // The same trace against the band of a unit with D = 400: 80 samples fall outside it,
    // and they are marked (magenta crosses) and counted in the legend.
    let args: Vec<&str> = common::DYCOV_B7576CB0
        .iter()
        .map(|a| if *a == "152" { "400" } else { a })
        .collect();
    let html = check_html(&root, &args, &dir.join("outside.html"));
    let overview = svgs(&html)[0];
    assert!(
        overview.contains("80 samples outside the band"),
        "the legend counts them"
    );
    let page = dir.join("outside-page.html");
    std::fs::write(
        &page,
        format!("<!DOCTYPE html><html><body style=\"margin:0\">{overview}</body></html>"),
    )
    .unwrap();
    let url = format!("file://{}", page.display());
    let ((px, samples), _) = screenshot_sized(
        &bin,
        &dir.join("p-outside"),
        (1000, 420),
        &dir.join("o.png"),
        &url,
    );
    let marked = px
        .chunks(samples)
        .filter(|p| near(p, [227, 0, 140], 60))
        .count();
    assert!(marked > 100, "{marked} pixels of the out-of-band markers");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn validation_page_shows_the_table_and_one_plot_per_model_in_chromium() {
    let Some(bin) = chromium() else { return };
    let dir =
        std::env::temp_dir().join(format!("gfmcheck-browser-validate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("v");
    let run = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .args([
            "validate",
            "--models",
            "droop,hybrid",
            "--i-step",
            "0.2",
            "--bracket",
            "0.05",
        ])
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let url = format!("file://{}", out.join("validation.html").display());
    let dom = headless(&bin, &dir.join("p1"), &["--dump-dom"], &url);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert_eq!(dom.matches("<svg").count(), 2, "one figure per model");
    // Four I_max curves per figure, each a polyline.
    assert!(
        dom.matches("<polyline").count() >= 8,
        "the trajectories are drawn"
    );
    let table = &dom[dom.find("<table id=\"table\"").expect("the table")..];
    let body = &table[..table.find("</table>").unwrap()];
    assert_eq!(
        body.matches("<tr>").count(),
        1 + 1 + 2,
        "header, the bound, two models"
    );
    let (buf, samples) = screenshot(&bin, &dir.join("p2"), &dir.join("validation.png"), &url);
    // The first trajectory colour of the plots (I_max = 1.2 pu) is painted (near it: the
    // lines are anti-aliased).
    let near = buf
        .chunks(samples)
        .filter(|p| p[0] > 170 && p[0] < 225 && p[1] < 80 && p[2] < 80)
        .count();
    assert!(near > 100, "the curves are painted ({near} pixels)");
}
