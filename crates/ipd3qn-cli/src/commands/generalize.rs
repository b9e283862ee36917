//! `ipd3qn generalize`: a trained maze model on charts it never saw, against A*
//! ([`ipd3qn::experiments::generalize`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use ipd3qn::experiments::generalize::{self, GeneralizeRequest, parse_style};
use ipd3qn::experiments::shard::{Invocation, RunList, Shard};
use ipd3qn::planning::generator::ChartStyle;

use crate::progress::with_control;

#[derive(Debug, Args)]
pub struct GeneralizeArgs {
    /// The trained model (`model.safetensors`); its plan gives the encoding, patch, guidance,
    /// moves and rewards.
    #[arg(long)]
    pub model: PathBuf,
    /// Chart files or directories of them (`.txt`, `.map`), comma-separated.
    #[arg(long, default_value = "")]
    pub maps: String,
    /// Start/goal pairs per chart file (free, reachable, at least a quarter of the diagonal
    /// apart); 0 uses each chart's own S and G.
    #[arg(long, default_value_t = 20)]
    pub pairs: usize,
    /// Also this many generated charts (one start/goal pair each).
    #[arg(long, default_value_t = 0)]
    pub random_maps: usize,
    /// Their side, cells.
    #[arg(long, default_value_t = 16)]
    pub random_size: usize,
    /// Their reef fraction.
    #[arg(long, default_value_t = 0.25)]
    pub reef_fraction: f64,
    /// Their style: scattered or islands.
    #[arg(long, default_value = "scattered", value_parser = parse_style)]
    pub style: ChartStyle,
    /// The seed of the pairs and of the generated charts (held out: training draws from the
    /// run's own seeds).
    #[arg(long, default_value_t = 1_000_000)]
    pub pair_seed: u64,
    /// The output directory: the tables, rows and figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Plan only shard I of N of the pairs (those whose index, over all charts in order, is
    /// I mod N), into `shards/`; `ipd3qn merge OUT` then writes the tables.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

impl GeneralizeArgs {
    fn request(&self) -> GeneralizeRequest {
        GeneralizeRequest {
            model: self.model.clone(),
            maps: crate::flags::split_list(&self.maps),
            pairs: self.pairs,
            random_maps: self.random_maps,
            random_size: self.random_size,
            reef_fraction: self.reef_fraction,
            style: self.style,
            pair_seed: self.pair_seed,
            out: self.out.clone(),
            shard: self.shard,
            invocation: Some(Invocation::current()),
        }
    }
}

pub fn run(args: GeneralizeArgs) -> anyhow::Result<ExitCode> {
    if let Some(result) = with_control(|ctl| generalize::generalize(&args.request(), ctl))? {
        print!("{}", result.markdown);
    }
    Ok(ExitCode::SUCCESS)
}

/// `merge` of a sharded generalize, with the command its shards recorded.
pub fn merge(args: &GeneralizeArgs, list: &RunList, root: &Path) -> anyhow::Result<()> {
    print!("{}", generalize::merge(&args.request(), list, root)?.markdown);
    Ok(())
}
