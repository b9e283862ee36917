//! `ipd3qn usv-bench`: the vessel's planners on held-out start/goal pairs
//! ([`ipd3qn::experiments::usv_bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::Overrides;
use ipd3qn::env::EnvName;
use ipd3qn::experiments::shard::{Invocation, Shard};
use ipd3qn::experiments::usv_bench::{self, StartHeading, UsvBenchRequest, bench_plan};

use crate::flags::{ChartArgs, EnvArgs};
use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct UsvBenchArgs {
    /// The command line USV-BENCH.md names, when it is not this process's own (`merge`
    /// finishes a sharded bench with the command its shards recorded).
    #[arg(skip)]
    pub recorded_command: Option<Vec<String>>,
    #[command(flatten)]
    pub chart: ChartArgs,
    /// A TOML config (see configs/usv.toml, the default); the bench trains with
    /// env.random_start_goal = true whatever it says.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a config key, e.g. --set env.current.speed=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// The learned planner's algorithm.
    #[arg(long, default_value = "ipd3qn", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo: Algo,
    /// Training episodes per seed (the config's when absent).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Training seeds (0..N): one model each, every model plans every test pair.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Test pairs.
    #[arg(long, default_value_t = 100)]
    pub pairs: usize,
    /// Validation pairs for tuning LOS's gains (drawn apart from the test pairs).
    #[arg(long, default_value_t = 20)]
    pub validation_pairs: usize,
    /// The seed the pairs are drawn from (test pairs from it, validation pairs from it + 1).
    #[arg(long, default_value_t = 1000)]
    pub pair_seed: u64,
    /// Skip the 3-decision search planner.
    #[arg(long)]
    pub no_search: bool,
    /// How each pair's vessel is headed at the start: path (along the first leg of the
    /// any-angle path) or goal (straight at the goal, the rule before: a start against a
    /// shore then faces land no planner can turn away from).
    #[arg(long, default_value = "path", value_parser = |s: &str| s.parse::<StartHeading>())]
    pub start_heading: StartHeading,
    /// Plan with these trained models (comma-separated) instead of training: e.g. one model
    /// trained over generated charts, on a chart it never saw. Each is a "seed" of the table.
    #[arg(long, value_delimiter = ',')]
    pub model: Vec<PathBuf>,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The output directory: the tables, rows and figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Train only shard I of N of the seeds (see `compare --shard`); `ipd3qn merge OUT` then
    /// tunes LOS, plans every pair and writes the tables, reusing the trained models.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

pub fn run(args: UsvBenchArgs) -> anyhow::Result<ExitCode> {
    let env_args = EnvArgs {
        env: Some(EnvName::Usv),
        chart: args.chart.clone(),
        connectivity: None,
        encoding: None,
        max_steps: None,
    };
    let source = crate::flags::config_source(&args.config, &env_args)?;
    let mut flags = env_args.overrides();
    if let Some(e) = args.episodes {
        flags.push(("train.episodes".into(), toml::Value::Integer(e as i64)));
    }
    let overrides = Overrides {
        flags,
        algo: Some(args.algo),
        sets: args.sets.clone(),
        ..Default::default()
    };
    let req = UsvBenchRequest {
        base: bench_plan(&source, &overrides, args.config.is_some())?,
        seeds: args.seeds,
        pairs: args.pairs,
        validation_pairs: args.validation_pairs,
        pair_seed: args.pair_seed,
        no_search: args.no_search,
        start_heading: args.start_heading,
        models: args.model,
        jobs: args.jobs,
        out: args.out,
        shard: args.shard,
        invocation: Some(Invocation::current()),
        command: args
            .recorded_command
            .unwrap_or_else(|| std::env::args().skip(1).collect()),
    };
    if let Some(result) = with_control(|ctl| usv_bench::usv_bench(&req, ctl))? {
        print!("{}", result.markdown);
    }
    Ok(ExitCode::SUCCESS)
}
