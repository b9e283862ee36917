//! `ipd3qn compare`: the six algorithms (or some) over many seeds: the paper's Tables 4-7 and
//! Figures 2 and 4 ([`ipd3qn::experiments::compare`]).

use std::process::ExitCode;

use clap::Args;
use ipd3qn::experiments::compare::{self, CompareRequest, parse_algos};

use crate::flags::ExperimentArgs;
use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub common: ExperimentArgs,
    /// `all` (the paper's six), or a comma-separated list such as `dqn,ipd3qn` of the six
    /// and the combinations ipd3qn-n3, ipd3qn-qr, ipd3qn-n3-qr.
    #[arg(long, default_value = "all")]
    pub algos: String,
}

pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let req = CompareRequest {
        experiment: args.common.request()?,
        algos: parse_algos(&args.algos)?,
    };
    if let Some(comparison) = with_control(|ctl| compare::compare(&req, ctl))? {
        print!("{}", comparison.to_markdown());
        println!("\nwritten to {}", args.common.out.display());
    }
    Ok(ExitCode::SUCCESS)
}
