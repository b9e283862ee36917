//! `ipd3qn path-bench`: path quality over charts, algorithms and seeds
//! ([`ipd3qn::experiments::path_bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::env::Connectivity;
use ipd3qn::experiments::compare::parse_algos;
use ipd3qn::experiments::path_bench::{self, PathBenchRequest};
use ipd3qn::experiments::shard::Shard;

use crate::flags::{parse_connectivity, parse_encoding};
use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct PathBenchArgs {
    /// Chart files, or directories of them (`.txt` and `.map`), comma-separated.
    #[arg(long, default_value = "")]
    pub maps: String,
    /// Also generate this many random charts (seeded, reachable, start top-left, goal
    /// bottom-right).
    #[arg(long, default_value_t = 0)]
    pub random_maps: usize,
    /// The random charts' side, cells.
    #[arg(long, default_value_t = 8)]
    pub random_size: usize,
    /// The random charts' reef fraction.
    #[arg(long, default_value_t = 0.28)]
    pub reef_fraction: f64,
    /// With a Moving AI `.map`: the scenario file giving start and goal.
    #[arg(long)]
    pub scen: Option<PathBuf>,
    /// Which problem of --scen, 0-based.
    #[arg(long, default_value_t = 0)]
    pub scen_index: usize,
    /// Comma-separated presets or combinations (`all`: the paper's six).
    #[arg(long, default_value = "ipd3qn")]
    pub algos: String,
    /// Training seeds (0..N) per chart, pair and algorithm.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Training episodes per run.
    #[arg(long, default_value_t = 1000)]
    pub episodes: usize,
    /// Maze observation: coords, onehot, local or patch; `local` by default (see
    /// docs/book/guide/path-planning.md).
    #[arg(long, value_parser = parse_encoding)]
    pub encoding: Option<ipd3qn::env::Encoding>,
    /// Maze moves: 4 (the paper's) or 8 (diagonals, no corner cutting).
    #[arg(long, value_parser = parse_connectivity)]
    pub connectivity: Option<Connectivity>,
    /// Check the greedy path every this many episodes for "episodes to the first optimal path".
    #[arg(long, default_value_t = 10)]
    pub check_every: usize,
    /// Override a config key: --set agent.lr=0.005 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Plan between this many start/goal pairs per chart instead of its S and G (needed for
    /// charts without them, such as `maps/coast/`): free cells, reachable, at least a quarter
    /// of the chart's diagonal apart, drawn from --pair-seed. Each pair is its own training.
    #[arg(long, default_value_t = 0)]
    pub pairs: usize,
    /// The seed the pairs are drawn from.
    #[arg(long, default_value_t = 0)]
    pub pair_seed: u64,
    /// The output directory: the tables, rows and figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N of the trainings (see `compare --shard`); `ipd3qn merge OUT`
    /// then writes the tables.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

impl PathBenchArgs {
    fn request(&self) -> anyhow::Result<PathBenchRequest> {
        Ok(PathBenchRequest {
            maps: crate::flags::split_list(&self.maps),
            random_maps: self.random_maps,
            random_size: self.random_size,
            reef_fraction: self.reef_fraction,
            scen: self.scen.clone(),
            scen_index: self.scen_index,
            algos: parse_algos(&self.algos)?,
            seeds: self.seeds,
            episodes: self.episodes,
            encoding: self.encoding,
            connectivity: self.connectivity,
            check_every: self.check_every,
            sets: self.sets.clone(),
            jobs: self.jobs,
            pairs: self.pairs,
            pair_seed: self.pair_seed,
            out: self.out.clone(),
            shard: self.shard,
        })
    }
}

pub fn run(args: PathBenchArgs) -> anyhow::Result<ExitCode> {
    let req = args.request()?;
    if let Some(result) = with_control(|ctl| path_bench::path_bench(&req, ctl))? {
        print!("{}", result.markdown);
    }
    Ok(ExitCode::SUCCESS)
}
