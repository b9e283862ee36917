//! `ipd3qn`: the command-line tool. Parses flags, reads and writes files, and maps every
//! error to one exit point: code 2 for bad input, 1 for a run that failed.

use std::process::ExitCode;

use clap::Parser;

mod cli;
mod commands;
mod flags;
mod progress;

fn main() -> ExitCode {
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with code 0; usage errors are code 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match cli::run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(exit_code(&err))
        }
    }
}

/// 130 when a signal stopped an experiment, 1 when a run itself failed (training diverged),
/// 2 for everything the user can fix.
fn exit_code(err: &anyhow::Error) -> u8 {
    let library = || err.chain().filter_map(|e| e.downcast_ref::<ipd3qn::Error>());
    if library().any(|e| e.is_interrupted()) {
        return 130;
    }
    let failed_run = library().any(|e| !e.is_input_error());
    if failed_run { 1 } else { 2 }
}
