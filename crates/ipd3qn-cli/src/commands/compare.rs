//! `ipd3qn compare`: the six algorithms (or some) over many seeds: the paper's Tables 4-7 and
//! Figures 2 and 4.

use std::path::Path;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::Overrides;

use super::experiment::{ExperimentArgs, manifest, run_shard, seed_specs, write_tables_and_figures};

/// The order of the paper's tables and claims.
pub const PAPER_ORDER: [Algo; 6] = [
    Algo::Dqn,
    Algo::D3qn,
    Algo::Pd2qn,
    Algo::Pdqn,
    Algo::Pd3qn,
    Algo::Ipd3qn,
];

#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub common: ExperimentArgs,
    /// `all`, or a comma-separated list such as `dqn,ipd3qn`.
    #[arg(long, default_value = "all")]
    pub algos: String,
}

pub fn parse_algos(s: &str) -> anyhow::Result<Vec<Algo>> {
    if s == "all" {
        return Ok(PAPER_ORDER.to_vec());
    }
    let mut algos: Vec<Algo> = s
        .split(',')
        .map(|a| {
            a.trim()
                .parse::<Algo>()
                .map_err(|e| anyhow::anyhow!("--algos: {e}\n  help: e.g. --algos dqn,ipd3qn or --algos all"))
        })
        .collect::<anyhow::Result<_>>()?;
    algos.sort_by_key(|a| PAPER_ORDER.iter().position(|p| p == a));
    algos.dedup();
    Ok(algos)
}

/// The runs of a comparison into `out`, and its manifest (saved).
pub fn compare_specs(
    source: &ipd3qn::config::ConfigSource,
    base: &Overrides,
    algos: &[Algo],
    seeds: u64,
    out: &Path,
) -> anyhow::Result<Vec<ipd3qn::experiment::RunSpec>> {
    let seeds: Vec<u64> = (0..seeds).collect();
    let mut specs = Vec::new();
    for &algo in algos {
        let overrides = Overrides {
            algo: Some(algo),
            ..base.clone()
        };
        specs.extend(seed_specs(source, &overrides, algo.as_str(), &seeds, out)?);
    }
    // A --set that changed one of an algorithm's switches makes a combination the paper's name
    // no longer describes: the label says which switches (the plan already says "custom").
    let groups: Vec<(String, String)> = algos
        .iter()
        .map(|&a| {
            let changed: Vec<&str> = specs
                .iter()
                .find(|s| s.group == a.as_str())
                .map(|s| {
                    a.differing_switches(&s.plan.agent)
                        .into_iter()
                        .map(|(k, _)| k)
                        .collect()
                })
                .unwrap_or_default();
            let label = if changed.is_empty() {
                a.label().to_string()
            } else {
                format!("{} ({} changed)", a.label(), changed.join(", "))
            };
            (a.as_str().to_string(), label)
        })
        .collect();
    let manifest = manifest("compare", &groups, &specs, &seeds, None)?;
    // Check the chart before any run starts.
    super::warn_chart(&specs[0].plan.env);
    ipd3qn::env::make(&specs[0].plan.env)?;
    manifest.save(out)?;
    Ok(specs)
}

pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let algos = parse_algos(&args.algos)?;
    let c = &args.common;
    let (source, base) = c.resolve()?;
    let specs = compare_specs(&source, &base, &algos, c.seeds, &c.out)?;
    if !run_shard("compare", &specs, &c.out, c.jobs(), c.shard)? {
        return Ok(ExitCode::SUCCESS);
    }
    let comparison = write_tables_and_figures(&c.out, c.smooth)?;
    print!("{}", comparison.to_markdown());
    println!("\nwritten to {}", c.out.display());
    Ok(ExitCode::SUCCESS)
}
