//! A vessel's planned track: roll a policy out on the `usv` env and measure the track
//! against the any-angle shortest path. The learned planner and the LOS planner both write
//! this `path.json`, so they compare in one table.

use crate::env::usv::traffic::{Sample, report};
use rand::{Rng, SeedableRng};

use super::los::{Los, LosGains};
use super::path::{EndReason, TrackPoint, VesselPath, VesselTrack};
use crate::env::usv::{ActionSpace, Status, Usv};
use crate::env::{Cell, Env, EnvName, GridMap, TimeLimit};
use crate::nn::{self, QNetwork};
use crate::planning::any_angle::{self, Point};
use crate::planning::field::DistanceField;
use crate::planning::least_time::{self, Flow};

/// What a vessel's track on one pair is measured against, in that pair's current: the
/// any-angle shortest path and (when asked for) the least-time route, from the vessel's
/// position to the goal's centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// m; NaN when the goal cannot be reached.
    pub shortest_length_m: f64,
    /// `[north, east]`, m.
    pub shortest_path_m: Vec<[f64; 2]>,
    pub least_time: Option<LeastTime>,
}

/// The least-time route of a pair ([`least_time::least_time_route`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LeastTime {
    /// To the moment the route enters the goal circle, as a track's `time_s` is counted, s.
    pub time_s: f64,
    /// To the goal's centre, s.
    pub time_to_centre_s: f64,
    pub length_m: f64,
    /// `[north, east]`, m.
    pub path_m: Vec<[f64; 2]>,
}

/// Between the env's metres (north, east from the chart's south-west corner) and the
/// planning references' cells (x east, y south from the north-west corner).
struct Frame {
    cell_m: f64,
    height: f64,
}

impl Frame {
    fn of(u: &Usv) -> Self {
        Frame {
            cell_m: u.params().cell_m,
            height: u.map().height() as f64,
        }
    }
    fn to_cells(&self, (n, e): (f64, f64)) -> Point {
        (e / self.cell_m, self.height - n / self.cell_m)
    }
    fn to_m(&self, (x, y): Point) -> [f64; 2] {
        [(self.height - y) * self.cell_m, x * self.cell_m]
    }
}

/// Runs `f` with the episode's current as a [`Flow`] in cells (speed through the water the
/// vessel's `U`).
fn with_flow<R>(u: &Usv, f: impl FnOnce(&Flow<'_>, &Frame) -> R) -> R {
    let frame = Frame::of(u);
    let field = u.current_field();
    let cell_m = frame.cell_m;
    let current = |(x, y): Point| {
        let (vn, ve) = field.at((frame.height - y) * cell_m, x * cell_m);
        (ve / cell_m, -vn / cell_m)
    };
    let flow = Flow {
        speed: u.params().vessel.speed / cell_m,
        current: &current,
        max_current: field.max_speed() / cell_m,
    };
    f(&flow, &frame)
}

/// The least-time route from the vessel's position to the goal's centre in the episode's
/// current, keeping `clearance_m` from land (0: the any-angle reference's land rules);
/// `None` when no route makes way there.
pub fn least_time(u: &Usv, clearance_m: f64) -> Option<LeastTime> {
    with_flow(u, |flow, frame| {
        let cell_m = frame.cell_m;
        let (start, goal) = (frame.to_cells(u.position_m()), frame.to_cells(u.goal_m()));
        let route = least_time::least_time_route(u.map(), start, goal, *flow, clearance_m / cell_m)?;
        let radius = u.params().goal_radius_m / cell_m;
        let time_s = least_time::time_to_circle(flow, &route.waypoints, goal, radius)?;
        Some(LeastTime {
            time_s,
            time_to_centre_s: route.time_s,
            length_m: route.length * cell_m,
            path_m: route.waypoints.iter().map(|&p| frame.to_m(p)).collect(),
        })
    })
}

/// The time to sail the polyline `points_m` (north, east; m) in the episode's current, s;
/// `None` where a leg is impassable.
pub fn time_along(u: &Usv, points_m: &[(f64, f64)]) -> Option<f64> {
    with_flow(u, |flow, frame| {
        let cells: Vec<Point> = points_m.iter().map(|&p| frame.to_cells(p)).collect();
        flow.route_time(&cells)
    })
}

impl Reference {
    /// The references from the env's state after a reset; the least-time route only with
    /// `least_time` (it costs a search in the current, where the any-angle path does not).
    pub fn of(u: &Usv, with_least_time: bool) -> Self {
        let frame = Frame::of(u);
        let (s, g) = (frame.to_cells(u.position_m()), frame.to_cells(u.goal_m()));
        let (shortest_length_m, shortest_path_m) = match any_angle::shortest_path_points(u.map(), s, g) {
            Some(p) => (
                p.length * frame.cell_m,
                p.waypoints.iter().map(|&w| frame.to_m(w)).collect(),
            ),
            None => (f64::NAN, Vec::new()),
        };
        Reference {
            shortest_length_m,
            shortest_path_m,
            least_time: if with_least_time { least_time(u, 0.0) } else { None },
        }
    }
}

/// The vessel's point of a track.
fn track_point(u: &Usv) -> TrackPoint {
    let (north, east) = u.position_m();
    let y = u.yaw();
    TrackPoint {
        north,
        east,
        psi: y.psi,
        delta: y.delta,
    }
}

/// One sample per decision of every target present, for the traffic report.
fn push_samples(u: &Usv, samples: &mut [Vec<Sample>]) {
    for (list, t) in samples.iter_mut().zip(u.targets()).filter(|(_, t)| t.present()) {
        list.push(Sample {
            time_s: u.time_s(),
            own: u.own_state(),
            own_heading: u.yaw().psi,
            target: t.state,
        });
    }
}

/// Why an episode ended, as a path file says it.
fn end_reason(end: Status) -> EndReason {
    match end {
        Status::Goal => EndReason::Goal,
        Status::Collision => EndReason::Collision,
        Status::LeftChart => EndReason::LeftChart,
        Status::TargetCollision => EndReason::TargetCollision,
        Status::Running => EndReason::StepLimit,
    }
}

/// Rolls `policy` out from the env's state after a reset (the caller resets and may place
/// the vessel), until the episode ends.
pub fn rollout(
    env: &mut TimeLimit<Usv>,
    planner: &str,
    reference: &Reference,
    policy: &mut dyn FnMut(&Usv, &[f32]) -> usize,
) -> VesselPath {
    let start = env.inner().position_m();
    let goal = env.inner().goal_m();
    let mut trajectory = vec![track_point(env.inner())];
    let mut samples = vec![Vec::new(); env.inner().targets().len()];
    push_samples(env.inner(), &mut samples);
    let mut observation = env.observation().to_vec();
    // The search plans on a shadow env of its own, which a vetoed command would leave
    // behind; it looks ahead itself.
    let shield = env.inner().params().shield.filter(|_| planner != "search");
    let planner = match shield {
        Some(s) if s.oracle => format!("{planner}+oracle-shield"),
        Some(_) => format!("{planner}+shield"),
        None => planner.to_string(),
    };
    let (mut interventions, mut infeasible) = (0, Vec::new());
    // Every policy here gives a rudder command (a relative model's is mapped by
    // `plan_learned`), and so does the shield: the env steps them as such for the rollout.
    let action_space = env.inner().params().action;
    env.inner_mut().set_action_space(ActionSpace::Rudder);
    let end = loop {
        let action = policy(env.inner(), &observation);
        let action = match &shield {
            Some(s) => {
                let verdict = super::shield::Shield(s).filter(env, action);
                interventions += usize::from(verdict.intervened);
                infeasible.extend(verdict.infeasible);
                verdict.action
            }
            None => action,
        };
        let step = env.step(action);
        let (terminated, truncated) = (step.terminated, step.truncated);
        observation.copy_from_slice(step.observation);
        trajectory.push(track_point(env.inner()));
        push_samples(env.inner(), &mut samples);
        if terminated {
            break env.inner().status();
        }
        if truncated {
            break Status::Running;
        }
    };
    env.inner_mut().set_action_space(action_space);
    let u = env.inner();
    // Over the substeps: the chords between decision points would cut each turn's corners.
    let length_m = u.sailed_m();
    let Reference {
        shortest_length_m,
        shortest_path_m,
        least_time,
    } = reference.clone();
    let reached_goal = end == Status::Goal;
    VesselPath {
        planner,
        env: EnvName::Usv,
        reached_goal,
        end_reason: end_reason(end),
        track: VesselTrack {
            trajectory,
            length_m,
            time_s: u.time_s(),
            shortest_length_m,
            shortest_path_m,
            length_ratio: (reached_goal && shortest_length_m > 0.0).then(|| length_m / shortest_length_m),
            time_ratio: least_time
                .as_ref()
                .filter(|l| reached_goal && l.time_s > 0.0)
                .map(|l| u.time_s() / l.time_s),
            least_time_s: least_time.as_ref().map(|l| l.time_s),
            least_time_path_m: least_time.map_or_else(Vec::new, |l| l.path_m),
            start_m: [start.0, start.1],
            goal_m: [goal.0, goal.1],
            traffic: u
                .params()
                .traffic
                .as_ref()
                .filter(|_| !samples.is_empty())
                .map(|t| report(&samples, &t.colregs)),
            shield_interventions: shield.map(|_| interventions),
            shield_infeasible: infeasible,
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
            Status::Collision | Status::LeftChart | Status::TargetCollision => -1e6,
            Status::Running if depth == 1 || over => -e.inner().distance_to_goal_cells(),
            Status::Running => best_sequence(&e, depth - 1).0,
        };
        if s > best.0 {
            best = (s, a);
        }
    }
    best
}

/// The greedy policy of a Q-network, or of an ensemble of them (the argmax of the members'
/// summed Q-values, in member order: the mean's argmax; a quantile head's Q-value is its
/// quantiles' mean, so this is also the argmax of the mean quantiles), from the env's
/// current state.
pub fn plan_learned(env: &mut TimeLimit<Usv>, reference: &Reference, models: &[(QNetwork, Vec<f32>)]) -> VesselPath {
    assert!(!models.is_empty(), "an ensemble has a member");
    let mut ws: Vec<_> = models.iter().map(|(net, _)| net.workspace(1)).collect();
    let mut sum = Vec::with_capacity(models[0].0.spec().outputs);
    let relative = env.inner().params().action == ActionSpace::Relative;
    rollout(env, "learned", reference, &mut |u, obs| {
        let a = nn::ensemble_argmax(models, obs, &mut ws, &mut sum);
        if relative { u.relative_rudder(a) } else { a }
    })
}

/// The any-angle route LOS tracks, `(north, east)` m: the path with `gains.clearance_m`,
/// or the exact path where none keeps it; `None` when the goal cannot be reached.
fn route_waypoints(u: &Usv, gains: LosGains) -> Option<Vec<(f64, f64)>> {
    let frame = Frame::of(u);
    let (s, g) = (frame.to_cells(u.position_m()), frame.to_cells(u.goal_m()));
    let path = any_angle::path_with_clearance(u.map(), s, g, gains.clearance_m / frame.cell_m)
        .or_else(|| any_angle::shortest_path_points(u.map(), s, g))?;
    Some(path.waypoints.iter().map(|&w| frame.to_m(w).into()).collect())
}

/// LOS guidance from the env's current state along the path with clearance (or the exact
/// path where no path keeps the clearance); `None` when the goal cannot be reached at all.
pub fn plan_los(env: &mut TimeLimit<Usv>, reference: &Reference, gains: LosGains) -> Option<VesselPath> {
    let mut planner = Los::new(gains, route_waypoints(env.inner(), gains)?);
    Some(rollout(env, "los", reference, &mut |u, _| planner.act(u)))
}

/// Velocity obstacles with COLREG constraints ([`super::vo`]) from the env's current state,
/// tracking the same route as [`plan_los`] with the same gains; `None` as it.
pub fn plan_vo(env: &mut TimeLimit<Usv>, reference: &Reference, gains: LosGains) -> Option<VesselPath> {
    let u = env.inner();
    let waypoints = route_waypoints(u, gains)?;
    let rules = u.params().traffic.as_ref().map(|t| t.colregs).unwrap_or_default();
    let mut planner = super::vo::Vo::new(Los::new(gains, waypoints), super::vo::VoParams::default_for(u), rules);
    Some(rollout(env, "vo", reference, &mut |u, _| planner.act(u)))
}

/// How much time a vertex of the least-time route may save and still be dropped from the
/// route the least-time planner tracks.
const SIMPLIFY: f64 = 0.002;

/// LOS guidance, with the same controller and gains, along the least-time route in the
/// episode's current, kept `gains.clearance_m` from land (or the route with none where no
/// route keeps it); `None` when no route makes way to the goal.
pub fn plan_least_time(env: &mut TimeLimit<Usv>, reference: &Reference, gains: LosGains) -> Option<VesselPath> {
    let u = env.inner();
    let (route, clearance_m) = match least_time(u, gains.clearance_m) {
        Some(r) => (r, gains.clearance_m),
        None => (least_time(u, 0.0)?, 0.0),
    };
    // The route's small bends, each worth under 0.2% of the time, are not worth tracking:
    // a leg of a cell or less leaves LOS no room to settle.
    let waypoints = with_flow(u, |flow, frame| {
        let cells: Vec<Point> = route.path_m.iter().map(|&[n, e]| frame.to_cells((n, e))).collect();
        least_time::simplify(u.map(), &cells, flow, clearance_m / frame.cell_m, SIMPLIFY)
            .into_iter()
            .map(|p| frame.to_m(p).into())
            .collect()
    });
    let mut planner = Los::new(gains, waypoints);
    Some(rollout(env, "least-time", reference, &mut |u, _| planner.act(u)))
}

/// The 3-decision search from the env's current state.
pub fn plan_search(env: &mut TimeLimit<Usv>, reference: &Reference, depth: usize) -> VesselPath {
    let mut shadow = env.clone();
    rollout(env, "search", reference, &mut |_, _| {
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
