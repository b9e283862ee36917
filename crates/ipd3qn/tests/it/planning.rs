//! Greedy path planning: loops, goals, obstacles, optimality.

use std::sync::Arc;

use ipd3qn::env::{Connectivity, Encoding, GridMap, Maze, MazeRewards, TimeLimit};
use ipd3qn::planners::maze::{greedy_path, render_text};
use ipd3qn::planners::path::EndReason;

fn maze(rows: &[&str]) -> TimeLimit<Maze> {
    let map = GridMap::from_rows(rows).unwrap();
    let (s, g) = (map.start.unwrap(), map.goal.unwrap());
    TimeLimit::new(
        Maze::new(
            Arc::new(map),
            s,
            g,
            Connectivity::Four,
            Encoding::Coords,
            MazeRewards::default(),
        )
        .unwrap(),
        250,
    )
}

const UP: usize = 0;
const DOWN: usize = 1;
const LEFT: usize = 2;
const RIGHT: usize = 3;

#[test]
fn a_policy_that_cycles_is_reported_as_a_loop() {
    let mut env = maze(&["S..", "...", "..G"]);
    // Right from column 0, left from column 1: (0,0) <-> (0,1) forever.
    let mut policy = |obs: &[f32]| if obs[1] == 0.0 { RIGHT } else { LEFT };
    let p = greedy_path(&mut env, &mut policy);
    assert_eq!(p.end_reason, EndReason::Loop);
    assert!(!p.reached_goal);
    assert_eq!(p.track.optimality, 0.0);
    assert_eq!(p.track.cells, vec![(0, 0), (0, 1), (0, 0)]);
    // Pushing against the chart's edge leaves the vessel in place: a loop too, at once.
    let p = greedy_path(&mut env, &mut |_| UP);
    assert_eq!((p.end_reason, p.track.cells.len()), (EndReason::Loop, 1));
}

#[test]
fn goal_and_obstacle_endings_and_optimality() {
    let mut env = maze(&["S..", ".#.", "..G"]);
    let mut down_then_right = |obs: &[f32]| if obs[0] < 1.0 { DOWN } else { RIGHT };
    let p = greedy_path(&mut env, &mut down_then_right);
    assert_eq!(p.end_reason, EndReason::Goal);
    assert_eq!(
        (p.track.length, p.track.shortest_length, p.track.optimality),
        (4.0, 4.0, 1.0)
    );
    assert_eq!(p.track.shortest_path.len(), 5);
    assert_eq!(render_text(env.inner(), &p.track.cells), "S..\n*#.\n**G\n");
    let p = greedy_path(&mut env, &mut |obs: &[f32]| if obs[1] == 0.0 { RIGHT } else { DOWN });
    assert_eq!(p.end_reason, EndReason::Obstacle);
    assert_eq!(p.track.cells.last(), Some(&(1, 1)));
    // A detour: reached but not optimal.
    let mut env = maze(&["S...", "....", "...G"]);
    let mut detour = |obs: &[f32]| match ((obs[0] * 2.0).round() as u8, (obs[1] * 3.0).round() as u8) {
        (0, 0) => RIGHT,
        (0, 1) => DOWN,
        (1, 1) => LEFT,
        (1, 0) => DOWN,
        _ => RIGHT,
    };
    let p = greedy_path(&mut env, &mut detour);
    assert!(p.reached_goal);
    assert_eq!((p.track.length, p.track.shortest_length), (7.0, 5.0));
    assert!((p.track.optimality - 5.0 / 7.0).abs() < 1e-12);
}
