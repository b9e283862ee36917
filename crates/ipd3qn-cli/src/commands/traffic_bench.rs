//! `ipd3qn traffic-bench`: the vessel's planners among other ships: the 22 Imazu problems and
//! random encounters on the coast charts ([`ipd3qn::experiments::traffic_bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::config::{Overrides, Plan};
use ipd3qn::experiments::shard::{Invocation, Shard};
use ipd3qn::experiments::traffic_bench::{self, TrafficBenchRequest};

use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct TrafficBenchArgs {
    /// The command line TRAFFIC-BENCH.md names, when it is not this process's own (`merge`).
    #[arg(skip)]
    pub recorded_command: Option<Vec<String>>,
    /// A vessel config: vessel, decisions, sensors, current and [env.traffic]'s own keys
    /// (default: the first --model's training plan, else configs/usv-traffic.toml, embedded).
    /// Each case sets its chart, start, goal and traffic source.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a config key, e.g. --set 'env.shield={horizon_s = 120.0}' (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Trained models (comma-separated), each a learned planner of the tables.
    #[arg(long, value_delimiter = ',')]
    pub model: Vec<PathBuf>,
    /// Random encounters per coast chart.
    #[arg(long, default_value_t = 10)]
    pub encounters: usize,
    /// The coast charts of the random encounters (repeatable; default the four shipped in
    /// maps/coast/).
    #[arg(long = "chart")]
    pub charts: Vec<PathBuf>,
    /// The seed of the pairs, and of each case's current and ships.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write an animated encounter.gif of each Imazu case (40 frames; about 1 MB and a
    /// second or two of drawing each).
    #[arg(long)]
    pub gif: bool,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The output directory: the tables, rows and figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N of the cases; `ipd3qn merge OUT` writes the tables once every
    /// shard is done.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

pub fn run(args: TrafficBenchArgs) -> anyhow::Result<ExitCode> {
    let source = traffic_bench::config_source(args.config.as_deref(), &args.model)?;
    let overrides = Overrides {
        sets: args.sets.clone(),
        ..Default::default()
    };
    let req = TrafficBenchRequest {
        base: Plan::resolve(&source, &overrides)?,
        models: args.model,
        encounters: args.encounters,
        charts: if args.charts.is_empty() {
            traffic_bench::default_charts()
        } else {
            args.charts
        },
        seed: args.seed,
        gif: args.gif,
        jobs: args.jobs,
        out: args.out,
        shard: args.shard,
        invocation: Some(Invocation::current()),
        command: args
            .recorded_command
            .unwrap_or_else(|| std::env::args().skip(1).collect()),
    };
    if let Some(result) = with_control(|ctl| traffic_bench::traffic_bench(&req, ctl))? {
        print!("{}", result.markdown);
    }
    Ok(ExitCode::SUCCESS)
}
