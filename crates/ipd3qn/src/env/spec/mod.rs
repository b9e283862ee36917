//! The flat `[env]` the code works with ([`EnvConfig`]: every env's keys as options), its
//! checks, and the envs built from it. It is parsed and written through the typed
//! [`super::EnvSpec`] (`convert`), which denies any key its env does not read.

mod convert;
mod usv;

use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::maze::{Connectivity, Encoding, Maze, MazeRewards, MazeView};
pub use super::typed::DEFAULT_CELL_M;
use super::typed::{EnvName, list_keys};
use super::usv::current::CurrentConfig;
use super::usv::vessel::{Vessel, VesselConfig};
use super::usv::{Guidance, SensorConfig, UsvRewards};
use super::{CartPole, Env, MountainCar, RewardScheme, TimeLimit};
use crate::error::{Error, Result};
use crate::map::{Cell, GridMap, parse_scenarios};

/// The default chart (12 reefs, shortest path 14), embedded so that the main job runs from
/// a bare checkout.
pub const DEFAULT_MAP: &str = include_str!("../../../../../maps/default-8x8.txt");

/// `env.current.file` read and interpolated onto `map`'s cells, with its warnings.
fn current_file_on(
    current: &crate::env::usv::current::CurrentConfig,
    map: &GridMap,
    cell_m: f64,
) -> Result<(crate::env::usv::current_file::CurrentGrid, Vec<String>)> {
    let path = current.file.as_ref().expect("a file");
    let file = crate::env::usv::current_file::CurrentFile::load(
        path,
        current.time.unwrap_or(0),
        current.u_variable.as_deref(),
        current.v_variable.as_deref(),
    )?;
    file.onto(map, cell_m)
}

/// The `[env]` section of a config: which env, and for the maze which chart and how it is
/// seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvConfig {
    pub name: EnvName,
    /// The chart file (maze only); the embedded default 8x8 chart when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<PathBuf>,
    /// A Moving AI `.scen` file giving start and goal (maze with a `.map` chart).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scen: Option<PathBuf>,
    /// Which problem of `scen`, 0-based.
    #[serde(default)]
    pub scen_index: usize,
    /// `[row, column]`, overriding the chart's `S`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<[usize; 2]>,
    /// `[row, column]`, overriding the chart's `G`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<[usize; 2]>,
    /// `[lon, lat]` of the start on a georeferenced chart: its cell overrides `start`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_lonlat: Option<[f64; 2]>,
    /// `[lon, lat]` of the goal on a georeferenced chart: its cell overrides `goal`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_lonlat: Option<[f64; 2]>,
    #[serde(default)]
    pub encoding: Encoding,
    #[serde(default)]
    pub connectivity: Connectivity,
    /// The step limit; the variant's own when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u32>,
    /// Gymnasium's reset options `[low, high]` (CartPole and MountainCar); the env's own
    /// bounds when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset_bounds: Option<[f64; 2]>,
    #[serde(default)]
    pub rewards: MazeRewards,
    /// The side of the `patch` encoding's window (odd; default 7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patch_size: Option<usize>,
    /// An episodic-memory channel in the patch: the cells visited this episode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patch_memory: Option<bool>,
    /// A new chart, start and goal every episode (the maze; issue #14).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chart_generator: Option<crate::planning::generator::ChartGenerator>,
    // The vessel's keys (`usv` only; absent for the other envs, so their plans read as
    // before). `Plan::resolve` fills them in for `usv`, so a run's plan.toml says every value.
    /// Metres per cell: [`DEFAULT_CELL_M`], or a georeferenced chart's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vessel: Option<VesselConfig>,
    /// The rudder commands, degrees (default [-20, -10, 0, 10, 20]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rudder_commands_deg: Option<Vec<f64>>,
    /// How long each command is held, s (default: the time to cross one cell, cell_m / U).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current: Option<CurrentConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance: Option<Guidance>,
    /// Reached within this distance of the goal's centre, m (default `goal_radius_cells`
    /// cells, else one cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_radius_m: Option<f64>,
    /// The goal radius in cells, for a config that works on charts of any cell size (not
    /// beside `goal_radius_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_radius_cells: Option<f64>,
    /// A random start (free, reachable, random heading) and goal every episode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_start_goal: Option<bool>,
    /// With random starts and goals, at least this far apart in a straight line, m
    /// (default a quarter of the chart's diagonal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_distance_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub usv_rewards: Option<UsvRewards>,
    /// What the observation says of the current: "true" (default), "drift" or "none".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_observation: Option<crate::env::usv::CurrentObservation>,
    /// Other ships (`[env.traffic]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traffic: Option<crate::env::usv::traffic::TrafficConfig>,
    /// A safety shield on the planners' commands (`{ horizon_s = ... }`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<crate::env::usv::ShieldConfig>,
}

/// A value out of range: its dotted key (`env.decision_s`), what is wrong, how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyFailure {
    pub key: String,
    pub what: String,
    pub help: String,
}

/// The vessel's values [`EnvConfig::check_vessel`] found good, in the units the env uses.
#[derive(Debug, Clone)]
pub struct VesselChecked {
    pub vessel: Vessel,
    pub decision_s: f64,
    pub sensors: SensorConfig,
    pub goal_radius_m: f64,
}

impl EnvConfig {
    pub fn new(name: EnvName) -> Self {
        EnvConfig {
            name,
            map: None,
            scen: None,
            scen_index: 0,
            start: None,
            goal: None,
            start_lonlat: None,
            goal_lonlat: None,
            patch_size: None,
            patch_memory: None,
            chart_generator: None,
            encoding: Encoding::default(),
            connectivity: Connectivity::default(),
            max_steps: None,
            reset_bounds: None,
            rewards: MazeRewards::default(),
            cell_m: None,
            vessel: None,
            rudder_commands_deg: None,
            decision_s: None,
            current: None,
            sensors: None,
            guidance: None,
            goal_radius_m: None,
            goal_radius_cells: None,
            random_start_goal: None,
            min_distance_m: None,
            usv_rewards: None,
            current_observation: None,
            shield: None,
            traffic: None,
        }
    }

    /// The `[env]` keys whose values differ from a bare config of this env (`EnvConfig::new`).
    pub fn keys_set(&self) -> Vec<String> {
        let table = |c: &EnvConfig| match toml::Value::try_from(c) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        let (this, bare) = (table(self), table(&EnvConfig::new(self.name)));
        this.into_iter()
            .filter(|(k, v)| bare.get(k) != Some(v))
            .map(|(k, _)| k)
            .collect()
    }

    /// Refuses a config that sets a key its env does not read, or two keys of which the env
    /// would read only one: each would be ignored without a word.
    pub fn check_keys(&self) -> Result<()> {
        let read = self.name.keys();
        let foreign: Vec<String> = self
            .keys_set()
            .into_iter()
            .filter(|k| !read.contains(&k.as_str()))
            .map(|k| format!("env.{k}"))
            .collect();
        if !foreign.is_empty() {
            return Err(Error::invalid(
                format!("{} set, but the {} env does not read it", foreign.join(", "), self.name),
                format!("remove it; the {} env reads {}", self.name, list_keys(self.name)),
            ));
        }
        if let Some((_, message, help)) = self.ignored_beside() {
            return Err(Error::invalid(message, help));
        }
        Ok(())
    }

    /// A pair of set keys of which the env reads only one: the key it would ignore, the
    /// message and its help.
    pub fn ignored_beside(&self) -> Option<(&'static str, String, String)> {
        // The keys of `pairs` that are set.
        let set = |pairs: &[(&'static str, bool)]| -> Vec<&'static str> {
            pairs.iter().filter_map(|&(k, is_set)| is_set.then_some(k)).collect()
        };
        if matches!(self.name, EnvName::Maze | EnvName::Usv) && self.scen_index != 0 && self.scen.is_none() {
            return Some((
                "env.scen_index",
                format!(
                    "env.scen_index = {} set without env.scen, the scenario file it indexes",
                    self.scen_index
                ),
                "give the .scen file (--scen FILE), or remove scen_index".into(),
            ));
        }
        if self.name != EnvName::Usv {
            return None;
        }
        let ignored = set(&[
            ("env.random_start_goal", self.random_start_goal.is_some()),
            ("env.min_distance_m", self.min_distance_m.is_some()),
        ]);
        if self.chart_generator.is_some() && !ignored.is_empty() {
            return Some((
                ignored[0],
                format!(
                    "{} set beside [env.chart_generator], which draws every episode's chart, start and goal itself",
                    ignored.join(" and ")
                ),
                "remove it (the generator keeps start and goal apart by its own rule), or remove [env.chart_generator]"
                    .into(),
            ));
        }
        let fixed = set(&[
            ("env.start", self.start.is_some()),
            ("env.goal", self.goal.is_some()),
            ("env.start_lonlat", self.start_lonlat.is_some()),
            ("env.goal_lonlat", self.goal_lonlat.is_some()),
            ("env.scen", self.scen.is_some()),
        ]);
        if self.random_start_goal == Some(true) && !fixed.is_empty() {
            return Some((
                fixed[0],
                format!(
                    "{} set beside env.random_start_goal = true, which draws a new start and goal every episode",
                    fixed.join(" and ")
                ),
                "remove it, or set env.random_start_goal = false to start from it".into(),
            ));
        }
        None
    }

    pub fn max_steps(&self) -> u32 {
        self.max_steps.unwrap_or_else(|| self.name.default_max_steps())
    }

    /// The lowest and highest score an episode can have (what Definition 1 reads: steps for
    /// CartPole and MountainCar, the return for the maze), so that a criterion that cannot
    /// fail or cannot be met is caught before any training.
    pub fn score_range(&self) -> (f64, f64) {
        let limit = f64::from(self.max_steps().max(1));
        match self.name {
            EnvName::Maze => {
                // An episode of k moves (1 <= k <= limit) pays `step` for each of its first
                // k - 1 moves and then `goal` or `obstacle`, or `step` if cut by the limit.
                let r = self.rewards;
                let ends = [r.goal, r.obstacle, r.step];
                let mut low = f64::INFINITY;
                let mut high = f64::NEG_INFINITY;
                for k in [1.0, limit] {
                    for end in ends {
                        let total = (k - 1.0) * r.step + end;
                        low = low.min(total);
                        high = high.max(total);
                    }
                }
                (low, high)
            }
            EnvName::Usv => {
                // The return: -100 or +100 at the end, the time penalty, and progress, which
                // over an episode is at most the start's distance and at least minus the
                // distance sailed. Bounded loosely by the chart's size, which is enough for
                // the check that a criterion can be met and can fail.
                let r = self.usv_rewards.unwrap_or_default();
                let span = limit * 4.0 * r.progress.abs();
                let low = r.collision.min(r.goal).min(0.0) + limit * r.step.min(0.0) - span;
                let high = r.goal.max(r.collision).max(0.0) + limit * r.step.max(0.0) + span;
                (low, high)
            }
            _ => (1.0, limit),
        }
    }

    /// What reading the chart and its `.scen` file ignored (text after a Moving AI map or
    /// scenario list), for the command to print once; empty when they cannot be read (their
    /// error comes from [`load_map`](Self::load_map)).
    pub fn chart_warnings(&self) -> Vec<String> {
        if !matches!(self.name, EnvName::Maze | EnvName::Usv) {
            return Vec::new();
        }
        let mut out = match &self.map {
            Some(path) => GridMap::load(path).map(|m| m.warnings).unwrap_or_default(),
            None => Vec::new(),
        };
        if self.name == EnvName::Usv
            && let Some(current) = &self.current
            && current.file.is_some()
            && let Some(path) = &self.map
            && let Ok(map) = GridMap::load(path)
        {
            let mut filled = self.clone();
            filled.fill_usv_defaults();
            if let Ok((_, warnings)) = current_file_on(current, &map, filled.cell_m.expect("filled")) {
                out.extend(warnings);
            }
        }
        if let Some(scen) = &self.scen
            && let Ok(text) = std::fs::read_to_string(scen)
            && let Ok((_, warnings)) = crate::map::parse_scenarios_with_warnings(&text, &scen.display().to_string())
        {
            out.extend(warnings);
        }
        out
    }

    /// Loads the chart and resolves start and goal: flags first, then the `.scen` problem,
    /// then the chart's own `S` and `G`.
    pub fn load_map(&self) -> Result<(Arc<GridMap>, Cell, Cell)> {
        let (map, start, goal) = self.load_map_parts()?;
        let how = "give --start ROW,COL and --goal ROW,COL (or --start-lonlat LON,LAT and --goal-lonlat on a georeferenced chart), or a --scen file; this chart has no S or G";
        let start = start.ok_or_else(|| Error::invalid(format!("{}: no start is given", map.source), how))?;
        let goal = goal.ok_or_else(|| Error::invalid(format!("{}: no goal is given", map.source), how))?;
        Ok((Arc::new(map), start, goal))
    }

    /// The chart and whatever start and goal the flags, the `.scen` problem or the chart give.
    fn load_map_parts(&self) -> Result<(GridMap, Option<Cell>, Option<Cell>)> {
        let map = match &self.map {
            Some(path) => GridMap::load(path)?,
            None => GridMap::parse(DEFAULT_MAP, "maps/default-8x8.txt (embedded)")?,
        };
        let mut start = map.start;
        let mut goal = map.goal;
        if let Some(scen) = &self.scen {
            let text =
                std::fs::read_to_string(scen).map_err(|e| Error::io(scen, "cannot read the scenario file", e))?;
            let problems = parse_scenarios(&text, &scen.display().to_string())?;
            let p = problems.get(self.scen_index).ok_or_else(|| {
                Error::invalid(
                    format!(
                        "{}: scen_index {} but the file has {} problems",
                        scen.display(),
                        self.scen_index,
                        problems.len()
                    ),
                    format!("give an index from 0 to {}", problems.len() - 1),
                )
            })?;
            if (p.height, p.width) != (map.height(), map.width()) {
                return Err(Error::invalid(
                    format!(
                        "{}:{}: the problem is for a {}x{} map but {} is {}x{}",
                        scen.display(),
                        p.line,
                        p.width,
                        p.height,
                        map.source,
                        map.width(),
                        map.height()
                    ),
                    "give the scenario file that belongs to this map",
                ));
            }
            start = Some(p.start);
            goal = Some(p.goal);
        }
        if let Some([r, c]) = self.start {
            start = Some((r, c));
        }
        if let Some([r, c]) = self.goal {
            goal = Some((r, c));
        }
        if let Some([lon, lat]) = self.start_lonlat {
            start = Some(map.cell_at_lonlat(lon, lat, "start")?);
        }
        if let Some([lon, lat]) = self.goal_lonlat {
            goal = Some(map.cell_at_lonlat(lon, lat, "goal")?);
        }
        Ok((map, start, goal))
    }

    /// A maze config that sees the chart as `trained` did: its encoding, moves, rewards,
    /// patch, memory and guidance (for planning with a saved model on another chart).
    pub fn maze_as_trained(trained: &EnvConfig) -> EnvConfig {
        let mut config = EnvConfig::new(EnvName::Maze);
        config.encoding = trained.encoding;
        config.connectivity = trained.connectivity;
        config.rewards = trained.rewards;
        config.patch_size = trained.patch_size;
        config.patch_memory = trained.patch_memory;
        config.guidance = trained.guidance;
        config
    }

    /// With a chart generator: checks that no chart is given beside it and draws the first
    /// chart from seed 0 (each reset then draws a new one from the episode's generator).
    fn first_generated_chart(
        &self,
        g: &crate::planning::generator::ChartGenerator,
    ) -> Result<crate::planning::generator::GeneratedChart> {
        if self.map.is_some() || self.scen.is_some() || self.start.is_some() || self.goal.is_some() {
            return Err(Error::invalid(
                "env.chart_generator draws each episode's chart, start and goal, but env.map, scen, start or goal is given too",
                "remove env.map (and start, goal, scen), or remove [env.chart_generator]",
            ));
        }
        g.validate("env.chart_generator")?;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        Ok(g.generate(&mut rng))
    }

    /// The maze's observation extras, checked against the encoding.
    pub fn maze_view(&self) -> Result<MazeView> {
        let guidance = match self.guidance {
            None | Some(Guidance::None) => false,
            Some(Guidance::Geodesic) => true,
            Some(g @ (Guidance::GeodesicCourse | Guidance::GeodesicLookahead)) => {
                return Err(Error::invalid(
                    format!(
                        "env.guidance = {:?} is the vessel's (for its course over ground, or its slow turns); the maze has neither",
                        toml::Value::try_from(g)
                            .map(|v| v.to_string())
                            .unwrap_or_default()
                            .trim_matches('"')
                    ),
                    "use env.guidance = \"geodesic\" on the maze",
                ));
            }
        };
        if self.encoding != Encoding::Patch && (self.patch_size.is_some() || self.patch_memory.is_some()) {
            return Err(Error::invalid(
                format!(
                    "env.patch_size and env.patch_memory are for encoding = \"patch\", but the encoding is \"{}\"",
                    crate::text::serde_name(&self.encoding)
                ),
                "set env.encoding = \"patch\", or remove them",
            ));
        }
        Ok(MazeView {
            patch_size: self.patch_size.unwrap_or(MazeView::default().patch_size),
            memory: self.patch_memory.unwrap_or(false),
            guidance,
        })
    }

    /// The maze this config describes, inside its time limit. With a chart generator, the
    /// first chart is a draw from seed 0 (each reset draws a new one from the episode's
    /// generator) and `map`, `start` and `goal` must not be given.
    pub fn make_maze(&self) -> Result<TimeLimit<Maze>> {
        self.check_keys()?;
        let view = self.maze_view()?;
        let maze = match &self.chart_generator {
            Some(g) => {
                let first = self.first_generated_chart(g)?;
                Maze::new(
                    Arc::new(first.map),
                    first.start,
                    first.goal,
                    self.connectivity,
                    self.encoding,
                    self.rewards,
                )?
                .with_view(view)?
                .with_generator(g.clone())?
            }
            None => {
                let (map, start, goal) = self.load_map()?;
                Maze::new(map, start, goal, self.connectivity, self.encoding, self.rewards)?.with_view(view)?
            }
        };
        Ok(TimeLimit::new(maze, self.max_steps()))
    }
}

/// Builds the env a config names, wrapped in its [`TimeLimit`].
pub fn make(config: &EnvConfig) -> Result<Box<dyn Env>> {
    let limit = config.max_steps();
    if config.reset_bounds.is_some() {
        // Its own message for the envs without reset bounds, before the general key check.
        config.name.reset_bounds_with(None, None)?;
    }
    config.check_keys()?;
    if limit == 0 {
        return Err(Error::invalid("env.max_steps is 0", "give a step limit of at least 1"));
    }
    if let Some([low, high]) = config.reset_bounds
        && !(low.is_finite() && high.is_finite() && low <= high)
    {
        return Err(Error::invalid(
            format!("env.reset_bounds [{low}, {high}] is not an interval"),
            "give two finite numbers, low <= high",
        ));
    }
    let scheme = match config.name {
        EnvName::CartPole | EnvName::MountainCar => RewardScheme::Paper,
        _ => RewardScheme::Gymnasium,
    };
    Ok(match config.name {
        EnvName::CartPoleV0 | EnvName::CartPoleV1 | EnvName::CartPole => {
            let mut env = CartPole::new(scheme);
            if let Some([low, high]) = config.reset_bounds {
                env = env.with_reset_bounds(low, high);
            }
            Box::new(TimeLimit::new(env, limit))
        }
        EnvName::MountainCarV0 | EnvName::MountainCar => {
            let mut env = MountainCar::new(scheme);
            if let Some([low, high]) = config.reset_bounds {
                env = env.with_reset_bounds(low, high);
            }
            Box::new(TimeLimit::new(env, limit))
        }
        EnvName::Maze => Box::new(config.make_maze()?),
        EnvName::Usv => Box::new(config.make_usv()?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reset_bounds_take_gymnasiums_default_for_the_bound_not_given() {
        assert_eq!(
            EnvName::CartPoleV1.reset_bounds_with(None, Some(0.2)).unwrap(),
            [-0.05, 0.2]
        );
        assert_eq!(
            EnvName::MountainCar.reset_bounds_with(Some(-0.5), None).unwrap(),
            [-0.5, -0.4]
        );
        assert_eq!(
            EnvName::MountainCarV0.reset_bounds_with(None, None).unwrap(),
            [-0.6, -0.4]
        );
        let e = EnvName::Maze
            .reset_bounds_with(Some(0.1), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("reset_bounds is for CartPole and MountainCar"), "{e}");
    }
}
