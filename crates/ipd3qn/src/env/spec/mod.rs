//! The typed `[env]` ([`EnvSpec`], one struct per env) at work: its accessors and checks,
//! the chart keys the maze and the vessel share ([`ChartKeys`]), and each env built from
//! its own struct: [`MazeEnv::make`] here, [`UsvEnv::make`] in `usv.rs`, the classic envs
//! in [`make`].

mod usv;

use std::sync::Arc;

pub use super::chart_keys::{ChartKeys, DEFAULT_MAP};
use super::maze::{Encoding, Maze, MazeView};
pub use super::typed::DEFAULT_CELL_M;
use super::typed::{ClassicEnv, EnvName, EnvSpec, MarineNavEnv, MazeEnv, UsvEnv};
use super::usv::vessel::Vessel;
use super::usv::{Guidance, SensorConfig};
use super::{CartPole, Env, MountainCar, RewardScheme, TimeLimit};
use crate::error::{Error, Result};
use crate::map::GridMap;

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

/// A value out of range: its dotted key (`env.decision_s`), what is wrong, how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyFailure {
    pub key: String,
    pub what: String,
    pub help: String,
}

/// The vessel's values [`UsvEnv::check_vessel`] found good, in the units the env uses.
#[derive(Debug, Clone)]
pub struct VesselChecked {
    pub vessel: Vessel,
    pub decision_s: f64,
    pub sensors: SensorConfig,
    pub goal_radius_m: f64,
}

/// The [`ChartKeys`] of a struct that has every chart key as a field.
macro_rules! chart_keys {
    ($e:expr) => {
        ChartKeys {
            map: $e.map.as_deref(),
            scen: $e.scen.as_deref(),
            scen_index: $e.scen_index,
            start: $e.start,
            goal: $e.goal,
            start_lonlat: $e.start_lonlat,
            goal_lonlat: $e.goal_lonlat,
            chart_generator: $e.chart_generator.as_ref(),
        }
    };
}
use chart_keys;

impl EnvSpec {
    /// A bare `[env]` of `name`: every key at its default.
    pub fn new(name: EnvName) -> Self {
        let classic = ClassicEnv::default;
        match name {
            EnvName::CartPoleV0 => EnvSpec::CartPoleV0(classic()),
            EnvName::CartPoleV1 => EnvSpec::CartPoleV1(classic()),
            EnvName::CartPole => EnvSpec::CartPole(classic()),
            EnvName::MountainCarV0 => EnvSpec::MountainCarV0(classic()),
            EnvName::MountainCar => EnvSpec::MountainCar(classic()),
            EnvName::Maze => EnvSpec::Maze(MazeEnv::default()),
            EnvName::Usv => EnvSpec::Usv(UsvEnv::default()),
            EnvName::MarineNav => EnvSpec::MarineNav(MarineNavEnv::default()),
        }
    }

    pub fn name(&self) -> EnvName {
        match self {
            EnvSpec::CartPoleV0(_) => EnvName::CartPoleV0,
            EnvSpec::CartPoleV1(_) => EnvName::CartPoleV1,
            EnvSpec::CartPole(_) => EnvName::CartPole,
            EnvSpec::MountainCarV0(_) => EnvName::MountainCarV0,
            EnvSpec::MountainCar(_) => EnvName::MountainCar,
            EnvSpec::Maze(_) => EnvName::Maze,
            EnvSpec::Usv(_) => EnvName::Usv,
            EnvSpec::MarineNav(_) => EnvName::MarineNav,
        }
    }

    /// The classic envs' struct (CartPole and MountainCar).
    pub fn classic(&self) -> Option<&ClassicEnv> {
        match self {
            EnvSpec::CartPoleV0(e)
            | EnvSpec::CartPoleV1(e)
            | EnvSpec::CartPole(e)
            | EnvSpec::MountainCarV0(e)
            | EnvSpec::MountainCar(e) => Some(e),
            _ => None,
        }
    }

    pub fn classic_mut(&mut self) -> Option<&mut ClassicEnv> {
        match self {
            EnvSpec::CartPoleV0(e)
            | EnvSpec::CartPoleV1(e)
            | EnvSpec::CartPole(e)
            | EnvSpec::MountainCarV0(e)
            | EnvSpec::MountainCar(e) => Some(e),
            _ => None,
        }
    }

    pub fn maze(&self) -> Option<&MazeEnv> {
        match self {
            EnvSpec::Maze(e) => Some(e),
            _ => None,
        }
    }

    pub fn maze_mut(&mut self) -> Option<&mut MazeEnv> {
        match self {
            EnvSpec::Maze(e) => Some(e),
            _ => None,
        }
    }

    pub fn usv(&self) -> Option<&UsvEnv> {
        match self {
            EnvSpec::Usv(e) => Some(e),
            _ => None,
        }
    }

    pub fn usv_mut(&mut self) -> Option<&mut UsvEnv> {
        match self {
            EnvSpec::Usv(e) => Some(e),
            _ => None,
        }
    }

    /// The vessel's struct, or an error for a command that runs only the vessel.
    pub fn expect_usv(&self, what: &str) -> Result<&UsvEnv> {
        self.usv().ok_or_else(|| {
            Error::invalid(
                format!("{what} runs the usv env, but the config's env is {}", self.name()),
                "give a usv config (--env usv or a config with name = \"usv\")",
            )
        })
    }

    /// The maze's struct, or an error for a command that runs only the maze.
    pub fn expect_maze(&self, what: &str) -> Result<&MazeEnv> {
        self.maze().ok_or_else(|| {
            Error::invalid(
                format!("{what} runs the maze env, but the config's env is {}", self.name()),
                "give a maze config (--env maze or a config with name = \"maze\")",
            )
        })
    }

    /// The maze this spec describes ([`MazeEnv::make`]); an error for another env.
    pub fn make_maze(&self) -> Result<TimeLimit<Maze>> {
        self.expect_maze("this command")?.make()
    }

    /// The vessel env this spec describes ([`UsvEnv::make`]); an error for another env.
    pub fn make_usv(&self) -> Result<TimeLimit<super::usv::Usv>> {
        self.expect_usv("this command")?.make()
    }

    /// The chart keys, for the envs on a chart (the maze and the vessel).
    pub fn chart(&self) -> Option<ChartKeys<'_>> {
        match self {
            EnvSpec::Maze(e) => Some(e.chart()),
            EnvSpec::Usv(e) => Some(e.chart()),
            _ => None,
        }
    }

    /// `env.max_steps` as written (the variant's own when absent).
    pub fn max_steps_key(&mut self) -> &mut Option<u32> {
        match self {
            EnvSpec::CartPoleV0(e)
            | EnvSpec::CartPoleV1(e)
            | EnvSpec::CartPole(e)
            | EnvSpec::MountainCarV0(e)
            | EnvSpec::MountainCar(e) => &mut e.max_steps,
            EnvSpec::Maze(e) => &mut e.max_steps,
            EnvSpec::Usv(e) => &mut e.max_steps,
            EnvSpec::MarineNav(e) => &mut e.max_steps,
        }
    }

    /// `env.max_steps` as written, or `None` for the variant's own.
    pub fn max_steps_written(&self) -> Option<u32> {
        match self {
            EnvSpec::Maze(e) => e.max_steps,
            EnvSpec::Usv(e) => e.max_steps,
            EnvSpec::MarineNav(e) => e.max_steps,
            other => other.classic().expect("the other envs are classic").max_steps,
        }
    }

    /// The step limit: `env.max_steps`, or the variant's own.
    pub fn max_steps(&self) -> u32 {
        self.max_steps_written()
            .unwrap_or_else(|| self.name().default_max_steps())
    }

    /// A pair of set keys of which the env reads only one: the key it would ignore, the
    /// message and its help.
    pub fn ignored_beside(&self) -> Option<(&'static str, String, String)> {
        match self {
            EnvSpec::Maze(e) => e.chart().ignored_index(),
            EnvSpec::Usv(e) => e.ignored_beside(),
            _ => None,
        }
    }

    /// Refuses two keys of which the env would read only one: one would be ignored without
    /// a word. (A key the env does not read at all has no field to be written in.)
    pub fn check_keys(&self) -> Result<()> {
        match self.ignored_beside() {
            Some((_, message, help)) => Err(Error::invalid(message, help)),
            None => Ok(()),
        }
    }

    /// The lowest and highest score an episode can have (what Definition 1 reads: steps for
    /// CartPole and MountainCar, the return for the maze), so that a criterion that cannot
    /// fail or cannot be met is caught before any training.
    pub fn score_range(&self) -> (f64, f64) {
        let limit = f64::from(self.max_steps().max(1));
        match self {
            EnvSpec::Maze(e) => {
                // An episode of k moves (1 <= k <= limit) pays `step` for each of its first
                // k - 1 moves and then `goal` or `obstacle`, or `step` if cut by the limit.
                let r = e.rewards;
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
            EnvSpec::Usv(e) => {
                // The return: -100 or +100 at the end, the time penalty, and progress, which
                // over an episode is at most the start's distance and at least minus the
                // distance sailed. Bounded loosely by the chart's size, which is enough for
                // the check that a criterion can be met and can fail.
                let r = e.usv_rewards.unwrap_or_default();
                let span = limit * 4.0 * r.progress.abs();
                let low = r.collision.min(r.goal).min(0.0) + limit * r.step.min(0.0) - span;
                let high = r.goal.max(r.collision).max(0.0) + limit * r.step.max(0.0) + span;
                (low, high)
            }
            EnvSpec::MarineNav(e) => {
                // The return: the goal reward or the collision penalty at the end, the time
                // penalty each action, and progress, at most the area's diagonal either way.
                let p = &e.params;
                let span = p.width.hypot(p.height);
                let low = p.collision_penalty.min(0.0) + limit * p.timestep_penalty.min(0.0) - span;
                let high = p.goal_reward.max(0.0) + limit * p.timestep_penalty.max(0.0) + span;
                (low, high)
            }
            _ => (1.0, limit),
        }
    }

    /// What reading the chart, its `.scen` file and a current file ignored, for the command
    /// to print once; empty when they cannot be read (their error comes when the env is
    /// built).
    pub fn chart_warnings(&self) -> Vec<String> {
        match self {
            EnvSpec::Maze(e) => e.chart().warnings(),
            EnvSpec::Usv(e) => e.warnings(),
            _ => Vec::new(),
        }
    }
}

impl MazeEnv {
    pub fn chart(&self) -> ChartKeys<'_> {
        chart_keys!(self)
    }

    /// A maze that sees the chart as `self` did: its encoding, moves, rewards, patch, memory
    /// and guidance (for planning with a saved model on another chart).
    pub fn as_trained(&self) -> MazeEnv {
        MazeEnv {
            encoding: self.encoding,
            connectivity: self.connectivity,
            rewards: self.rewards,
            patch_size: self.patch_size,
            patch_memory: self.patch_memory,
            guidance: self.guidance,
            ..MazeEnv::default()
        }
    }

    /// The maze's observation extras, checked against the encoding.
    pub fn view(&self) -> Result<MazeView> {
        let guidance = match self.guidance {
            None | Some(Guidance::None) => false,
            Some(Guidance::Geodesic) => true,
            Some(g @ (Guidance::GeodesicCourse | Guidance::GeodesicLookahead)) => {
                return Err(Error::invalid(
                    format!(
                        "env.guidance = {:?} is the vessel's (for its course over ground, or its slow turns); the maze has neither",
                        crate::text::serde_name(&g)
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

    /// The maze this struct describes, inside its time limit. With a chart generator, the
    /// first chart is a draw from seed 0 (each reset draws a new one from the episode's
    /// generator) and `map`, `start` and `goal` must not be given.
    pub fn make(&self) -> Result<TimeLimit<Maze>> {
        let chart = self.chart();
        if let Some((_, message, help)) = chart.ignored_index() {
            return Err(Error::invalid(message, help));
        }
        let view = self.view()?;
        let maze = match &self.chart_generator {
            Some(g) => {
                let first = chart.first_generated_chart(g)?;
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
                let (map, start, goal) = chart.load_map()?;
                Maze::new(map, start, goal, self.connectivity, self.encoding, self.rewards)?.with_view(view)?
            }
        };
        let limit = self.max_steps.unwrap_or(EnvName::Maze.default_max_steps());
        Ok(TimeLimit::new(maze, limit))
    }
}

/// What [`make`] refuses before it builds anything: keys the env does not read, a step
/// limit of 0. A caller that builds the env its own way (`train.shield`'s wrapped vessel)
/// checks it the same.
pub fn check(spec: &EnvSpec) -> Result<()> {
    spec.check_keys()?;
    if spec.max_steps() == 0 {
        return Err(Error::invalid("env.max_steps is 0", "give a step limit of at least 1"));
    }
    Ok(())
}

/// Builds the env a config names, wrapped in its [`TimeLimit`].
pub fn make(spec: &EnvSpec) -> Result<Box<dyn Env>> {
    let limit = spec.max_steps();
    check(spec)?;
    let reset_bounds = spec.classic().and_then(|c| c.reset_bounds);
    if let Some([low, high]) = reset_bounds
        && !(low.is_finite() && high.is_finite() && low <= high)
    {
        return Err(Error::invalid(
            format!("env.reset_bounds [{low}, {high}] is not an interval"),
            "give two finite numbers, low <= high",
        ));
    }
    let scheme = match spec.name() {
        EnvName::CartPole | EnvName::MountainCar => RewardScheme::Paper,
        _ => RewardScheme::Gymnasium,
    };
    Ok(match spec {
        EnvSpec::CartPoleV0(_) | EnvSpec::CartPoleV1(_) | EnvSpec::CartPole(_) => {
            let mut env = CartPole::new(scheme);
            if let Some([low, high]) = reset_bounds {
                env = env.with_reset_bounds(low, high);
            }
            Box::new(TimeLimit::new(env, limit))
        }
        EnvSpec::MountainCarV0(_) | EnvSpec::MountainCar(_) => {
            let mut env = MountainCar::new(scheme);
            if let Some([low, high]) = reset_bounds {
                env = env.with_reset_bounds(low, high);
            }
            Box::new(TimeLimit::new(env, limit))
        }
        EnvSpec::Maze(e) => Box::new(e.make()?),
        EnvSpec::Usv(e) => Box::new(e.make()?),
        EnvSpec::MarineNav(e) => Box::new(TimeLimit::new(
            super::marinenav::MarineNavGym::new(e.params.clone())?,
            limit,
        )),
    })
}

/// The env a run's greedy evaluations play: the env itself, but for the marinenav env under
/// a validation (`train.validation_seed`), which plays the authors' evaluation setup at
/// `env.validation_settings` ([`super::marinenav::MarineNavGym::validation`]).
pub fn make_validation(spec: &EnvSpec, validation: bool) -> Result<Box<dyn Env>> {
    match spec {
        EnvSpec::MarineNav(e) if validation => {
            let settings: Vec<(usize, usize)> = e
                .validation_settings
                .as_deref()
                .unwrap_or(&[[10, 8]])
                .iter()
                .map(|&[o, c]| (o, c))
                .collect();
            let gym = super::marinenav::MarineNavGym::validation(&settings)?;
            Ok(Box::new(TimeLimit::new(gym, spec.max_steps())))
        }
        _ => make(spec),
    }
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
