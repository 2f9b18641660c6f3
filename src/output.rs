//! (Binary module.) Writing to standard output the way shell tools do: a reader that closes
//! the pipe early (`gfmcheck … | head -1`) ends the program quietly with exit code 0, as
//! ripgrep does; any other write error is an error.

use anyhow::{Context, Result};
use std::io::{ErrorKind, Write};

/// Writes `body` to standard output and flushes it. A closed pipe exits the process with 0.
pub fn stdout(body: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(body.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(e).context("cannot write to standard output"),
    }
}
