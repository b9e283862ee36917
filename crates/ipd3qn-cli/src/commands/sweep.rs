//! `ipd3qn sweep`: one algorithm, one parameter at several values (the paper's Figure 3;
//! [`ipd3qn::experiments::compare::sweep`]).

use std::process::ExitCode;

use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::experiments::compare::{self, SweepRequest, parse_param};

use crate::flags::ExperimentArgs;
use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub common: ExperimentArgs,
    /// The algorithm whose parameter is swept (a preset or a named combination).
    #[arg(long, default_value = "ipd3qn", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo: Algo,
    /// The config key and its values: `agent.lr=0.001,0.01,0.1`.
    #[arg(long)]
    pub param: String,
}

pub fn run(args: SweepArgs) -> anyhow::Result<ExitCode> {
    let (key, values) = parse_param(&args.param)?;
    let req = SweepRequest {
        experiment: args.common.request()?,
        algo: args.algo,
        key,
        values,
    };
    if let Some(comparison) = with_control(|ctl| compare::sweep(&req, ctl))? {
        print!("{}", comparison.to_markdown());
        println!("\nwritten to {}", args.common.out.display());
    }
    Ok(ExitCode::SUCCESS)
}
