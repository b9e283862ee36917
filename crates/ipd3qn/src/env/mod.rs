//! Environments, in Gymnasium's words: [`Env::reset`] gives the first observation,
//! [`Env::step`] gives a [`Step`] with `terminated` kept apart from `truncated`, and the
//! time limit is the [`TimeLimit`] wrapper rather than a constant inside each env.
//!
//! - [`CartPole`] and [`MountainCar`]: Gymnasium's `CartPole-v1` and `MountainCar-v0`
//!   dynamics bit for bit (f64 state, f32 observation cast from it), with the paper's reward
//!   shaping as an option ([`RewardScheme`]).
//! - [`Maze`]: the paper's grid maze on a [`GridMap`] (text charts and Moving AI maps).
//! - [`usv::Usv`]: a vessel with Nomoto steering, rudder limits, currents and range beams
//!   on the same charts (the paper's named next step).
//! - [`marinenav::MarineNavGym`]: Lin et al.'s marine navigation env (IROS 2023), ported
//!   from the authors' code, for their benchmark.
//!
//! Each env also reports a **score**, the quantity the paper's convergence criterion
//! (Definition 1) reads, which is separate from the shaped training reward.

mod cartpole;
mod chart_keys;
pub mod marinenav;
mod maze;
mod mountain_car;
pub mod random_state;
pub mod render;
pub mod seeding;
mod spec;
mod time_limit;
pub mod typed;
pub mod usv;

pub use crate::map::{Cell, GridMap, Scenario, parse_scenarios, parse_scenarios_with_warnings};
pub use crate::planning::shortest_path::{ShortestPath, shortest_path};
pub use cartpole::CartPole;
pub use maze::{Connectivity, Encoding, Maze, MazeRewards, MazeView};
pub use mountain_car::MountainCar;
pub use spec::{ChartKeys, DEFAULT_MAP, check, make, make_validation};
pub use time_limit::TimeLimit;
pub use typed::{ClassicEnv, EnvName, EnvSpec, MarineNavEnv, MazeEnv, UsvEnv, list_keys};

use rand::RngCore;

use crate::error::Result;

/// What one call of [`Env::step`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<'a> {
    /// The observation after the step.
    pub observation: &'a [f32],
    /// The training reward (shaped, where the env variant shapes it).
    pub reward: f64,
    /// The episode reached a terminal state of the MDP: do not bootstrap.
    pub terminated: bool,
    /// The episode was cut short (time limit): bootstrap from the next observation.
    pub truncated: bool,
}

/// A reinforcement-learning environment with a discrete action space.
///
/// The trait is object safe so that a training run can hold a `Box<dyn Env>` chosen by name.
pub trait Env: Send {
    /// Length of the observation vector.
    fn observation_dim(&self) -> usize;

    /// Number of discrete actions, `0..num_actions()`.
    fn num_actions(&self) -> usize;

    /// The observation space as Gymnasium's `Box(low, high)`: a bound per component that
    /// every observation of every episode lies within. Unbounded unless an env says more.
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let n = self.observation_dim();
        (vec![f32::NEG_INFINITY; n], vec![f32::INFINITY; n])
    }

    /// Starts a new episode and returns its first observation. Randomness (the initial
    /// state) comes from `rng`, so a run is reproducible from its seed.
    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32];

    /// Applies `action`. Panics if `action >= num_actions()`: callers validate actions that
    /// come from users (see the `trace` command).
    #[must_use = "the step says whether the episode terminated or was truncated"]
    fn step(&mut self, action: usize) -> Step<'_>;

    /// The current observation.
    fn observation(&self) -> &[f32];

    /// The score of the episode so far: the quantity the paper's convergence criterion
    /// reads (CartPole: steps balanced; MountainCar: steps taken; maze: the return).
    fn score(&self) -> f64;

    /// The full internal state, as f64 (for tracing and tests).
    fn state(&self) -> Vec<f64>;

    /// Overwrites the internal state (as Gymnasium's `env.unwrapped.state = ...`).
    fn set_state(&mut self, state: &[f64]) -> Result<()>;

    /// What a rendered frame shows, for the envs on a chart ([`render::rgb`]).
    fn scene(&self) -> Option<render::Scene<'_>> {
        None
    }

    /// What the env carries from one episode into the next, beyond what the rng gives it:
    /// empty, except for a chart generator that keeps its chart for several episodes
    /// (`env.chart_generator.every`). A checkpoint stores it, so that a resumed run goes on
    /// bit-identically.
    fn carry(&self) -> Vec<u64> {
        Vec::new()
    }

    /// Restores a [`Env::carry`] at an episode boundary (before the next reset).
    fn restore_carry(&mut self, carry: &[u64]) -> Result<()> {
        if carry.is_empty() {
            Ok(())
        } else {
            Err(crate::error::Error::invalid(
                format!("the checkpoint carries {carry:?} for an env that carries nothing"),
                "resume from the checkpoint's own directory; do not edit its plan",
            ))
        }
    }
}

impl<E: Env + ?Sized> Env for Box<E> {
    fn observation_dim(&self) -> usize {
        (**self).observation_dim()
    }
    fn num_actions(&self) -> usize {
        (**self).num_actions()
    }
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        (**self).observation_bounds()
    }
    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        (**self).reset(rng)
    }
    fn step(&mut self, action: usize) -> Step<'_> {
        (**self).step(action)
    }
    fn observation(&self) -> &[f32] {
        (**self).observation()
    }
    fn score(&self) -> f64 {
        (**self).score()
    }
    fn state(&self) -> Vec<f64> {
        (**self).state()
    }
    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        (**self).set_state(state)
    }
    fn scene(&self) -> Option<render::Scene<'_>> {
        (**self).scene()
    }
    fn carry(&self) -> Vec<u64> {
        (**self).carry()
    }
    fn restore_carry(&mut self, carry: &[u64]) -> Result<()> {
        (**self).restore_carry(carry)
    }
}

/// Which reward a classic-control env pays per step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardScheme {
    /// Gymnasium's reward (CartPole +1 per step, MountainCar -1 per step).
    Gymnasium,
    /// The paper's shaped reward (CartPole: -1 on failure, 0.1 otherwise; MountainCar:
    /// `abs(position - (-0.5))`).
    Paper,
}

/// `Generator.uniform(low, high)` as numpy computes it from one raw u64:
/// `low + (high - low) * ((u >> 11) * 2^-53)`. With [`seeding::NumpyPcg64`] as `rng` this reproduces Gymnasium's
/// seeded resets bit for bit; with any other generator it is still the same formula.
pub(crate) fn uniform(rng: &mut dyn RngCore, low: f64, high: f64) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    low + (high - low) * unit
}

fn check_arity(name: &str, state: &[f64], expected: usize) -> Result<()> {
    if state.len() != expected {
        return Err(crate::Error::invalid(
            format!(
                "{name} has a state of {expected} values, but {} were given",
                state.len()
            ),
            format!("give exactly {expected} comma-separated numbers"),
        ));
    }
    if let Some(v) = state.iter().find(|v| !v.is_finite()) {
        return Err(crate::Error::invalid(
            format!("{name} state value {v} is not a finite number"),
            "give finite numbers",
        ));
    }
    Ok(())
}
