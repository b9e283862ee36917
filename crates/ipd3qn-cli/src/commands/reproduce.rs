//! `ipd3qn reproduce`: every experiment of the paper, then REPORT.md
//! ([`ipd3qn::experiments::reproduce`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::experiments::reproduce::{self, ReproduceRequest};
use ipd3qn::experiments::shard::Shard;

use crate::progress::{default_jobs, with_control};

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Seeds per algorithm (and per swept value): 10, or 3 with --quick.
    #[arg(long)]
    pub seeds: Option<u64>,
    /// 3 seeds: the whole reproduction in minutes (the README's main command).
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The output directory: REPORT.md and one directory per experiment.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// A directory of `ipd3qn tune` studies, one per env (`DIR/cartpole`, `DIR/mountaincar`,
    /// `DIR/maze`): REPORT.md gets a section of the claims judged at the tuned settings.
    #[arg(long, value_name = "DIR")]
    pub tuned: Option<PathBuf>,
    /// Run only shard I of N of the experiment's runs (see `compare --shard`); `ipd3qn merge
    /// OUT` then writes the tables and REPORT.md.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

pub fn run(args: ReproduceArgs) -> anyhow::Result<ExitCode> {
    let req = ReproduceRequest {
        seeds: args.seeds.unwrap_or(if args.quick { 3 } else { 10 }),
        quick: args.quick,
        jobs: args.jobs.unwrap_or_else(default_jobs),
        out: args.out,
        tuned: args.tuned,
        shard: args.shard,
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    if let Some(report) = with_control(|ctl| reproduce::reproduce(&req, ctl))? {
        println!("{}", report.display());
    }
    Ok(ExitCode::SUCCESS)
}
