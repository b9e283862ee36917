use rand::RngCore;

use super::{Env, RewardScheme, Step, check_arity, uniform};
use crate::error::Result;

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;

/// Gymnasium's `MountainCar-v0` (`gymnasium/envs/classic_control/mountain_car.py`), bit for
/// bit. Actions: 0 accelerates left, 1 does nothing, 2 accelerates right.
#[derive(Debug, Clone)]
pub struct MountainCar {
    /// `(position, velocity)`.
    state: [f64; 2],
    observation: [f32; 2],
    reward_scheme: RewardScheme,
    reset_low: f64,
    reset_high: f64,
    steps: u32,
}

impl MountainCar {
    /// Gymnasium's default reset bounds: the position uniform in [-0.6, -0.4].
    pub const RESET_BOUNDS: [f64; 2] = [-0.6, -0.4];

    pub fn new(reward_scheme: RewardScheme) -> Self {
        MountainCar {
            state: [0.0; 2],
            observation: [0.0; 2],
            reward_scheme,
            reset_low: Self::RESET_BOUNDS[0],
            reset_high: Self::RESET_BOUNDS[1],
            steps: 0,
        }
    }

    /// Gymnasium's `reset(options={"low": low, "high": high})`.
    pub fn with_reset_bounds(mut self, low: f64, high: f64) -> Self {
        self.reset_low = low;
        self.reset_high = high;
        self
    }

    fn sync_observation(&mut self) {
        self.observation = self.state.map(|v| v as f32);
    }
}

impl Env for MountainCar {
    fn observation_dim(&self) -> usize {
        2
    }

    fn num_actions(&self) -> usize {
        3
    }

    /// Gymnasium's: `[min_position, -max_speed]` to `[max_position, max_speed]`, as f32.
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        (
            vec![MIN_POSITION as f32, -MAX_SPEED as f32],
            vec![MAX_POSITION as f32, MAX_SPEED as f32],
        )
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        self.state = [uniform(rng, self.reset_low, self.reset_high), 0.0];
        self.steps = 0;
        self.sync_observation();
        &self.observation
    }

    fn step(&mut self, action: usize) -> Step<'_> {
        assert!(action < 3, "MountainCar action {action} is out of range 0..3");
        let [mut position, mut velocity] = self.state;
        // The force and gravity terms are summed first, then added (the source's grouping).
        velocity += (action as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = position.clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        self.state = [position, velocity];
        self.steps += 1;
        self.sync_observation();

        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        let reward = match self.reward_scheme {
            RewardScheme::Gymnasium => -1.0,
            // The paper's shaping: distance from the valley floor near -0.5.
            RewardScheme::Paper => (position - (-0.5)).abs(),
        };
        Step {
            observation: &self.observation,
            reward,
            terminated,
            truncated: false,
        }
    }

    fn observation(&self) -> &[f32] {
        &self.observation
    }

    /// Steps taken in the episode (lower is better).
    fn score(&self) -> f64 {
        f64::from(self.steps)
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_arity("MountainCar", state, 2)?;
        self.state.copy_from_slice(state);
        self.sync_observation();
        Ok(())
    }
}
