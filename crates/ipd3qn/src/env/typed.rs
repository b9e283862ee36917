//! The `[env]` section as one type per env, chosen by `name` (serde's internally tagged
//! enum): each struct holds exactly the keys its env reads and denies any other, so the
//! types, not a hand-kept list, say which keys an env reads ([`EnvName::keys`] asks them).
//! [`EnvConfig`] is the one flat value the code works with; a config is parsed through
//! [`EnvSpec`] and a plan's `[env]` written through it.

use std::path::PathBuf;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::maze::{Connectivity, Encoding, MazeRewards};
use super::spec::{EnvConfig, EnvName};
use super::usv::current::CurrentConfig;
use super::usv::vessel::VesselConfig;
use super::usv::{Guidance, SensorConfig, UsvRewards};

/// `[env]`, by `name`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "name")]
// Made once per config read or plan written; its size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum EnvSpec {
    #[serde(rename = "cartpole-v0")]
    CartPoleV0(ClassicEnv),
    #[serde(rename = "cartpole-v1")]
    CartPoleV1(ClassicEnv),
    #[serde(rename = "cartpole")]
    CartPole(ClassicEnv),
    #[serde(rename = "mountaincar-v0")]
    MountainCarV0(ClassicEnv),
    #[serde(rename = "mountaincar")]
    MountainCar(ClassicEnv),
    #[serde(rename = "maze")]
    Maze(MazeEnv),
    #[serde(rename = "usv")]
    Usv(UsvEnv),
}

/// CartPole and MountainCar, Gymnasium's and the paper's: a step limit and reset bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClassicEnv {
    /// The step limit; the variant's own when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u32>,
    /// Gymnasium's reset options `[low, high]` (CartPole and MountainCar); the env's own
    /// bounds when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset_bounds: Option<[f64; 2]>,
}

/// The paper's grid: a chart, its start and goal, and how the network sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MazeEnv {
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
    /// The maze's rewards.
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
    /// What the observation adds about the way to the goal (default `"none"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance: Option<Guidance>,
}

/// The vessel on a chart: Nomoto steering, currents, sensors, guidance and rewards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UsvEnv {
    /// The chart file (text, Moving AI `.map` or georeferenced); the embedded default 8x8
    /// chart when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<PathBuf>,
    /// A Moving AI `.scen` file giving start and goal (with a `.map` chart).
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
    /// The step limit; the variant's own when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u32>,
    /// A new generated chart, start and goal every episode (training over many charts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chart_generator: Option<crate::planning::generator::ChartGenerator>,
    /// Metres per cell: [`DEFAULT_CELL_M`], or a georeferenced chart's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_m: Option<f64>,
    /// The vessel's steering model (Nomoto's K and T, the rudder) and speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vessel: Option<VesselConfig>,
    /// The rudder commands, degrees (default [-20, -10, 0, 10, 20]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rudder_commands_deg: Option<Vec<f64>>,
    /// How long each command is held, s (default: the time to cross one cell, cell_m / U).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_s: Option<f64>,
    /// The current (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current: Option<CurrentConfig>,
    /// The range beams of the observation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorConfig>,
    /// What the observation adds about the way to the goal (default `"none"`).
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
    /// The vessel's rewards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub usv_rewards: Option<UsvRewards>,
    /// What the observation says of the current: "true" (the field at the vessel; the
    /// default), "drift" (as GPS and compass measure it over the last hold) or "none".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_observation: Option<crate::env::usv::CurrentObservation>,
    /// A safety shield on the planners' commands.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<crate::planners::shield::Shield>,
    /// Other ships: target ships on courses or waypoints, an Imazu problem, random crossing
    /// ships or an AIS record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traffic: Option<crate::env::usv::traffic::TrafficConfig>,
}

impl From<&EnvConfig> for EnvSpec {
    fn from(c: &EnvConfig) -> Self {
        let classic = || ClassicEnv {
            max_steps: c.max_steps,
            reset_bounds: c.reset_bounds,
        };
        match c.name {
            EnvName::CartPoleV0 => EnvSpec::CartPoleV0(classic()),
            EnvName::CartPoleV1 => EnvSpec::CartPoleV1(classic()),
            EnvName::CartPole => EnvSpec::CartPole(classic()),
            EnvName::MountainCarV0 => EnvSpec::MountainCarV0(classic()),
            EnvName::MountainCar => EnvSpec::MountainCar(classic()),
            EnvName::Maze => EnvSpec::Maze(MazeEnv {
                map: c.map.clone(),
                scen: c.scen.clone(),
                scen_index: c.scen_index,
                start: c.start,
                goal: c.goal,
                start_lonlat: c.start_lonlat,
                goal_lonlat: c.goal_lonlat,
                encoding: c.encoding,
                connectivity: c.connectivity,
                max_steps: c.max_steps,
                rewards: c.rewards,
                patch_size: c.patch_size,
                patch_memory: c.patch_memory,
                chart_generator: c.chart_generator.clone(),
                guidance: c.guidance,
            }),
            EnvName::Usv => EnvSpec::Usv(UsvEnv {
                map: c.map.clone(),
                scen: c.scen.clone(),
                scen_index: c.scen_index,
                start: c.start,
                goal: c.goal,
                start_lonlat: c.start_lonlat,
                goal_lonlat: c.goal_lonlat,
                max_steps: c.max_steps,
                chart_generator: c.chart_generator.clone(),
                cell_m: c.cell_m,
                vessel: c.vessel.clone(),
                rudder_commands_deg: c.rudder_commands_deg.clone(),
                decision_s: c.decision_s,
                current: c.current.clone(),
                sensors: c.sensors.clone(),
                guidance: c.guidance,
                goal_radius_m: c.goal_radius_m,
                goal_radius_cells: c.goal_radius_cells,
                random_start_goal: c.random_start_goal,
                min_distance_m: c.min_distance_m,
                usv_rewards: c.usv_rewards,
                current_observation: c.current_observation,
                shield: c.shield,
                traffic: c.traffic.clone(),
            }),
        }
    }
}

impl From<EnvSpec> for EnvConfig {
    fn from(spec: EnvSpec) -> Self {
        let classic = |name: EnvName, e: ClassicEnv| {
            let mut c = EnvConfig::new(name);
            c.max_steps = e.max_steps;
            c.reset_bounds = e.reset_bounds;
            c
        };
        match spec {
            EnvSpec::CartPoleV0(e) => classic(EnvName::CartPoleV0, e),
            EnvSpec::CartPoleV1(e) => classic(EnvName::CartPoleV1, e),
            EnvSpec::CartPole(e) => classic(EnvName::CartPole, e),
            EnvSpec::MountainCarV0(e) => classic(EnvName::MountainCarV0, e),
            EnvSpec::MountainCar(e) => classic(EnvName::MountainCar, e),
            EnvSpec::Maze(e) => {
                let mut c = EnvConfig::new(EnvName::Maze);
                c.map = e.map;
                c.scen = e.scen;
                c.scen_index = e.scen_index;
                c.start = e.start;
                c.goal = e.goal;
                c.start_lonlat = e.start_lonlat;
                c.goal_lonlat = e.goal_lonlat;
                c.encoding = e.encoding;
                c.connectivity = e.connectivity;
                c.max_steps = e.max_steps;
                c.rewards = e.rewards;
                c.patch_size = e.patch_size;
                c.patch_memory = e.patch_memory;
                c.chart_generator = e.chart_generator;
                c.guidance = e.guidance;
                c
            }
            EnvSpec::Usv(e) => {
                let mut c = EnvConfig::new(EnvName::Usv);
                c.map = e.map;
                c.scen = e.scen;
                c.scen_index = e.scen_index;
                c.start = e.start;
                c.goal = e.goal;
                c.start_lonlat = e.start_lonlat;
                c.goal_lonlat = e.goal_lonlat;
                c.max_steps = e.max_steps;
                c.chart_generator = e.chart_generator;
                c.cell_m = e.cell_m;
                c.vessel = e.vessel;
                c.rudder_commands_deg = e.rudder_commands_deg;
                c.decision_s = e.decision_s;
                c.current = e.current;
                c.sensors = e.sensors;
                c.guidance = e.guidance;
                c.goal_radius_m = e.goal_radius_m;
                c.goal_radius_cells = e.goal_radius_cells;
                c.random_start_goal = e.random_start_goal;
                c.min_distance_m = e.min_distance_m;
                c.usv_rewards = e.usv_rewards;
                c.current_observation = e.current_observation;
                c.shield = e.shield;
                c.traffic = e.traffic;
                c
            }
        }
    }
}

/// The `[env]` keys of `name`'s struct, `name` first: what its type accepts, asked of the
/// type itself (a table with one key no struct has is refused with the struct's fields).
pub(super) fn keys_of(name: EnvName) -> &'static [String] {
    static KEYS: OnceLock<Vec<Vec<String>>> = OnceLock::new();
    let all = KEYS.get_or_init(|| {
        EnvName::ALL
            .iter()
            .map(|n| {
                let probe = format!("name = \"{n}\"\n\"0 no key\" = 0\n");
                let message = match toml::from_str::<EnvSpec>(&probe) {
                    Err(e) => e.message().to_string(),
                    Ok(_) => unreachable!("no env struct has the key \"0 no key\""),
                };
                let expected = message.split_once("expected").map_or("", |(_, list)| list);
                std::iter::once("name".to_string())
                    .chain(expected.split('`').skip(1).step_by(2).map(str::to_string))
                    .collect()
            })
            .collect()
    });
    &all[EnvName::ALL
        .iter()
        .position(|n| *n == name)
        .expect("every name is in ALL")]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_env_reads_the_fields_of_its_own_struct() {
        let keys = |n: EnvName| keys_of(n).to_vec();
        assert_eq!(keys(EnvName::CartPole), ["name", "max_steps", "reset_bounds"]);
        let maze = keys(EnvName::Maze);
        let usv = keys(EnvName::Usv);
        for k in [
            "map",
            "scen",
            "start_lonlat",
            "chart_generator",
            "guidance",
            "max_steps",
        ] {
            assert!(maze.iter().any(|m| m == k) && usv.iter().any(|u| u == k), "{k}");
        }
        for k in ["encoding", "connectivity", "rewards", "patch_size", "patch_memory"] {
            assert!(maze.iter().any(|m| m == k) && !usv.iter().any(|u| u == k), "{k}");
        }
        for k in [
            "cell_m",
            "vessel",
            "current",
            "sensors",
            "usv_rewards",
            "goal_radius_cells",
            "current_observation",
            "shield",
            "traffic",
        ] {
            assert!(usv.iter().any(|u| u == k) && !maze.iter().any(|m| m == k), "{k}");
        }
        assert_eq!(maze.len(), 16);
        assert_eq!(usv.len(), 25);
    }

    #[test]
    fn a_key_of_another_env_is_a_parse_error_of_the_env_struct() {
        let err = toml::from_str::<EnvSpec>("name = \"usv\"\nencoding = \"onehot\"\n").unwrap_err();
        assert!(err.message().contains("unknown field `encoding`"), "{err}");
        let err = toml::from_str::<EnvSpec>("name = \"cartpole\"\nmap = \"m.txt\"\n").unwrap_err();
        assert!(err.message().contains("unknown field `map`"), "{err}");
        let spec: EnvSpec = toml::from_str("name = \"maze\"\nencoding = \"patch\"\n").unwrap();
        let config = EnvConfig::from(spec.clone());
        assert_eq!(config.encoding, Encoding::Patch);
        assert_eq!(EnvSpec::from(&config), spec, "the flat config gives back its struct");
    }
}
