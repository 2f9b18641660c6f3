//! `gfmcheck` binary: parse flags, run the library, print, map errors to exit codes.

mod cli;
mod commands;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match commands::run(&args.command) {
        Ok((out, code)) => {
            print!("{out}");
            ExitCode::from(code)
        }
        Err(e) => {
            eprintln!("gfmcheck: error: {e:#}");
            let solver = matches!(
                e.downcast_ref::<gfmcheck::Error>(),
                Some(gfmcheck::Error::Solver { .. })
            );
            ExitCode::from(if solver { 3 } else { 2 })
        }
    }
}
