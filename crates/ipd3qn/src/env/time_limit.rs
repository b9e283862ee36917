use rand::RngCore;

use super::{Env, Step};
use crate::error::Result;

/// Gymnasium's `TimeLimit` wrapper: `truncated = elapsed_steps >= max_episode_steps`, set
/// whether or not the same step also terminated (both can be true).
#[derive(Debug, Clone)]
pub struct TimeLimit<E> {
    env: E,
    max_episode_steps: u32,
    elapsed_steps: u32,
}

impl<E: Env> TimeLimit<E> {
    pub fn new(env: E, max_episode_steps: u32) -> Self {
        TimeLimit {
            env,
            max_episode_steps,
            elapsed_steps: 0,
        }
    }

    pub fn max_episode_steps(&self) -> u32 {
        self.max_episode_steps
    }

    pub fn elapsed_steps(&self) -> u32 {
        self.elapsed_steps
    }

    pub fn inner(&self) -> &E {
        &self.env
    }

    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.env
    }

    /// Zeroes the step count, for an episode the caller started on the inner env itself
    /// (e.g. the vessel from a given start and goal).
    pub fn restart_clock(&mut self) {
        self.elapsed_steps = 0;
    }
}

impl<E: Env> Env for TimeLimit<E> {
    fn observation_dim(&self) -> usize {
        self.env.observation_dim()
    }

    fn num_actions(&self) -> usize {
        self.env.num_actions()
    }

    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        self.env.observation_bounds()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        self.elapsed_steps = 0;
        self.env.reset(rng)
    }

    fn step(&mut self, action: usize) -> Step<'_> {
        self.elapsed_steps += 1;
        let truncated = self.elapsed_steps >= self.max_episode_steps;
        let step = self.env.step(action);
        Step {
            truncated: step.truncated || truncated,
            ..step
        }
    }

    fn observation(&self) -> &[f32] {
        self.env.observation()
    }

    fn score(&self) -> f64 {
        self.env.score()
    }

    fn state(&self) -> Vec<f64> {
        self.env.state()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        self.env.set_state(state)
    }

    fn scene(&self) -> Option<super::render::Scene<'_>> {
        self.env.scene()
    }

    fn carry(&self) -> Vec<u64> {
        self.env.carry()
    }

    fn restore_carry(&mut self, carry: &[u64]) -> Result<()> {
        self.env.restore_carry(carry)
    }
}
