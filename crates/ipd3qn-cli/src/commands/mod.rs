use std::process::ExitCode;

use crate::args::{Cli, Command};

pub mod bench;
pub mod chart;
pub mod compare;
pub mod experiment;
pub mod generalize;
pub mod merge;
pub mod path_bench;
pub mod plan;
pub mod plot;
pub mod reproduce;
pub mod shortest_path;
pub mod slurm;
pub mod sweep;
pub mod trace;
pub mod train;
pub mod tune;
pub mod usv_bench;

/// Prints each warning about a chart (text ignored after a Moving AI map or scenario list)
/// once per process, however many runs read the chart.
pub fn warn_chart(env: &ipd3qn::env::EnvConfig) {
    for w in env.chart_warnings() {
        experiment::warn_once(&w);
    }
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Trace(args) => trace::run(args),
        Command::ShortestPath(args) => shortest_path::run(args),
        Command::Chart(args) => chart::run(args),
        Command::Train(args) => train::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Bench(args) => bench::run(args),
        Command::PathBench(args) => path_bench::run(args),
        Command::UsvBench(args) => usv_bench::run(args),
        Command::Generalize(args) => generalize::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Slurm(args) => slurm::run(args),
    }
}
