//! (Binary module.) Writing to standard output the way shell tools do: a reader that closes
//! the pipe early (`gfmcheck … | head -1`) ends the program quietly with exit code 0, as
//! ripgrep does; any other write error is an error. And never writing over an input: an
//! output path that is (or links to) a file the run reads is refused. Text for a terminal
//! (every stderr line, and stdout when it is a terminal) has its control characters escaped,
//! since it echoes file names, channel names and file content.

use anyhow::{bail, Context, Result};
use std::io::{ErrorKind, IsTerminal, Write};
use std::path::Path;

/// Refuses `out` (the `-o`/`--trajectory` target; `-` is standard output) when it is the same
/// file as any of `inputs`: the same path, a symbolic or a hard link to it.
pub fn refuse_input<P: AsRef<Path>>(flag: &str, out: &Path, inputs: &[P]) -> Result<()> {
    if out == Path::new("-") {
        return Ok(());
    }
    if std::fs::metadata(out).is_err() {
        return Ok(()); // a file that does not exist yet is no input
    }
    let shown = |p: &Path| gfmcheck::error::sanitize(&p.display().to_string());
    for input in inputs {
        let input = input.as_ref();
        if same_file(out, input) {
            bail!(
                "{flag} {}: this is the input {} (the same file); writing there would destroy it (fix: give {flag} another path)",
                shown(out),
                shown(input)
            );
        }
    }
    Ok(())
}

/// Whether two paths name one file (device and inode on Unix, so links count).
#[cfg(unix)]
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether two paths name one file (their canonical paths).
#[cfg(not(unix))]
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// `s` with every control character but newline and tab escaped (`\u{1b}`), so that text
/// taken from an input cannot move the cursor, clear the screen or retitle the terminal.
pub fn for_terminal(s: &str) -> String {
    s.chars()
        .flat_map(|c| match c {
            '\n' | '\t' => vec![c],
            c if c.is_control() => c.escape_unicode().collect(),
            c => vec![c],
        })
        .collect()
}

/// Writes one message line (or several) to standard error, escaped for the terminal.
pub fn note(message: &str) {
    eprintln!("{}", for_terminal(message));
}

/// Writes `body` to standard output and flushes it, escaped when standard output is a
/// terminal (a file or pipe gets the bytes as rendered). A closed pipe exits with 0.
pub fn stdout(body: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    let body = if out.is_terminal() {
        std::borrow::Cow::Owned(for_terminal(body))
    } else {
        std::borrow::Cow::Borrowed(body)
    };
    match out.write_all(body.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(e).context("cannot write to standard output"),
    }
}
