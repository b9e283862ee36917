//! Planning references: exact shortest paths that learned planners are measured against,
//! and the distance field that shapes the vessel's reward.
//!
//! - [`any_angle`]: the Euclidean shortest path among blocked cells (visibility graph + A*).
//! - [`field`]: the free-water distance to a goal from every cell (octile Dijkstra).
//! - [`generator`]: charts drawn at random (scattered reefs or islands), for training over many.
//! - [`los`]: line-of-sight guidance along the any-angle path, the classical vessel planner.
//! - [`rollout`]: a vessel's planned track (`path.json`), from any policy.
//!
//! (The grid's BFS and 8-way A* live in `env::shortest_path`, beside the maze that uses them.)

pub mod any_angle;
pub mod field;
pub mod generator;
pub mod los;
pub mod rollout;
