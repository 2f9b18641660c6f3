//! Every command block of `README.md` and `docs/*.md` runs as written.
//!
//! Convention of the documents: a ```` ```sh ```` fence holds commands; other fences (`toml`,
//! `yaml`, `bash` scheduler scripts, `text`) are files or output, not commands. Each command
//! (a line, with its `\` continuations) runs through `bash -c` with the built `gfmcheck` first
//! on `PATH`, in one fresh folder per document that links `fixtures/` and `rules/` of the
//! checkout, so a document's later commands see what its earlier ones wrote. A trailing
//! `# exit N` states the example's exit code (the verdict codes of docs/verdicts.md); without
//! it the command must exit 0. `cargo run --release -- ARGS` runs the built binary with ARGS;
//! `cargo test` is this very run and `cargo install` is run by `.ci/run`, so neither is rerun.

use std::path::{Path, PathBuf};
use std::process::Command;

/// One command of a document: where it is, the command, its expected exit code.
struct Example {
    place: String,
    command: String,
    exit: i32,
}

/// The commands of the ```` ```sh ```` blocks of `text`.
fn examples(doc: &str, text: &str) -> Vec<Example> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending: Option<(usize, String)> = None;
    for (k, line) in text.lines().enumerate() {
        let fence = line.trim_start().strip_prefix("```");
        match fence {
            Some(lang) if !in_sh => {
                in_sh = lang.trim() == "sh";
                continue;
            }
            Some(_) => {
                in_sh = false;
                continue;
            }
            None if !in_sh => continue,
            None => {}
        }
        let (start, mut command) = pending.take().unwrap_or((k + 1, String::new()));
        let trimmed = line.trim_end();
        if let Some(head) = trimmed.strip_suffix('\\') {
            command.push_str(head);
            command.push(' ');
            pending = Some((start, command));
            continue;
        }
        command.push_str(trimmed);
        if command.trim().is_empty() || command.trim_start().starts_with('#') {
            continue;
        }
        let exit = command
            .rsplit_once("# exit ")
            .and_then(|(_, n)| n.trim().parse().ok())
            .unwrap_or(0);
        out.push(Example {
            place: format!("{doc}:{start}"),
            command,
            exit,
        });
    }
    out
}

/// The documents: README.md and every docs/*.md, in name order.
fn documents(root: &Path) -> Vec<PathBuf> {
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    docs.insert(0, root.join("README.md"));
    docs
}

#[test]
fn every_command_block_of_the_readme_and_docs_runs() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_gfmcheck"));
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let base = std::env::temp_dir().join(format!("gfmcheck-docs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let mut ran = 0;
    let mut failures = Vec::new();
    for doc in documents(&root) {
        let name = doc.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&doc).unwrap();
        let dir = base.join(&name);
        std::fs::create_dir_all(&dir).unwrap();
        for link in ["fixtures", "rules"] {
            std::os::unix::fs::symlink(root.join(link), dir.join(link)).unwrap();
        }
        for ex in examples(&name, &text) {
            let cmd = ex.command.trim();
            if cmd.starts_with("cargo test") || cmd.starts_with("cargo install") {
                continue;
            }
            let cmd = match cmd.strip_prefix("cargo run --release -- ") {
                Some(args) => format!("gfmcheck {args}"),
                None => cmd.to_string(),
            };
            assert!(
                cmd.starts_with("gfmcheck ") || cmd.starts_with("{ "),
                "{}: a command block holds `{cmd}`, which this test does not know how to run",
                ex.place
            );
            let out = Command::new("bash")
                .args(["-c", &format!("set -o pipefail; {cmd}")])
                .current_dir(&dir)
                .env("PATH", &path)
                .env("CI", "true")
                .output()
                .unwrap();
            ran += 1;
            if out.status.code() != Some(ex.exit) {
                failures.push(format!(
                    "{}: `{cmd}` exited {:?}, the document says {}: {}",
                    ex.place,
                    out.status.code(),
                    ex.exit,
                    String::from_utf8_lossy(&out.stderr)
                        .lines()
                        .last()
                        .unwrap_or("")
                ));
            }
        }
    }
    assert!(ran >= 20, "only {ran} commands found");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn blocks_are_split_into_commands_with_their_exit_codes() {
    let text =
        "x\n```sh\ngfmcheck a \\\n  --b   # exit 3\n# note\ngfmcheck c\n```\n```toml\nk = 1\n```\n";
    let ex = examples("d.md", text);
    assert_eq!(ex.len(), 2);
    assert_eq!(ex[0].command, "gfmcheck a    --b   # exit 3");
    assert_eq!((ex[0].exit, ex[0].place.as_str()), (3, "d.md:3"));
    assert_eq!((ex[1].command.as_str(), ex[1].exit), ("gfmcheck c", 0));
}
