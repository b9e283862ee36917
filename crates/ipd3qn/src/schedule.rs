//! Exploration schedules: the probability epsilon of a random action.

use serde::{Deserialize, Serialize};

/// What a schedule's clock reads.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    /// 0-based index of the training episode.
    pub episode: u64,
    /// Learn steps (network updates) so far.
    pub learn_steps: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Schedule {
    /// A fixed epsilon.
    Constant { epsilon: f64 },
    /// The conventional schedule of the tutorial code the paper builds on: from `start`
    /// towards `end` by `decrement` per learn step (the greedy probability raised by a fixed
    /// increment each time the network learns).
    Linear { start: f64, end: f64, decrement: f64 },
    /// Eq. (16), the paper's dynamic epsilon on the episode index t:
    /// `((t/a + delta)^3 / x) * exp(-sqrt(t/b + delta))`, clamped to [0, 1].
    /// Eq. (17) CartPole: a=1.5, b=2, delta=25, x=180; Eq. (18) MountainCar: a=b=1, delta=25,
    /// x=120; Eq. (19) maze: a=1.8, b=2, delta=25, x=180.
    Dynamic { a: f64, b: f64, delta: f64, x: f64 },
}

impl Schedule {
    pub fn epsilon(&self, clock: Clock) -> f64 {
        match *self {
            Schedule::Constant { epsilon } => epsilon,
            Schedule::Linear { start, end, decrement } => {
                let moved = decrement * clock.learn_steps as f64;
                if start >= end {
                    (start - moved).max(end)
                } else {
                    (start + moved).min(end)
                }
            }
            Schedule::Dynamic { a, b, delta, x } => {
                let t = clock.episode as f64;
                ((t / a + delta).powi(3) / x * (-(t / b + delta).sqrt()).exp()).clamp(0.0, 1.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(s: Schedule, episode: u64) -> f64 {
        s.epsilon(Clock {
            episode,
            learn_steps: 0,
        })
    }

    #[test]
    fn dynamic_epsilon_matches_the_papers_equations() {
        let eq17 = Schedule::Dynamic {
            a: 1.5,
            b: 2.0,
            delta: 25.0,
            x: 180.0,
        };
        let eq18 = Schedule::Dynamic {
            a: 1.0,
            b: 1.0,
            delta: 25.0,
            x: 120.0,
        };
        let eq19 = Schedule::Dynamic {
            a: 1.8,
            b: 2.0,
            delta: 25.0,
            x: 180.0,
        };
        for (s, t, want) in [
            (eq17, 0, 0.584891),
            (eq17, 50, 0.936596),
            (eq17, 300, 0.113789),
            (eq18, 0, 0.877337),
            (eq18, 100, 0.226981),
            (eq19, 100, 0.503400),
        ] {
            let got = at(s, t);
            assert!((got - want).abs() < 5e-7, "{s:?} at t={t}: {got} vs {want}");
        }
        // Clamped to 1 where the formula exceeds it.
        let steep = Schedule::Dynamic {
            a: 1.0,
            b: 100.0,
            delta: 25.0,
            x: 10.0,
        };
        assert_eq!(at(steep, 10), 1.0);
    }

    #[test]
    fn linear_decays_per_learn_step_to_its_floor() {
        let s = Schedule::Linear {
            start: 1.0,
            end: 0.1,
            decrement: 0.001,
        };
        let e = |n| {
            s.epsilon(Clock {
                episode: 99,
                learn_steps: n,
            })
        };
        assert_eq!(e(0), 1.0);
        assert!((e(500) - 0.5).abs() < 1e-12);
        assert_eq!(e(900_000), 0.1);
    }
}
