use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::map::{Cell, GridMap, parse_scenarios};
use super::maze::{Connectivity, Encoding, Maze, MazeRewards};
use super::{CartPole, Env, MountainCar, RewardScheme, TimeLimit};
use crate::error::{Error, Result};

/// The default chart (12 reefs, shortest path 14), embedded so that the main job runs from
/// a bare checkout.
pub const DEFAULT_MAP: &str = include_str!("../../../../maps/default-8x8.txt");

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
}

impl EnvName {
    pub const ALL: [EnvName; 6] = [
        EnvName::CartPoleV0,
        EnvName::CartPoleV1,
        EnvName::CartPole,
        EnvName::MountainCarV0,
        EnvName::MountainCar,
        EnvName::Maze,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            EnvName::CartPoleV0 => "cartpole-v0",
            EnvName::CartPoleV1 => "cartpole-v1",
            EnvName::CartPole => "cartpole",
            EnvName::MountainCarV0 => "mountaincar-v0",
            EnvName::MountainCar => "mountaincar",
            EnvName::Maze => "maze",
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
        }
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
            encoding: Encoding::default(),
            connectivity: Connectivity::default(),
            max_steps: None,
            reset_bounds: None,
            rewards: MazeRewards::default(),
        }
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
            _ => (1.0, limit),
        }
    }

    /// What reading the chart and its `.scen` file ignored (text after a Moving AI map or
    /// scenario list), for the command to print once; empty when they cannot be read (their
    /// error comes from [`load_map`](Self::load_map)).
    pub fn chart_warnings(&self) -> Vec<String> {
        if self.name != EnvName::Maze {
            return Vec::new();
        }
        let mut out = match &self.map {
            Some(path) => GridMap::load(path).map(|m| m.warnings).unwrap_or_default(),
            None => Vec::new(),
        };
        if let Some(scen) = &self.scen
            && let Ok(text) = std::fs::read_to_string(scen)
            && let Ok((_, warnings)) = super::map::parse_scenarios_with_warnings(&text, &scen.display().to_string())
        {
            out.extend(warnings);
        }
        out
    }

    /// Loads the chart and resolves start and goal: flags first, then the `.scen` problem,
    /// then the chart's own `S` and `G`.
    pub fn load_map(&self) -> Result<(Arc<GridMap>, Cell, Cell)> {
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
        let how = "give --start ROW,COL and --goal ROW,COL, or a --scen file (Moving AI maps carry no start or goal)";
        let start = start.ok_or_else(|| Error::invalid(format!("{}: no start is given", map.source), how))?;
        let goal = goal.ok_or_else(|| Error::invalid(format!("{}: no goal is given", map.source), how))?;
        Ok((Arc::new(map), start, goal))
    }

    /// The maze this config describes, inside its time limit.
    pub fn make_maze(&self) -> Result<TimeLimit<Maze>> {
        let (map, start, goal) = self.load_map()?;
        let maze = Maze::new(map, start, goal, self.connectivity, self.encoding, self.rewards)?;
        Ok(TimeLimit::new(maze, self.max_steps()))
    }
}

/// Builds the env a config names, wrapped in its [`TimeLimit`].
pub fn make(config: &EnvConfig) -> Result<Box<dyn Env>> {
    let limit = config.max_steps();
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
        EnvName::Maze if config.reset_bounds.is_some() => {
            return Err(Error::invalid(
                "env.reset_bounds is for CartPole and MountainCar; the maze always starts at its start cell",
                "remove reset_bounds (or --reset-low/--reset-high)",
            ));
        }
        EnvName::Maze => Box::new(config.make_maze()?),
    })
}
