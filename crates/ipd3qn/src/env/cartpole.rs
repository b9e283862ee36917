use rand::RngCore;

use super::{Env, RewardScheme, Step, check_arity, uniform};
use crate::error::Result;

const GRAVITY: f64 = 9.8;
const MASSCART: f64 = 1.0;
const MASSPOLE: f64 = 0.1;
const LENGTH: f64 = 0.5;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const X_THRESHOLD: f64 = 2.4;

/// Gymnasium's `CartPole-v1` (`gymnasium/envs/classic_control/cartpole.py`), bit for bit:
/// the state is f64 and all physics and the termination test run on it; the observation is
/// its cast to f32. Actions: 0 pushes left, 1 pushes right.
///
/// Without a [`TimeLimit`](super::TimeLimit) it never truncates; the named variants
/// (`cartpole-v0`, `cartpole-v1`, `cartpole`) wrap it, see [`make`](super::make).
#[derive(Debug, Clone)]
pub struct CartPole {
    /// `(x, x_dot, theta, theta_dot)`.
    state: [f64; 4],
    observation: [f32; 4],
    reward_scheme: RewardScheme,
    reset_low: f64,
    reset_high: f64,
    steps: u32,
}

impl CartPole {
    /// Gymnasium's default reset bounds: every state variable uniform in [-0.05, 0.05].
    pub const RESET_BOUNDS: [f64; 2] = [-0.05, 0.05];

    pub fn new(reward_scheme: RewardScheme) -> Self {
        CartPole {
            state: [0.0; 4],
            observation: [0.0; 4],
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

    /// `12 * 2 * pi / 360`, grouped as Python evaluates it; `12f64.to_radians()` is one ulp
    /// away and would flip the termination test on rare states.
    pub fn theta_threshold_radians() -> f64 {
        12.0 * 2.0 * std::f64::consts::PI / 360.0
    }

    fn sync_observation(&mut self) {
        self.observation = self.state.map(|v| v as f32);
    }
}

impl Env for CartPole {
    fn observation_dim(&self) -> usize {
        4
    }

    fn num_actions(&self) -> usize {
        2
    }

    /// Gymnasium's: `high = [2 x_threshold, inf, 2 theta_threshold, inf]` as f32, and
    /// `low = -high`.
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let high = vec![
            (X_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
            (Self::theta_threshold_radians() * 2.0) as f32,
            f32::INFINITY,
        ];
        (high.iter().map(|v| -v).collect(), high)
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        // numpy's uniform(size=4) draws in the order x, x_dot, theta, theta_dot.
        for v in &mut self.state {
            *v = uniform(rng, self.reset_low, self.reset_high);
        }
        self.steps = 0;
        self.sync_observation();
        &self.observation
    }

    fn step(&mut self, action: usize) -> Step<'_> {
        assert!(action < 2, "CartPole action {action} is out of range 0..2");
        let total_mass = MASSPOLE + MASSCART;
        let polemass_length = MASSPOLE * LENGTH;
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if action == 1 { FORCE_MAG } else { -FORCE_MAG };
        let costheta = theta.cos();
        let sintheta = theta.sin();
        // Every product and sum is grouped left to right as in the Python source.
        let temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / total_mass));
        let xacc = temp - polemass_length * thetaacc * costheta / total_mass;
        // Euler integrator: every update reads the old values.
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * xacc,
            theta + TAU * theta_dot,
            theta_dot + TAU * thetaacc,
        ];
        self.steps += 1;
        self.sync_observation();

        let [x, _, theta, _] = self.state;
        let threshold = Self::theta_threshold_radians();
        // Strict comparisons, written as in the source so the boundary cases read the same.
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD || x > X_THRESHOLD || theta < -threshold || theta > threshold;
        let reward = match self.reward_scheme {
            RewardScheme::Gymnasium => 1.0,
            RewardScheme::Paper if terminated => -1.0,
            RewardScheme::Paper => 0.1,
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

    /// Steps balanced, which is Gymnasium's return for CartPole.
    fn score(&self) -> f64 {
        f64::from(self.steps)
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_arity("CartPole", state, 4)?;
        self.state.copy_from_slice(state);
        self.sync_observation();
        Ok(())
    }
}
