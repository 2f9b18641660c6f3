//! `gfmcheck` binary: parse flags, run the library, print, map errors to exit codes. Library
//! errors name library fields (`v_max_pu`); here they are shown with the flag that sets them.

mod audit_cmd;
mod cli;
mod commands;
mod output;
mod sim_cmd;
mod table;

use clap::{CommandFactory, Parser};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match commands::run(&args.command) {
        Ok((out, code)) => match output::stdout(&out) {
            Ok(()) => ExitCode::from(code),
            Err(e) => fail(&e),
        },
        Err(e) => fail(&e),
    }
}

fn fail(e: &anyhow::Error) -> ExitCode {
    // An input file's message quotes the file's own keys; only its fix is shown with flags.
    let input = e
        .downcast_ref::<gfmcheck::InputError>()
        .or(match e.downcast_ref() {
            Some(gfmcheck::Error::Input(i)) => Some(i),
            _ => None,
        });
    let text = match input {
        Some(i) => gfmcheck::InputError {
            fix: with_flags(&i.fix),
            ..i.clone()
        }
        .to_string(),
        None => with_flags(&format!("{e:#}")),
    };
    output::note(&format!("gfmcheck: error: {text}"));
    let solver = matches!(
        e.downcast_ref::<gfmcheck::Error>(),
        Some(gfmcheck::Error::Solver { .. })
    );
    ExitCode::from(if solver { 3 } else { 2 })
}

/// Replaces each backquoted library field name that a flag sets (`` `v_max_pu` ``) with that
/// flag (`` `--v-max` ``). The flags' arg ids are the library field names (see `cli`).
fn with_flags(message: &str) -> String {
    let mut pairs: Vec<(String, String)> = Vec::new();
    let mut stack = vec![cli::Cli::command()];
    while let Some(cmd) = stack.pop() {
        for a in cmd.get_arguments() {
            if let Some(long) = a.get_long() {
                pairs.push((a.get_id().to_string(), long.to_string()));
            }
        }
        stack.extend(cmd.get_subcommands().cloned());
    }
    pairs.push(("dtheta_rad".into(), "dtheta".into()));
    pairs.push(("dtheta_deg".into(), "dtheta".into()));
    pairs.iter().fold(message.to_string(), |m, (id, long)| {
        m.replace(&format!("`{id}`"), &format!("`--{long}`"))
    })
}
