//! `ipd3qn tune`: an equal-budget hyperparameter search (issue #17;
//! [`ipd3qn::experiments::tune`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::experiments::compare::parse_algos;
use ipd3qn::experiments::shard::Invocation;
use ipd3qn::experiments::tune::{self, TuneRequest};
use ipd3qn::tune::Objective;

use crate::flags::ExperimentArgs;
use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The env, config and budget flags of `compare` (--seeds is the search seeds S).
    #[command(flatten)]
    pub common: ExperimentArgs,
    /// `all` (the paper's six), or a comma-separated list such as `dqn,ipd3qn` of the six
    /// and the combinations ipd3qn-n3, ipd3qn-qr, ipd3qn-n3-qr.
    #[arg(long, default_value = "all")]
    pub algos: String,
    /// The points K sampled from the space, the same for every algorithm.
    #[arg(long, default_value_t = 10)]
    pub trials: usize,
    /// The fresh seeds F each algorithm's best point is re-run on (never a search seed).
    #[arg(long, default_value_t = 10)]
    pub final_seeds: u64,
    /// The search space, TOML: `"agent.lr" = { log_uniform = [1e-4, 1e-1] }`, ...
    #[arg(long)]
    pub space: PathBuf,
    /// The seed the points are drawn from.
    #[arg(long, default_value_t = 0)]
    pub space_seed: u64,
    /// What the best point is chosen by: Definition 1's convergence episode on the
    /// `training` episodes (the paper's measure) or on the `greedy` policy's evaluations.
    #[arg(long, default_value = "training", value_parser = |s: &str| s.parse::<Objective>())]
    pub objective: Objective,
}

pub fn run(args: TuneArgs) -> anyhow::Result<ExitCode> {
    let req = TuneRequest {
        experiment: args.common.request()?,
        algos: parse_algos(&args.algos)?,
        trials: args.trials,
        final_seeds: args.final_seeds,
        space: args.space,
        space_seed: args.space_seed,
        objective: args.objective,
        invocation: Some(Invocation::current()),
    };
    if let Some(report) = with_control(|ctl| tune::tune(&req, ctl))? {
        print!("{}", std::fs::read_to_string(report)?);
    }
    Ok(ExitCode::SUCCESS)
}
