//! `ipd3qn marinenav-bench`: the evaluation protocol of Lin et al. (IROS 2023) on the ported
//! marine navigation env, with the authors' APF and Bug agents and ipd3qn's models
//! ([`ipd3qn::experiments::marinenav_bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::experiments::marinenav_bench::{self, Authors, MarineNavBenchRequest};

#[derive(Debug, Args)]
pub struct MarineNavBenchArgs {
    /// The settings, OBSTACLESxCORES, comma-separated (the authors': 10x8,6x4).
    #[arg(long, value_delimiter = ',', default_value = "10x8,6x4", value_parser = parse_setting)]
    pub settings: Vec<(usize, usize)>,
    /// Episodes per setting.
    #[arg(long, default_value_t = 500)]
    pub episodes: usize,
    /// The env's seed.
    #[arg(long, default_value_t = 15)]
    pub seed: u32,
    /// Run the settings in order on one env per planner, its random stream carrying on (one
    /// run of the authors' script over all settings); by default each setting starts from a
    /// fresh env seeded --seed (one run per setting).
    #[arg(long)]
    pub continue_stream: bool,
    /// ipd3qn models trained with `--env marinenav`, comma-separated, a row each (`a+b+c`:
    /// an ensemble of three).
    #[arg(long, value_delimiter = ',')]
    pub model: Vec<PathBuf>,
    /// Also run the authors' agents (pretrained adaptive IQN, IQN at each CVaR, DQN; APF and
    /// BA in their code) in their code on the same episodes, in this run: a checkout of
    /// RobustFieldAutonomyLab/Distributional_RL_Navigation at e77bbbf (about 45 min a setting
    /// on one core, the settings at once).
    #[arg(long, value_name = "CHECKOUT", conflicts_with = "authors_rows")]
    pub authors: Option<PathBuf>,
    /// The Python that runs the authors' code, with bench/peers/marinenav/requirements-authors.txt.
    #[arg(long, default_value = "python3", requires = "authors")]
    pub python: PathBuf,
    /// The authors' rows from an earlier run of their code on the same episodes (the
    /// authors-OBSTACLESxCORES.json files `--authors` writes), comma-separated.
    #[arg(long, value_delimiter = ',', value_name = "FILE")]
    pub authors_rows: Vec<PathBuf>,
    /// The output directory: MARINENAV-BENCH.md and rows.csv.
    #[arg(long)]
    pub out: PathBuf,
}

fn parse_setting(s: &str) -> Result<(usize, usize), String> {
    let (o, c) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}` is not OBSTACLESxCORES (e.g. 10x8)"))?;
    let num = |v: &str, what: &str| {
        v.trim()
            .parse::<usize>()
            .map_err(|_| format!("`{s}`: the {what} `{v}` is not a whole number (e.g. 10x8)"))
    };
    Ok((num(o, "obstacles")?, num(c, "cores")?))
}

pub fn run(args: MarineNavBenchArgs) -> anyhow::Result<ExitCode> {
    let req = MarineNavBenchRequest {
        settings: args.settings,
        episodes: args.episodes,
        seed: args.seed,
        continue_stream: args.continue_stream,
        out: args.out,
        models: args.model,
        authors: match (args.authors, args.authors_rows.is_empty()) {
            (Some(checkout), _) => Authors::Run {
                checkout,
                python: args.python,
            },
            (None, false) => Authors::Recorded(args.authors_rows),
            (None, true) => Authors::None,
        },
        command: std::env::args().skip(1).collect(),
    };
    print!("{}", marinenav_bench::marinenav_bench(&req)?);
    Ok(ExitCode::SUCCESS)
}
