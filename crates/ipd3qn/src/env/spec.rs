use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::maze::{Connectivity, Encoding, Maze, MazeRewards, MazeView};
use super::usv::current::CurrentConfig;
use super::usv::vessel::{Vessel, VesselConfig};
use super::usv::{Guidance, SensorConfig, Usv, UsvParams, UsvRewards};
use super::{CartPole, Env, MountainCar, RewardScheme, TimeLimit};
use crate::error::{Error, Result};
use crate::map::{Cell, GridMap, parse_scenarios};

/// The default chart (12 reefs, shortest path 14), embedded so that the main job runs from
/// a bare checkout.
pub const DEFAULT_MAP: &str = include_str!("../../../../maps/default-8x8.txt");

/// Metres per cell of a chart that says nothing of its own (issue #26: at 250 m, the
/// Mariner cannot steer between the default chart's reefs).
pub const DEFAULT_CELL_M: f64 = 500.0;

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

/// The named environments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum EnvName {
    /// Gymnasium `CartPole-v0`: 200 steps, +1 a step.
    CartPoleV0,
    /// Gymnasium `CartPole-v1`: 500 steps, +1 a step.
    CartPoleV1,
    /// The paper's CartPole: 300 steps, training reward -1 on failure and 0.1 otherwise.
    CartPole,
    /// Gymnasium `MountainCar-v0`: 200 steps, -1 a step.
    MountainCarV0,
    /// The paper's MountainCar: 2000 steps, training reward `abs(position + 0.5)`.
    MountainCar,
    /// The paper's grid maze: +100 goal, -10 obstacle, 250 steps.
    Maze,
    /// A vessel with Nomoto steering on a chart (`env::usv`): 500 decisions.
    Usv,
}

impl EnvName {
    pub const ALL: [EnvName; 7] = [
        EnvName::CartPoleV0,
        EnvName::CartPoleV1,
        EnvName::CartPole,
        EnvName::MountainCarV0,
        EnvName::MountainCar,
        EnvName::Maze,
        EnvName::Usv,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            EnvName::CartPoleV0 => "cartpole-v0",
            EnvName::CartPoleV1 => "cartpole-v1",
            EnvName::CartPole => "cartpole",
            EnvName::MountainCarV0 => "mountaincar-v0",
            EnvName::MountainCar => "mountaincar",
            EnvName::Maze => "maze",
            EnvName::Usv => "usv",
        }
    }

    /// The step limit of the variant (Gymnasium's `max_episode_steps`, or the paper's Delta).
    pub fn default_max_steps(self) -> u32 {
        match self {
            EnvName::CartPoleV0 | EnvName::MountainCarV0 => 200,
            EnvName::CartPoleV1 => 500,
            EnvName::CartPole => 300,
            EnvName::MountainCar => 2000,
            EnvName::Maze => 250,
            EnvName::Usv => 500,
        }
    }
}

impl EnvName {
    /// Gymnasium's reset options `low` and `high`, each bound not given taking the env's own
    /// default (as `reset(options={"low": ...})` does); an error for the envs without them.
    pub fn reset_bounds_with(self, low: Option<f64>, high: Option<f64>) -> Result<[f64; 2]> {
        let [l, h] = match self {
            EnvName::CartPoleV0 | EnvName::CartPoleV1 | EnvName::CartPole => CartPole::RESET_BOUNDS,
            EnvName::MountainCarV0 | EnvName::MountainCar => MountainCar::RESET_BOUNDS,
            EnvName::Maze | EnvName::Usv => {
                return Err(Error::invalid(
                    format!(
                        "env.reset_bounds is for CartPole and MountainCar; the {self} always starts at its start cell (or, with random starts, anywhere)"
                    ),
                    "remove reset_bounds (or --reset-low/--reset-high)",
                ));
            }
        };
        Ok([low.unwrap_or(l), high.unwrap_or(h)])
    }
}

/// The keys an env reads, for messages: `env.map, env.scen, ...`.
pub fn list_keys(name: EnvName) -> String {
    let keys: Vec<String> = name.keys().iter().map(|k| format!("env.{k}")).collect();
    keys.join(", ")
}

impl EnvName {
    /// The `[env]` keys this env reads: the fields of its struct in [`super::typed`]. A
    /// config that writes any other is refused rather than run with that key ignored
    /// (`Plan::resolve`, [`EnvConfig::check_keys`]).
    pub fn keys(self) -> Vec<&'static str> {
        super::typed::keys_of(self).iter().map(String::as_str).collect()
    }
}

impl fmt::Display for EnvName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for EnvName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        EnvName::ALL.into_iter().find(|n| n.as_str() == s).ok_or_else(|| {
            let names: Vec<_> = EnvName::ALL.iter().map(|n| n.as_str()).collect();
            format!("unknown environment {s:?}; the environments are {}", names.join(", "))
        })
    }
}

impl TryFrom<String> for EnvName {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<EnvName> for String {
    fn from(n: EnvName) -> String {
        n.as_str().to_string()
    }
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
    pub shield: Option<crate::planners::shield::Shield>,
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

    /// Fills in every vessel key with its default (for `usv`), so that the plan states them.
    pub fn fill_usv_defaults(&mut self) {
        // A georeferenced chart's cells have the size it was made with.
        let charted = || {
            self.map
                .as_ref()
                .and_then(|p| GridMap::load(p).ok())
                .and_then(|m| m.georef)
                .map(|g| g.cell_m)
        };
        if self.cell_m.is_none() {
            self.cell_m = Some(charted().unwrap_or(DEFAULT_CELL_M));
        }
        let cell_m = self.cell_m.expect("just set");
        let vessel_cfg = self.vessel.get_or_insert_with(VesselConfig::default).clone();
        self.rudder_commands_deg
            .get_or_insert_with(|| vec![-20.0, -10.0, 0.0, 10.0, 20.0]);
        if self.decision_s.is_none()
            && let Ok(v) = Vessel::from_config(&vessel_cfg)
        {
            self.decision_s = Some(cell_m / v.speed);
        }
        self.current.get_or_insert_with(CurrentConfig::default);
        // A length in cells stays in cells (the plan then works on any chart); one in metres
        // stays in metres; only a length given in neither is filled, in metres.
        let sensors = self.sensors.get_or_insert_with(SensorConfig::default);
        if sensors.range_cells.is_none() {
            sensors.range_m.get_or_insert(4.0 * cell_m);
        }
        self.guidance.get_or_insert(Guidance::None);
        if self.goal_radius_cells.is_none() {
            self.goal_radius_m.get_or_insert(cell_m);
        }
        if self.chart_generator.is_none() {
            // A generator draws its own start and goal; the key is not read beside it.
            self.random_start_goal.get_or_insert(false);
        }
        self.usv_rewards.get_or_insert_with(UsvRewards::default);
    }

    /// The vessel env's parameters, checked; `map` for the defaults that depend on the chart.
    pub fn usv_params(&self, map: &GridMap) -> Result<UsvParams> {
        let bad = |what: String, how: &str| Err(Error::invalid(what, how));
        // One place for the defaults: the same filling that writes them into plan.toml.
        let mut filled = self.clone();
        filled.fill_usv_defaults();
        let cell_m = filled.cell_m.expect("filled");
        if let Some(g) = &map.georef
            && g.cell_m != cell_m
        {
            return bad(
                format!(
                    "env.cell_m = {cell_m}, but {} is georeferenced with cells of {} m",
                    map.source, g.cell_m
                ),
                "remove env.cell_m (a georeferenced chart's cell size is its own), or remake the chart with `ipd3qn chart --cell-m`",
            );
        }
        let checked = filled.check_vessel().map_err(|f| Error::invalid(f.what, f.help))?;
        let diagonal = (map.height() as f64).hypot(map.width() as f64) * cell_m;
        let min_distance_m = self.min_distance_m.unwrap_or(0.25 * diagonal);
        if !(min_distance_m.is_finite() && min_distance_m >= 0.0 && min_distance_m < diagonal) {
            return bad(
                format!(
                    "env.min_distance_m = {min_distance_m} must be from 0 to below the chart's diagonal, {diagonal:.0} m"
                ),
                "lower it",
            );
        }
        let VesselChecked {
            vessel,
            decision_s,
            sensors,
            goal_radius_m,
        } = checked;
        let current = filled.current.clone().expect("filled");
        let current_grid = match &current.file {
            Some(_) if filled.chart_generator.is_some() => {
                return bad(
                    "env.current.file covers one chart, but env.chart_generator draws a new chart every episode".into(),
                    "drop one of them",
                );
            }
            Some(_) => Some(Arc::new(current_file_on(&current, map, cell_m)?.0)),
            None => None,
        };
        let grid_speed = current_grid.as_ref().map_or(0.0, |g| g.max_speed);
        let ais_tracks = match filled.traffic.as_ref().and_then(|t| t.ais.as_ref()) {
            Some(_) if filled.chart_generator.is_some() => {
                return bad(
                    "env.traffic.ais is recorded on one chart, but env.chart_generator draws a new chart every episode"
                        .into(),
                    "drop one of them",
                );
            }
            Some(path) => {
                let Some(georef) = &map.georef else {
                    return bad(
                        format!(
                            "env.traffic.ais = {:?} is in lon/lat, but {} is not georeferenced",
                            path.display(),
                            map.source
                        ),
                        "give a chart made by `ipd3qn chart` from GeoJSON (one with `; bbox` lines)",
                    );
                };
                let tracks = crate::env::usv::ais::load(path, georef)?;
                Some(Arc::new(tracks.into_iter().map(Arc::new).collect()))
            }
            None => None,
        };
        if let Some(s) = &filled.shield
            && !(s.horizon_s.is_finite() && s.horizon_s > 0.0)
        {
            return bad(
                format!(
                    "env.shield.horizon_s = {} must be a positive number of seconds",
                    s.horizon_s
                ),
                "give e.g. env.shield = { horizon_s = 120.0 }, about the time the vessel needs to turn away",
            );
        }
        let commands = filled.rudder_commands_deg.clone().expect("filled");
        let substeps = UsvParams::substeps_for(&vessel, &current, grid_speed, cell_m, decision_s);
        Ok(UsvParams {
            vessel,
            cell_m,
            rudder_commands: commands.iter().map(|c| c.to_radians()).collect(),
            decision_s,
            substeps,
            current,
            sensors,
            guidance: filled.guidance.expect("filled"),
            goal_radius_m,
            random_start_goal: filled.random_start_goal.unwrap_or(false),
            min_distance_m,
            generator: filled.chart_generator.clone(),
            rewards: filled.usv_rewards.expect("filled"),
            current_observation: filled.current_observation.unwrap_or_default(),
            shield: filled.shield,
            traffic: filled.traffic.clone(),
            ais_tracks,
            current_grid,
        })
    }

    /// The vessel's keys checked on their own, without the chart (cell size, vessel, rudder
    /// commands, decision time, current, sensors, goal radius), on a filled config: run when
    /// the plan is made, so that a bad value is placed at its line, and again when the env is
    /// built. A failure names the key it is about.
    pub fn check_vessel(&self) -> std::result::Result<VesselChecked, KeyFailure> {
        let (vessel, decision_s) = self.check_steering()?;
        let (sensors, goal_radius_m) = self.check_sensing()?;
        Ok(VesselChecked {
            vessel,
            decision_s,
            sensors,
            goal_radius_m,
        })
    }

    /// The cell size, the vessel, its rudder commands and the decision time.
    fn check_steering(&self) -> std::result::Result<(Vessel, f64), KeyFailure> {
        let bad = |key: &str, what: String, how: &str| {
            Err(KeyFailure {
                key: format!("env.{key}"),
                what,
                help: how.to_string(),
            })
        };
        let cell_m = self.cell_m.expect("filled");
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return bad(
                "cell_m",
                format!("env.cell_m = {cell_m} is not a positive number"),
                "give metres per cell, e.g. 250",
            );
        }
        let vessel = match Vessel::from_config(self.vessel.as_ref().expect("filled")) {
            Ok(v) => v,
            Err(e) => {
                return bad(
                    "vessel",
                    e,
                    "see the env.vessel keys in docs/book/reference/config-keys.md",
                );
            }
        };
        let commands = self.rudder_commands_deg.clone().expect("filled");
        if commands.is_empty() {
            return bad(
                "rudder_commands_deg",
                "env.rudder_commands_deg is empty".into(),
                "give at least one rudder command, e.g. [-20, -10, 0, 10, 20]",
            );
        }
        if let Some(c) = commands
            .iter()
            .find(|c| !c.is_finite() || c.abs() > vessel.rudder_max.to_degrees() + 1e-9)
        {
            return bad(
                "rudder_commands_deg",
                format!(
                    "env.rudder_commands_deg has {c}, beyond the rudder limit of {:.1} deg",
                    vessel.rudder_max.to_degrees()
                ),
                "give commands within the limit, or raise env.vessel.rudder_max_deg",
            );
        }
        let decision_s = self.decision_s.unwrap_or(cell_m / vessel.speed);
        if !(decision_s.is_finite() && decision_s > 0.0) {
            return bad(
                "decision_s",
                format!("env.decision_s = {decision_s} is not a positive number"),
                "give seconds per decision",
            );
        }
        Ok((vessel, decision_s))
    }

    /// The current, the sensors and the goal radius (lengths in cells made metres).
    fn check_sensing(&self) -> std::result::Result<(SensorConfig, f64), KeyFailure> {
        let bad = |key: &str, what: String, how: &str| {
            Err(KeyFailure {
                key: format!("env.{key}"),
                what,
                help: how.to_string(),
            })
        };
        if let Some(Err((what, help))) = self.traffic.as_ref().map(|t| t.check()) {
            return Err(KeyFailure {
                key: "env.traffic".into(),
                what,
                help,
            });
        }
        let cell_m = self.cell_m.expect("filled");
        if let Err(e) = self.current.as_ref().expect("filled").validate() {
            return bad(
                "current",
                e,
                "see the env.current keys in docs/book/reference/config-keys.md",
            );
        }
        let mut sensors = self.sensors.clone().expect("filled");
        let in_cells = |m: Option<f64>, cells: Option<f64>, key: &str, cells_key: &str| match (m, cells) {
            (Some(_), Some(_)) => Err(KeyFailure {
                key: format!("env.{cells_key}"),
                what: format!("env.{key} and env.{cells_key} are both given"),
                help: format!("give the length once: {key} in metres, or {cells_key} in cells"),
            }),
            (Some(m), None) => Ok(m),
            (None, Some(c)) => Ok(c * cell_m),
            (None, None) => unreachable!("filled"),
        };
        let range = in_cells(
            sensors.range_m,
            sensors.range_cells,
            "sensors.range_m",
            "sensors.range_cells",
        )?;
        sensors.range_m = Some(range);
        sensors.range_cells = None;
        if !(range.is_finite() && range > 0.0 && sensors.sector_deg > 0.0 && sensors.sector_deg <= 360.0) {
            return bad(
                "sensors",
                format!(
                    "env.sensors: range_m {range} and sector_deg {} must be positive (sector at most 360)",
                    sensors.sector_deg
                ),
                "e.g. range_m = 1000, sector_deg = 360",
            );
        }
        let goal_radius_m = in_cells(
            self.goal_radius_m,
            self.goal_radius_cells,
            "goal_radius_m",
            "goal_radius_cells",
        )?;
        if !(goal_radius_m.is_finite() && goal_radius_m > 0.0) {
            return bad(
                "goal_radius_m",
                format!("env.goal_radius_m = {goal_radius_m} is not a positive number"),
                "e.g. one cell, 250",
            );
        }
        Ok((sensors, goal_radius_m))
    }

    /// The vessel env this config describes, inside its time limit.
    pub fn make_usv(&self) -> Result<TimeLimit<Usv>> {
        self.check_keys()?;
        if let Some(g) = &self.chart_generator {
            let first = self.first_generated_chart(g)?;
            let map = Arc::new(first.map);
            let params = self.usv_params(&map)?;
            return Ok(TimeLimit::new(
                Usv::new(map, first.start, first.goal, params)?,
                self.max_steps(),
            ));
        }
        let (map, start, goal) = if self.random_start_goal == Some(true) {
            // Every episode draws its own; a chart needs none (a Moving AI map has none).
            let (map, start, goal) = self.load_map_parts()?;
            let free = (0..map.height())
                .flat_map(|r| (0..map.width()).map(move |c| (r, c)))
                .find(|&cell| !map.is_blocked(cell))
                .ok_or_else(|| {
                    Error::invalid(
                        format!("{}: the chart has no free water", map.source),
                        "give another chart",
                    )
                })?;
            (Arc::new(map), start.unwrap_or(free), goal.unwrap_or(free))
        } else {
            self.load_map()?
        };
        let params = self.usv_params(&map)?;
        Ok(TimeLimit::new(Usv::new(map, start, goal, params)?, self.max_steps()))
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
                    crate::output::serde_name(&self.encoding)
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
