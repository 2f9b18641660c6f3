//! Golden reports: the compliant and insufficient-margin demo cases rendered as Markdown and
//! HTML must be byte-identical to `fixtures/golden/` (after replacing the build's git commit,
//! the only input that changes between builds). `GFMCHECK_BLESS=1` rewrites them.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn render(case: &str, format: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_gfmcheck"))
        .current_dir(root())
        .args([
            "check",
            &format!("fixtures/demo/{case}.csv"),
            "--conditions",
            &format!("fixtures/demo/{case}.toml"),
            "--format",
            format,
        ])
        .output()
        .expect("binary runs");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    text.replace(env!("GFMCHECK_GIT_COMMIT"), "<git-commit>")
}

#[test]
fn reports_match_the_golden_files() {
    let bless = std::env::var_os("GFMCHECK_BLESS").is_some();
    for case in ["compliant", "insufficient_margin"] {
        for format in ["md", "html"] {
            let text = render(case, format);
            assert_eq!(
                text,
                render(case, format),
                "{case}.{format} is not deterministic"
            );
            let path = root().join(format!("fixtures/golden/{case}.{format}"));
            if bless {
                std::fs::write(&path, &text).unwrap();
            } else {
                let golden = std::fs::read_to_string(&path).unwrap_or_default();
                assert!(golden == text, "{} differs from the rendering: review, then GFMCHECK_BLESS=1 cargo test --test golden_report", path.display());
            }
        }
    }
}
