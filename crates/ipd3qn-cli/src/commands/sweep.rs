//! `ipd3qn sweep`: one algorithm, one parameter at several values (the paper's Figure 3).

use std::path::Path;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides};

use super::experiment::{ExperimentArgs, manifest, run_shard, seed_specs, write_tables_and_figures};

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub common: ExperimentArgs,
    #[arg(long, default_value = "ipd3qn", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo: Algo,
    /// The config key and its values: `agent.lr=0.001,0.01,0.1`.
    #[arg(long)]
    pub param: String,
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
    super::warn_chart(&specs[0].plan.env);
    ipd3qn::env::make(&specs[0].plan.env)?;
    manifest.save(out)?;
    Ok(specs)
}

pub fn run(args: SweepArgs) -> anyhow::Result<ExitCode> {
    let (key, values) = parse_param(&args.param)?;
    let c = &args.common;
    let (source, base) = c.resolve()?;
    let specs = sweep_specs(&source, &base, args.algo, &key, &values, c.seeds, &c.out)?;
    if !run_shard("sweep", &specs, &c.out, c.jobs(), c.shard)? {
        return Ok(ExitCode::SUCCESS);
    }
    let comparison = write_tables_and_figures(&c.out, c.smooth)?;
    print!("{}", comparison.to_markdown());
    println!("\nwritten to {}", c.out.display());
    Ok(ExitCode::SUCCESS)
}
