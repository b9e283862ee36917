//! Planning a USV's path with a trained Q-network: roll out the greedy policy on the chart and
//! measure the path against the true shortest path.

use super::path::{CellTrack, EndReason, MazePath};
use crate::env::{Cell, Env, EnvName, Maze, TimeLimit, shortest_path};

/// Rolls out `policy` (an observation to an action) from the maze's start.
pub fn greedy_path(env: &mut TimeLimit<Maze>, policy: &mut dyn FnMut(&[f32]) -> usize) -> MazePath {
    // The maze resets to its start; the generator is not read.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut observation = env.reset(&mut rng).to_vec();
    let mut cells = vec![env.inner().position()];
    let mut visited = std::collections::HashSet::from([cells[0]]);
    let mut states = std::collections::HashSet::from([(cells[0], 1)]);
    let mut length = 0.0;
    let end_reason = loop {
        let step = env.step(policy(&observation));
        let (terminated, truncated, reward) = (step.terminated, step.truncated, step.reward);
        observation.copy_from_slice(step.observation);
        let here = env.inner().position();
        let last = *cells.last().expect("non-empty");
        if here != last {
            length += if here.0 != last.0 && here.1 != last.1 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
            cells.push(here);
        }
        if terminated {
            break if here == env.inner().goal() && reward > 0.0 {
                EndReason::Goal
            } else {
                EndReason::Obstacle
            };
        }
        // A memoryless policy that revisits a cell goes round forever. With the patch's
        // memory channel the state is the cell and the set of cells visited; along one
        // rollout that set only grows, so its size names it, and a (cell, size) seen before
        // is a state seen before: a loop.
        let first_visit = visited.insert(here);
        let looped = if env.inner().view().memory {
            !states.insert((here, visited.len()))
        } else {
            !first_visit
        };
        if looped || here == last {
            break EndReason::Loop;
        }
        if truncated {
            break EndReason::StepLimit;
        }
    };
    let maze = env.inner();
    let shortest =
        shortest_path(maze.map(), maze.start(), maze.goal(), maze.connectivity()).expect("mazes are checked reachable");
    let reached_goal = end_reason == EndReason::Goal;
    MazePath {
        planner: "learned".into(),
        env: EnvName::Maze,
        reached_goal,
        end_reason,
        track: CellTrack {
            cells,
            length,
            optimality: if reached_goal { shortest.length / length } else { 0.0 },
            shortest_length: shortest.length,
            shortest_path: shortest.cells,
        },
    }
}

/// The chart as text with the path drawn on it: `#` reef, `.` water, `S` start, `G` goal,
/// `*` the path.
pub fn render_text(maze: &Maze, path: &[Cell]) -> String {
    let map = maze.map();
    let mut rows: Vec<Vec<char>> = (0..map.height())
        .map(|r| {
            (0..map.width())
                .map(|c| if map.is_blocked((r, c)) { '#' } else { '.' })
                .collect()
        })
        .collect();
    for &(r, c) in path {
        rows[r][c] = if map.is_blocked((r, c)) { 'X' } else { '*' };
    }
    rows[maze.start().0][maze.start().1] = 'S';
    rows[maze.goal().0][maze.goal().1] = 'G';
    rows.into_iter()
        .map(|r| r.into_iter().collect::<String>() + "\n")
        .collect()
}
