//! # ipd3qn
//!
//! Deep Q-learning path planning for unmanned surface vehicles, after "An Improved Dueling
//! Deep Double-Q Network Based on Prioritized Experience Replay for Path Planning of Unmanned
//! Surface Vehicles" (IPD3QN).
//!
//! The pieces, in the order a training run uses them:
//! - [`env`]: the [`Env`](env::Env) trait and the paper's three environments: Gymnasium-exact
//!   [`CartPole`](env::CartPole) and [`MountainCar`](env::MountainCar), and the grid
//!   [`Maze`](env::Maze) on text or Moving AI charts, with [`shortest_path`](env::shortest_path).
//!
//! ```
//! use ipd3qn::env::{self, Env, EnvConfig, EnvName};
//! use rand::SeedableRng;
//!
//! let mut cartpole = env::make(&EnvConfig::new(EnvName::CartPoleV1)).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let _ = cartpole.reset(&mut rng);
//! let step = cartpole.step(1);
//! assert_eq!(step.reward, 1.0);
//! assert!(!step.terminated && !step.truncated);
//! ```

pub mod agent;
pub mod config;
pub mod env;
pub mod error;
pub mod experiment;
pub mod metrics;
pub mod nn;
pub mod output;
pub mod path_planning;
pub mod replay;
pub mod schedule;
pub mod train;

pub use error::{Error, ParseError, Result};
