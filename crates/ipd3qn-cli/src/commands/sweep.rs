//! `ipd3qn sweep`: one algorithm, one parameter at several values (the paper's Figure 3).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides};

use super::experiment::{default_jobs, manifest, run_specs, seed_specs, write_tables_and_figures};
use super::train::config_source;
use crate::args::EnvArgs;

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub env: EnvArgs,
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long, default_value = "ipd3qn", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo: Algo,
    /// The config key and its values: `agent.lr=0.001,0.01,0.1`.
    #[arg(long)]
    pub param: String,
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub episodes: Option<usize>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long, default_value_t = 10)]
    pub smooth: usize,
    #[arg(long)]
    pub out: PathBuf,
}

/// `key=v1,v2,...` into the key and its values.
pub fn parse_param(s: &str) -> anyhow::Result<(String, Vec<String>)> {
    let help = "write --param KEY=V1,V2,..., e.g. --param agent.lr=0.001,0.01";
    let (key, values) = s
        .split_once('=')
        .ok_or_else(|| anyhow::anyhow!("--param {s:?} is not KEY=V1,V2,...\n  help: {help}"))?;
    let values: Vec<String> = values
        .split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect();
    if values.is_empty() {
        anyhow::bail!("--param {s:?} has no values\n  help: {help}");
    }
    Ok((key.trim().to_string(), values))
}

/// The runs of a sweep into `out`, and its manifest (saved).
pub fn sweep_specs(
    source: &ConfigSource,
    base: &Overrides,
    algo: Algo,
    key: &str,
    values: &[String],
    seeds: u64,
    out: &Path,
) -> anyhow::Result<Vec<ipd3qn::experiment::RunSpec>> {
    let seeds: Vec<u64> = (0..seeds).collect();
    let short = key.rsplit('.').next().unwrap_or(key);
    let mut specs = Vec::new();
    let mut groups = Vec::new();
    for value in values {
        let group = format!("{short}={value}");
        let mut overrides = Overrides {
            algo: Some(algo),
            ..base.clone()
        };
        overrides.sets.push(format!("{key}={value}"));
        specs.extend(seed_specs(source, &overrides, &group, &seeds, out)?);
        groups.push((group, format!("{short} = {value}")));
    }
    let manifest = manifest("sweep", &groups, &specs, &seeds, Some(key.to_string()))?;
    ipd3qn::env::make(&specs[0].plan.env)?;
    manifest.save(out)?;
    Ok(specs)
}

pub fn run(args: SweepArgs) -> anyhow::Result<ExitCode> {
    let source = config_source(&args.config, &args.env)?;
    let (key, values) = parse_param(&args.param)?;
    let mut flags = args.env.overrides();
    if let Some(e) = args.episodes {
        flags.push(("train.episodes".into(), toml::Value::Integer(e as i64)));
    }
    let base = Overrides {
        flags,
        algo: None,
        sets: args.sets.clone(),
    };
    let jobs = args.jobs.unwrap_or_else(default_jobs);
    let specs = sweep_specs(&source, &base, args.algo, &key, &values, args.seeds, &args.out)?;
    run_specs("sweep", &specs, jobs)?;
    let comparison = write_tables_and_figures(&args.out, args.smooth)?;
    print!("{}", comparison.to_markdown());
    println!("\nwritten to {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}
