//! A vessel's planned track: roll a policy out on the `usv` env and measure the track
//! against the any-angle shortest path. The learned planner and the LOS planner both write
//! this `path.json`, so they compare in one table.

use rand::{Rng, SeedableRng};

use super::los::{Los, LosGains};
use super::path::{EndReason, TrackPoint, VesselPath, VesselTrack};
use crate::env::usv::{Status, Usv};
use crate::env::{Cell, Env, EnvName, GridMap, TimeLimit};
use crate::nn::{self, QNetwork};
use crate::planning::any_angle;
use crate::planning::field::DistanceField;

/// Rolls `policy` out from the env's state after a reset (the caller resets and may place
/// the vessel), until the episode ends.
pub fn rollout(env: &mut TimeLimit<Usv>, planner: &str, policy: &mut dyn FnMut(&Usv, &[f32]) -> usize) -> VesselPath {
    let point = |u: &Usv| {
        let (north, east) = u.position_m();
        let y = u.yaw();
        TrackPoint {
            north,
            east,
            psi: y.psi,
            delta: y.delta,
        }
    };
    let start = env.inner().position_m();
    let goal = env.inner().goal_m();
    let mut trajectory = vec![point(env.inner())];
    let mut observation = env.observation().to_vec();
    let end = loop {
        let action = policy(env.inner(), &observation);
        let step = env.step(action);
        let (terminated, truncated) = (step.terminated, step.truncated);
        observation.copy_from_slice(step.observation);
        trajectory.push(point(env.inner()));
        if terminated {
            break env.inner().status();
        }
        if truncated {
            break Status::Running;
        }
    };
    let u = env.inner();
    // Over the substeps: the chords between decision points would cut each turn's corners.
    let length_m = u.sailed_m();
    let map = u.map();
    let cell_m = u.params().cell_m;
    let h = map.height() as f64;
    let to_cells = |(n, e): (f64, f64)| (e / cell_m, h - n / cell_m);
    let shortest = any_angle::shortest_path_points(map, to_cells(start), to_cells(goal));
    let (shortest_length_m, shortest_path_m) = match shortest {
        Some(p) => (
            p.length * cell_m,
            p.waypoints
                .iter()
                .map(|&(x, y)| [(h - y) * cell_m, x * cell_m])
                .collect(),
        ),
        None => (f64::NAN, Vec::new()),
    };
    let reached_goal = end == Status::Goal;
    VesselPath {
        planner: planner.to_string(),
        env: EnvName::Usv,
        reached_goal,
        end_reason: match end {
            Status::Goal => EndReason::Goal,
            Status::Collision => EndReason::Collision,
            Status::LeftChart => EndReason::LeftChart,
            Status::Running => EndReason::StepLimit,
        },
        track: VesselTrack {
            trajectory,
            length_m,
            time_s: u.time_s(),
            shortest_length_m,
            shortest_path_m,
            length_ratio: (reached_goal && shortest_length_m > 0.0).then(|| length_m / shortest_length_m),
            start_m: [start.0, start.1],
            goal_m: [goal.0, goal.1],
        },
    }
}

/// The second classical reference (`--planner search`): at every decision, try every
/// sequence of `depth` rudder commands on a copy of the env and take the first command of
/// the best, the one that reaches the goal soonest or else ends nearest to it through free
/// water; sequences that collide rank last. `5^3 = 125` rollouts a decision by default.
pub fn search_action(env: &TimeLimit<Usv>, depth: usize) -> usize {
    best_sequence(env, depth.max(1)).1
}

/// The best score over all command sequences of `depth` decisions from `env`, and the first
/// command of a sequence that reaches it (the lowest index on ties). Reaching the goal after
/// k decisions scores 1e6 + (depth - k) (sooner is better), a collision -1e6, and otherwise
/// the free-water distance left at the end, negated.
fn best_sequence(env: &TimeLimit<Usv>, depth: usize) -> (f64, usize) {
    let mut best = (f64::NEG_INFINITY, 0);
    for a in 0..env.num_actions() {
        let mut e = env.clone();
        let step = e.step(a);
        let over = step.terminated || step.truncated;
        let s = match e.inner().status() {
            Status::Goal => 1e6 + depth as f64,
            Status::Collision | Status::LeftChart => -1e6,
            Status::Running if depth == 1 || over => -e.inner().distance_to_goal_cells(),
            Status::Running => best_sequence(&e, depth - 1).0,
        };
        if s > best.0 {
            best = (s, a);
        }
    }
    best
}

/// The greedy policy of a Q-network, from the env's current state.
pub fn plan_learned(env: &mut TimeLimit<Usv>, net: &QNetwork, params: &[f32]) -> VesselPath {
    let mut ws = net.workspace(1);
    rollout(env, "learned", &mut |_, obs| {
        nn::argmax(net.forward(params, obs, 1, &mut ws))
    })
}

/// LOS guidance from the env's current state along the path with clearance (or the exact
/// path where no path keeps the clearance); `None` when the goal cannot be reached at all.
pub fn plan_los(env: &mut TimeLimit<Usv>, gains: LosGains) -> Option<VesselPath> {
    let u = env.inner();
    let cell_m = u.params().cell_m;
    let h = u.map().height() as f64;
    let to_cells = |(n, e): (f64, f64)| (e / cell_m, h - n / cell_m);
    let (s, g) = (to_cells(u.position_m()), to_cells(u.goal_m()));
    let path = any_angle::path_with_clearance(u.map(), s, g, gains.clearance_m / cell_m)
        .or_else(|| any_angle::shortest_path_points(u.map(), s, g))?;
    let waypoints = path
        .waypoints
        .iter()
        .map(|&(x, y)| ((h - y) * cell_m, x * cell_m))
        .collect();
    let mut planner = Los::new(gains, waypoints);
    Some(rollout(env, "los", &mut |u, _| planner.act(u)))
}

/// The 3-decision search from the env's current state.
pub fn plan_search(env: &mut TimeLimit<Usv>, depth: usize) -> VesselPath {
    let mut shadow = env.clone();
    rollout(env, "search", &mut |_, _| {
        let a = search_action(&shadow, depth);
        let _ = shadow.step(a);
        a
    })
}

/// `n` distinct start/goal pairs of free cells drawn from `seed`, each reachable through
/// free water and at least `min_distance_cells` apart in a straight line between the cells'
/// centres; fewer when the chart does not have them (after `200 n + 10,000` draws).
pub fn draw_pairs(map: &GridMap, n: usize, min_distance_cells: f64, seed: u64) -> Vec<(Cell, Cell)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let free: Vec<Cell> = (0..map.height())
        .flat_map(|r| (0..map.width()).map(move |c| (r, c)))
        .filter(|&c| !map.is_blocked(c))
        .collect();
    let mut out = Vec::with_capacity(n);
    if free.len() < 2 {
        return out;
    }
    let mut taken = std::collections::HashSet::new();
    // One distance field per goal drawn, kept: a goal comes up again and again.
    let mut fields: std::collections::HashMap<Cell, DistanceField> = std::collections::HashMap::new();
    for _ in 0..200 * n + 10_000 {
        if out.len() == n {
            break;
        }
        let goal = free[rng.random_range(0..free.len())];
        let start = free[rng.random_range(0..free.len())];
        let d = ((start.0 as f64 - goal.0 as f64).powi(2) + (start.1 as f64 - goal.1 as f64).powi(2)).sqrt();
        if d < min_distance_cells || taken.contains(&(start, goal)) {
            continue;
        }
        let field = fields.entry(goal).or_insert_with(|| DistanceField::new(map, goal));
        if field.at(start).is_finite() {
            taken.insert((start, goal));
            out.push((start, goal));
        }
    }
    out
}
