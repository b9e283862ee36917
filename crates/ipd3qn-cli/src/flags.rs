//! The flag groups and value parsers several commands share. No command is imported here:
//! each command owns its own flags and takes these groups in.

use std::path::PathBuf;

use clap::Args;
use ipd3qn::config::{ConfigSource, Overrides};
use ipd3qn::env::{Connectivity, Encoding, EnvName, EnvSpec, MazeEnv};
use ipd3qn::experiments::compare::ExperimentRequest;
use ipd3qn::experiments::shard::Shard;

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

/// Sets the chart flags that were given on a struct with the chart keys (the maze's or
/// the vessel's).
macro_rules! set_chart {
    ($chart:expr, $e:expr) => {{
        let (chart, e) = ($chart, &mut *$e);
        if chart.map.is_some() {
            e.map = chart.map.clone();
        }
        if chart.scen.is_some() {
            e.scen = chart.scen.clone();
        }
        if chart.scen.is_some() || chart.scen_index != 0 {
            e.scen_index = chart.scen_index;
        }
        if chart.start.is_some() {
            e.start = chart.start;
        }
        if chart.goal.is_some() {
            e.goal = chart.goal;
        }
        if chart.start_lonlat.is_some() {
            e.start_lonlat = chart.start_lonlat;
        }
        if chart.goal_lonlat.is_some() {
            e.goal_lonlat = chart.goal_lonlat;
        }
    }};
}

impl EnvArgs {
    /// Applies the flags that were given on top of a maze's struct.
    pub fn apply_to_maze(&self, maze: &mut MazeEnv) {
        set_chart!(&self.chart, maze);
        if let Some(c) = self.connectivity {
            maze.connectivity = c;
        }
        if let Some(e) = self.encoding {
            maze.encoding = e;
        }
        if self.max_steps.is_some() {
            maze.max_steps = self.max_steps;
        }
    }

    /// The env config of the flags alone (for commands without a config file); a flag the
    /// env does not read is refused, naming the env that reads it.
    pub fn to_config(&self) -> anyhow::Result<EnvSpec> {
        let env = self.env.ok_or_else(|| {
            let names: Vec<&str> = EnvName::ALL.iter().map(|n| n.as_str()).collect();
            anyhow::anyhow!("--env is required\n  help: name one of {}", names.join(", "))
        })?;
        let mut config = EnvSpec::new(env);
        let chart_flags = self.chart.map.is_some()
            || self.chart.scen.is_some()
            || self.chart.scen_index != 0
            || self.chart.start.is_some()
            || self.chart.goal.is_some()
            || self.chart.start_lonlat.is_some()
            || self.chart.goal_lonlat.is_some();
        let unread = |flag: &str, reader: &str| {
            anyhow::anyhow!(
                "{flag} sets a key the {env} env does not read: it would be ignored\n  help: remove {flag}; it is for the {reader} (--env {reader})"
            )
        };
        match &mut config {
            EnvSpec::Maze(m) => self.apply_to_maze(m),
            EnvSpec::Usv(u) => {
                if self.connectivity.is_some() {
                    return Err(unread("--connectivity", "maze"));
                }
                if self.encoding.is_some() {
                    return Err(unread("--encoding", "maze"));
                }
                set_chart!(&self.chart, u);
                u.max_steps = self.max_steps.or(u.max_steps);
            }
            _ => {
                if chart_flags {
                    return Err(unread("a chart flag (--map, --scen, --start, --goal)", "maze"));
                }
                if self.connectivity.is_some() || self.encoding.is_some() {
                    return Err(unread("--connectivity or --encoding", "maze"));
                }
                *config.max_steps_key() = self.max_steps.or(config.max_steps_written());
            }
        }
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

/// The flags compare and sweep share.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub env: EnvArgs,
    /// A TOML config (see configs/); the embedded default of --env when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Training seeds per run (0..N); `tune`: the search seeds S each sampled point is trained
    /// on.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Training episodes per run (the config's `train.episodes` when absent).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Override a config key: --set agent.lr=0.005 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Episodes of the trailing mean that smooths the learning curves.
    #[arg(long, default_value_t = 10)]
    pub smooth: usize,
    /// The output directory: every run's directory, the tables and figures (an existing one
    /// is resumed: finished runs are kept).
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N: the runs whose index in the experiment's run order is I mod N,
    /// into the same --out; no tables (`ipd3qn merge OUT` makes them once all shards are done).
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

impl ExperimentArgs {
    /// The config source and the overrides of these flags (no preset yet).
    pub fn resolve(&self) -> anyhow::Result<(ConfigSource, Overrides)> {
        let source = config_source(&self.config, &self.env)?;
        let mut flags = self.env.overrides();
        if let Some(e) = self.episodes {
            flags.push(("train.episodes".into(), toml::Value::Integer(e as i64)));
        }
        Ok((
            source,
            Overrides {
                flags,
                algo: None,
                sets: self.sets.clone(),
                ..Default::default()
            },
        ))
    }

    /// The library's request for these flags.
    pub fn request(&self) -> anyhow::Result<ExperimentRequest> {
        let (source, overrides) = self.resolve()?;
        Ok(ExperimentRequest {
            source,
            overrides,
            seeds: self.seeds,
            out: self.out.clone(),
            jobs: self.jobs.unwrap_or_else(crate::progress::default_jobs),
            shard: self.shard,
            smooth: self.smooth,
        })
    }
}

/// The config text a command starts from: --config, or the embedded default of --env.
pub fn config_source(config: &Option<PathBuf>, env: &EnvArgs) -> anyhow::Result<ConfigSource> {
    Ok(ConfigSource::load(config.as_deref(), env.env)?)
}

/// A comma-separated list of paths (`--maps a.txt,dir`).
pub fn split_list(list: &str) -> Vec<PathBuf> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(PathBuf::from)
        .collect()
}
