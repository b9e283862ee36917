//! Flags shared by several commands.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use ipd3qn::env::{Connectivity, Encoding, EnvConfig, EnvName};

#[derive(Debug, Parser)]
#[command(
    name = "ipd3qn",
    version,
    about = "Deep Q-learning path planning for unmanned surface vehicles (IPD3QN)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Replay actions from a given state and print one JSON object per step.
    Trace(crate::commands::trace::TraceArgs),
    /// The exact shortest path on a chart (BFS for 4-way, A* for 8-way moves).
    ShortestPath(crate::commands::shortest_path::ShortestPathArgs),
    /// A georeferenced text chart from coastline polygons (GeoJSON land, lon/lat).
    Chart(crate::commands::chart::ChartArgs),
    /// Train one agent on one environment and write its results.
    Train(crate::commands::train::TrainArgs),
    /// Compare algorithms over many seeds: tables and learning curves.
    Compare(crate::commands::compare::CompareArgs),
    /// Sweep one parameter of one algorithm over many seeds.
    Sweep(crate::commands::sweep::SweepArgs),
    /// Every experiment of the paper, then REPORT.md.
    Reproduce(crate::commands::reproduce::ReproduceArgs),
    /// Redraw every table and figure of an output directory from its CSV files.
    Plot(crate::commands::plot::PlotArgs),
    /// Plan a USV's path on a chart and compare it with the shortest path.
    Plan(crate::commands::plan::PlanArgs),
    /// End-to-end training throughput on one thread, per preset.
    Bench(crate::commands::bench::BenchArgs),
    /// Path quality over charts, algorithms and seeds.
    PathBench(crate::commands::path_bench::PathBenchArgs),
    /// The vessel planners on held-out start/goal pairs: IPD3QN against LOS guidance (and
    /// the 3-decision search).
    UsvBench(crate::commands::usv_bench::UsvBenchArgs),
    /// A trained maze model on charts it never saw (files and generated), against A*.
    Generalize(crate::commands::generalize::GeneralizeArgs),
    /// Equal-budget tuning: the same sampled points and seeds for every algorithm, the best
    /// of each re-run on fresh seeds, and the paper's claims judged there.
    Tune(crate::commands::tune::TuneArgs),
    /// The tables, figures and REPORT.md of an experiment run in shards (--shard I/N).
    Merge(crate::commands::merge::MergeArgs),
    /// An experiment as a Slurm job array (a task per shard) and its merge: sbatch scripts,
    /// optionally submitted.
    Slurm(crate::commands::slurm::SlurmArgs),
}

/// Which environment, and for the maze which chart.
#[derive(Debug, Clone, Args)]
pub struct EnvArgs {
    /// cartpole-v0, cartpole-v1, cartpole (the paper's), mountaincar-v0, mountaincar (the
    /// paper's), maze, or usv (a vessel with Nomoto steering on the chart).
    #[arg(long, value_parser = parse_env_name)]
    pub env: Option<EnvName>,
    #[command(flatten)]
    pub chart: ChartArgs,
    /// Maze moves: 4 (the paper's) or 8 (diagonals, no corner cutting).
    #[arg(long, value_parser = parse_connectivity)]
    pub connectivity: Option<Connectivity>,
    /// Maze observation: coords, onehot, local or patch.
    #[arg(long, value_parser = parse_encoding)]
    pub encoding: Option<Encoding>,
    /// Step limit (the variant's own when absent).
    #[arg(long)]
    pub max_steps: Option<u32>,
}

/// The maze's chart and its start and goal (shared with `plan`, which has no `--env`).
#[derive(Debug, Clone, Args)]
pub struct ChartArgs {
    /// The chart (maze): a text chart or a Moving AI `.map`; the default 8x8 chart if absent.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// A Moving AI `.scen` file whose problem gives start and goal.
    #[arg(long)]
    pub scen: Option<PathBuf>,
    /// Which problem of --scen, 0-based.
    #[arg(long, default_value_t = 0)]
    pub scen_index: usize,
    /// Start cell ROW,COL (overrides the chart's S).
    #[arg(long, value_parser = parse_cell)]
    pub start: Option<[usize; 2]>,
    /// Goal cell ROW,COL (overrides the chart's G).
    #[arg(long, value_parser = parse_cell)]
    pub goal: Option<[usize; 2]>,
    /// Start as LON,LAT on a georeferenced chart (one made by `ipd3qn chart`).
    #[arg(long, value_parser = parse_lonlat, allow_hyphen_values = true)]
    pub start_lonlat: Option<[f64; 2]>,
    /// Goal as LON,LAT on a georeferenced chart.
    #[arg(long, value_parser = parse_lonlat, allow_hyphen_values = true)]
    pub goal_lonlat: Option<[f64; 2]>,
}

impl EnvArgs {
    /// Applies the flags that were given on top of `config`.
    pub fn apply(&self, config: &mut EnvConfig) {
        if let Some(env) = self.env {
            config.name = env;
        }
        if self.chart.map.is_some() {
            config.map = self.chart.map.clone();
        }
        if self.chart.scen.is_some() {
            config.scen = self.chart.scen.clone();
        }
        if self.chart.scen.is_some() || self.chart.scen_index != 0 {
            config.scen_index = self.chart.scen_index;
        }
        if self.chart.start.is_some() {
            config.start = self.chart.start;
        }
        if self.chart.goal.is_some() {
            config.goal = self.chart.goal;
        }
        if self.chart.start_lonlat.is_some() {
            config.start_lonlat = self.chart.start_lonlat;
        }
        if self.chart.goal_lonlat.is_some() {
            config.goal_lonlat = self.chart.goal_lonlat;
        }
        if let Some(c) = self.connectivity {
            config.connectivity = c;
        }
        if let Some(e) = self.encoding {
            config.encoding = e;
        }
        if self.max_steps.is_some() {
            config.max_steps = self.max_steps;
        }
    }

    /// The env config of the flags alone (for commands without a config file).
    pub fn to_config(&self) -> anyhow::Result<EnvConfig> {
        let env = self.env.ok_or_else(|| anyhow::anyhow!("--env is required\n  help: name one of cartpole-v0, cartpole-v1, cartpole, mountaincar-v0, mountaincar, maze, usv"))?;
        let mut config = EnvConfig::new(env);
        self.apply(&mut config);
        Ok(config)
    }

    /// The flags that were given, as config overrides (`env.map = ...`).
    pub fn overrides(&self) -> Vec<(String, toml::Value)> {
        use toml::Value;
        let mut out = Vec::new();
        let path = |p: &std::path::Path| Value::String(p.display().to_string());
        let cell = |c: [usize; 2]| Value::Array(vec![Value::Integer(c[0] as i64), Value::Integer(c[1] as i64)]);
        if let Some(env) = self.env {
            out.push(("env.name".into(), Value::String(env.to_string())));
        }
        if let Some(m) = &self.chart.map {
            out.push(("env.map".into(), path(m)));
        }
        if let Some(s) = &self.chart.scen {
            out.push(("env.scen".into(), path(s)));
        }
        // Also without --scen, so that an index of no scenario file is refused, not ignored.
        if self.chart.scen.is_some() || self.chart.scen_index != 0 {
            out.push(("env.scen_index".into(), Value::Integer(self.chart.scen_index as i64)));
        }
        if let Some(c) = self.chart.start {
            out.push(("env.start".into(), cell(c)));
        }
        if let Some(c) = self.chart.goal {
            out.push(("env.goal".into(), cell(c)));
        }
        let lonlat = |p: [f64; 2]| Value::Array(vec![Value::Float(p[0]), Value::Float(p[1])]);
        if let Some(p) = self.chart.start_lonlat {
            out.push(("env.start_lonlat".into(), lonlat(p)));
        }
        if let Some(p) = self.chart.goal_lonlat {
            out.push(("env.goal_lonlat".into(), lonlat(p)));
        }
        if let Some(c) = self.connectivity {
            out.push(("env.connectivity".into(), Value::Integer(i64::from(u8::from(c)))));
        }
        if let Some(e) = self.encoding {
            let name = match e {
                Encoding::Coords => "coords",
                Encoding::Onehot => "onehot",
                Encoding::Local => "local",
                Encoding::Patch => "patch",
            };
            out.push(("env.encoding".into(), Value::String(name.into())));
        }
        if let Some(m) = self.max_steps {
            out.push(("env.max_steps".into(), Value::Integer(i64::from(m))));
        }
        out
    }
}

pub fn parse_env_name(s: &str) -> Result<EnvName, String> {
    s.parse()
}

pub fn parse_cell(s: &str) -> Result<[usize; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [r, c] => match (r.parse(), c.parse()) {
            (Ok(r), Ok(c)) => Ok([r, c]),
            _ => Err(format!(
                "{s:?} is not a cell; write ROW,COL with whole numbers, e.g. 0,7"
            )),
        },
        _ => Err(format!("{s:?} is not a cell; write ROW,COL, e.g. 0,7")),
    }
}

pub fn parse_lonlat(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<Option<f64>> = s
        .split(',')
        .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    match parts.as_slice() {
        [Some(lon), Some(lat)] if lat.abs() > 90.0 && lon.abs() <= 90.0 => Err(format!(
            "{s:?}: latitude {lat} is beyond 90 degrees; the order is LON,LAT (longitude first)"
        )),
        [Some(lon), Some(lat)] if lon.abs() <= 180.0 && lat.abs() <= 90.0 => Ok([*lon, *lat]),
        [Some(_), Some(_)] => Err(format!("{s:?} is not a longitude (-180..180) and a latitude (-90..90)")),
        _ => Err(format!(
            "{s:?} is not a position; write LON,LAT in degrees, e.g. 122.1,30.0"
        )),
    }
}

pub fn parse_connectivity(s: &str) -> Result<Connectivity, String> {
    s.parse::<u8>()
        .map_err(|_| format!("{s:?} is not 4 or 8"))
        .and_then(Connectivity::try_from)
}

pub fn parse_encoding(s: &str) -> Result<Encoding, String> {
    s.parse()
}

/// A comma-separated list, each item parsed by `item`; `what` names an item in messages.
pub fn parse_list<T>(s: &str, what: &str, item: impl Fn(&str) -> Option<T>) -> Result<Vec<T>, String> {
    if s.trim().is_empty() {
        return Ok(Vec::new());
    }
    s.split(',')
        .enumerate()
        .map(|(i, v)| item(v.trim()).ok_or_else(|| format!("item {} ({:?}) is not {what}", i + 1, v.trim())))
        .collect()
}
