use std::process::ExitCode;

use crate::args::{Cli, Command};

pub mod shortest_path;
pub mod trace;
pub mod train;

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Trace(args) => trace::run(args),
        Command::ShortestPath(args) => shortest_path::run(args),
        Command::Train(args) => train::run(args),
    }
}
