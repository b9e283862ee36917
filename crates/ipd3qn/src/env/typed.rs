//! The `[env]` section as one type per env, chosen by `name`: each struct holds exactly the
//! keys its env reads and denies any other, so the types, not a hand-kept list, say which
//! keys an env reads ([`EnvName::keys`] asks them). [`EnvName`] is the tag. A plan holds
//! its [`EnvSpec`], and each env is built from its own struct (`spec.rs`: `UsvEnv::make`,
//! `MazeEnv::make`, [`ClassicEnv`] in `env::make`; named, not linked, since `spec` builds
//! on this module and not the other way).

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::maze::{Connectivity, Encoding, MazeRewards};
use super::usv::current::CurrentConfig;
use super::usv::vessel::VesselConfig;
use super::usv::{ActionSpace, Guidance, RelativeTo, SensorConfig, UsvRewards};
use super::{CartPole, MountainCar};
use crate::error::{Error, Result};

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
    /// Lin et al.'s marine navigation env (`env::marinenav`, IROS 2023): 1,000 actions.
    MarineNav,
}

impl EnvName {
    pub const ALL: [EnvName; 8] = [
        EnvName::CartPoleV0,
        EnvName::CartPoleV1,
        EnvName::CartPole,
        EnvName::MountainCarV0,
        EnvName::MountainCar,
        EnvName::Maze,
        EnvName::Usv,
        EnvName::MarineNav,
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
            EnvName::MarineNav => "marinenav",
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
            EnvName::MarineNav => 1000,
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
            EnvName::Maze | EnvName::Usv | EnvName::MarineNav => {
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
    /// The `[env]` keys this env reads: the fields of its struct in this file. A
    /// config that writes any other is refused rather than run with that key ignored
    /// (`Plan::resolve`, with serde's `deny_unknown_fields` on each struct).
    pub fn keys(self) -> Vec<&'static str> {
        keys_of(self).iter().map(String::as_str).collect()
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

/// Metres per cell of a chart that says nothing of its own (issue #26: at 250 m, the
/// Mariner cannot steer between the default chart's reefs).
pub const DEFAULT_CELL_M: f64 = 500.0;

/// `[env]`, by `name`. It serializes as serde's internally tagged enum (`name` first) and
/// reads through [`SpecVisitor`], which keeps the parser's positions in a value's error.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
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
    #[serde(rename = "marinenav")]
    MarineNav(MarineNavEnv),
}

/// CartPole and MountainCar, Gymnasium's and the paper's: a step limit and reset bounds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
    /// What an action is: `"rudder"` (a rudder command, the default) or `"relative"` (a
    /// heading offset from the guidance direction, steered by the heading autopilot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub action: Option<ActionSpace>,
    /// With `action = "relative"`: the heading offsets, degrees (default [-60, -30, -15,
    /// 0, 15, 30, 60]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_offsets_deg: Option<Vec<f64>>,
    /// With `action = "relative"`: the direction the offsets are from, `"route"` (LOS along
    /// the episode's any-angle route, the default) or `"carrot"` (the distance field's
    /// string-pulled steepest descent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_to: Option<RelativeTo>,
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
    pub shield: Option<crate::env::usv::ShieldConfig>,
    /// Other ships: target ships on courses or waypoints, an Imazu problem, random crossing
    /// ships or an AIS record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traffic: Option<crate::env::usv::traffic::TrafficConfig>,
}

/// Lin et al.'s marine navigation env: the authors' parameters, the step limit, and the
/// settings a validation runs (issue #43).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MarineNavEnv {
    /// The step limit (the env's own 1,000 actions when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u32>,
    /// Every parameter of the authors' env and robot (their values when absent).
    #[serde(default)]
    pub params: super::marinenav::MarineNavParams,
    /// The `[obstacles, cores]` a validation (`train.validation_seed`) cycles through, each
    /// in the authors' evaluation setup (start (5, 5), goal (45, 45), 5 steps an action,
    /// the boundary set): default `[[10, 8]]`, their harder test setting, on other seeds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation_settings: Option<Vec<[usize; 2]>>,
}

impl<'de> Deserialize<'de> for EnvSpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        deserializer.deserialize_map(SpecVisitor)
    }
}

/// Reads `[env]`. With `name` first (as every plan writes it) the rest of the table goes
/// straight to the env's struct, so a bad value's error keeps its line and column: serde's
/// own internally tagged enums buffer the table first and lose them. Otherwise the table is
/// buffered and read the same way.
struct SpecVisitor;

impl SpecVisitor {
    fn variant<'de, D: serde::Deserializer<'de>>(name: EnvName, rest: D) -> std::result::Result<EnvSpec, D::Error> {
        Ok(match name {
            EnvName::CartPoleV0 => EnvSpec::CartPoleV0(ClassicEnv::deserialize(rest)?),
            EnvName::CartPoleV1 => EnvSpec::CartPoleV1(ClassicEnv::deserialize(rest)?),
            EnvName::CartPole => EnvSpec::CartPole(ClassicEnv::deserialize(rest)?),
            EnvName::MountainCarV0 => EnvSpec::MountainCarV0(ClassicEnv::deserialize(rest)?),
            EnvName::MountainCar => EnvSpec::MountainCar(ClassicEnv::deserialize(rest)?),
            EnvName::Maze => EnvSpec::Maze(MazeEnv::deserialize(rest)?),
            EnvName::Usv => EnvSpec::Usv(UsvEnv::deserialize(rest)?),
            EnvName::MarineNav => EnvSpec::MarineNav(MarineNavEnv::deserialize(rest)?),
        })
    }
}

impl<'de> serde::de::Visitor<'de> for SpecVisitor {
    type Value = EnvSpec;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an [env] table with a name")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> std::result::Result<EnvSpec, A::Error> {
        use serde::de::Error as _;
        let first: Option<String> = map.next_key()?;
        if first.as_deref() == Some("name") {
            let name: EnvName = map.next_value()?;
            return Self::variant(name, serde::de::value::MapAccessDeserializer::new(map));
        }
        let mut table = toml::Table::new();
        if let Some(key) = first {
            table.insert(key, map.next_value()?);
        }
        while let Some((key, value)) = map.next_entry::<String, toml::Value>()? {
            table.insert(key, value);
        }
        let name = table.remove("name").ok_or_else(|| A::Error::missing_field("name"))?;
        let name = EnvName::deserialize(name).map_err(A::Error::custom)?;
        Self::variant(name, toml::Value::Table(table)).map_err(A::Error::custom)
    }
}

/// The `[env]` keys of `name`'s struct, `name` first: what its type accepts, asked of the
/// type itself (a table with one key no struct has is refused with the struct's fields).
fn keys_of(name: EnvName) -> &'static [String] {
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
            "action",
            "heading_offsets_deg",
            "relative_to",
            "shield",
            "traffic",
        ] {
            assert!(usv.iter().any(|u| u == k) && !maze.iter().any(|m| m == k), "{k}");
        }
        assert_eq!(maze.len(), 16);
        assert_eq!(usv.len(), 28);
    }

    #[test]
    fn a_key_of_another_env_is_a_parse_error_of_the_env_struct() {
        let err = toml::from_str::<EnvSpec>("name = \"usv\"\nencoding = \"onehot\"\n").unwrap_err();
        assert!(err.message().contains("unknown field `encoding`"), "{err}");
        let err = toml::from_str::<EnvSpec>("name = \"cartpole\"\nmap = \"m.txt\"\n").unwrap_err();
        assert!(err.message().contains("unknown field `map`"), "{err}");
        let spec: EnvSpec = toml::from_str("name = \"maze\"\nencoding = \"patch\"\n").unwrap();
        assert!(
            matches!(
                spec,
                EnvSpec::Maze(MazeEnv {
                    encoding: Encoding::Patch,
                    ..
                })
            ),
            "{spec:?}"
        );
    }
}
