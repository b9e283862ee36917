//! The marine navigation env of Lin, McConnell and Englot, "Robust Unmanned Surface Vehicle
//! Navigation with Distributional Reinforcement Learning" (IROS 2023), ported from the
//! authors' code (RobustFieldAutonomyLab/Distributional_RL_Navigation at e77bbbf,
//! `marinenav_env/envs/marinenav_env.py` and `utils/robot.py`) step for step (issue #43).
//!
//! A 50 x 50 m area with Rankine vortex cores and circular obstacles; a robot with a forward
//! speed under linear water resistance and a heading, 9 actions (3 accelerations x 3 turn
//! rates), an 11-beam sonar over a 120-degree sector, and an observation of 26 numbers: the
//! velocity over ground, the goal and each beam's reflection point, all in the robot frame
//! (a beam without a reflection reads (0, 0)). The reset draws from NumPy's legacy
//! `RandomState` in the authors' order ([`super::random_state`]), so a seed gives their
//! scenarios. The authors' code is followed where it is unusual, each place marked "as the
//! authors' code":
//! - every vortex core adds to the current: the check meant to skip a core shadowed by a
//!   nearer one `continue`s its inner loop only;
//! - the collision test takes the obstacle whose centre is nearest and compares with its
//!   radius alone;
//! - a core's bounds check compares `y` with the width (the area is square);
//! - a beam's search stops at the first later obstacle that is not nearer (`break`).
//!
//! The parity test replays the authors' own trajectories
//! (`bench/peers/marinenav/env_reference.json`, written by `env_reference.py` from their code).

use std::f64::consts::PI;

use rand::RngCore;
use serde::{Deserialize, Serialize};

use super::random_state::RandomState;
use super::{Env, Step};
use crate::error::{Error, Result};

/// A vortex core (`Core`): Rankine, with circulation `gamma` (m^2/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Core {
    pub x: f64,
    pub y: f64,
    pub clockwise: bool,
    pub gamma: f64,
}

/// A cylinder obstacle (`Obstacle`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Obstacle {
    pub x: f64,
    pub y: f64,
    pub r: f64,
}

/// The curriculum (`training_schedule.json`): from `timesteps[i]` total steps on, the reset
/// draws `num_cores[i]` cores and `num_obstacles[i]` obstacles with the start and goal at
/// least `min_start_goal_dis[i]` apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// The total steps at which each stage starts (the first at 0).
    pub timesteps: Vec<u64>,
    /// Each stage's vortex cores.
    pub num_cores: Vec<usize>,
    /// Each stage's obstacles.
    pub num_obstacles: Vec<usize>,
    /// Each stage's least start-goal distance, m.
    pub min_start_goal_dis: Vec<f64>,
}

/// Every parameter of the authors' env and robot, their values by default (`env.params`
/// in a config: `configs/marinenav.toml` writes each).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct MarineNavParams {
    /// The area's width, m.
    pub width: f64,
    /// The area's height, m.
    pub height: f64,
    /// A vortex core's radius, m.
    pub core_r: f64,
    /// The largest speed of two currents running into each other between same-sense cores.
    pub v_rel_max: f64,
    /// The largest ratio of a stronger core's speed at another core's edge to the other's own.
    pub p: f64,
    /// A core's speed at its edge, drawn from this range, m/s.
    pub v_range: [f64; 2],
    /// An obstacle's radius, drawn from this range, m.
    pub obs_r_range: [f64; 2],
    /// No core or obstacle within this of the start or the goal, m.
    pub clear_r: f64,
    /// Draw the start and goal at every reset (else `start` and `goal`).
    pub reset_start_and_goal: bool,
    /// The start, m, when not drawn.
    pub start: [f64; 2],
    /// The goal, m, when not drawn.
    pub goal: [f64; 2],
    /// Draw the robot's heading and speed at every reset (else `init_theta`, `init_speed`).
    pub random_reset_state: bool,
    /// The robot's heading at the start, rad, when not drawn.
    pub init_theta: f64,
    /// The robot's speed at the start, m/s, when not drawn.
    pub init_speed: f64,
    /// The goal is reached within this, m.
    pub goal_dis: f64,
    /// The reward of every action.
    pub timestep_penalty: f64,
    /// The reward added on a collision.
    pub collision_penalty: f64,
    /// The reward added at the goal.
    pub goal_reward: f64,
    /// The env's discount (their agents' gamma).
    pub discount: f64,
    /// Vortex cores drawn at a reset (without a schedule).
    pub num_cores: usize,
    /// Obstacles drawn at a reset (without a schedule).
    pub num_obs: usize,
    /// The least start-goal distance of a drawn pair, m (without a schedule).
    pub min_start_goal_dis: f64,
    /// End the episode when the robot leaves the area (the authors' evaluation sets it).
    pub set_boundary: bool,
    /// The curriculum (none: `num_cores`, `num_obs` and `min_start_goal_dis` throughout).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Schedule>,
    /// The robot's time step, s.
    pub dt: f64,
    /// The robot's time steps per action.
    pub n: usize,
    /// The robot's collision distance, m.
    pub robot_r: f64,
    /// The robot's top speed through the water, m/s.
    pub max_speed: f64,
    /// The accelerations, m/s^2 (the actions are their pairs with `w`).
    pub a: [f64; 3],
    /// The turn rates, rad/s.
    pub w: [f64; 3],
    /// The sonar's range, m.
    pub sonar_range: f64,
    /// The sonar's sector, rad.
    pub sonar_angle: f64,
    /// The sonar's beams.
    pub sonar_beams: usize,
}

impl Default for MarineNavParams {
    fn default() -> Self {
        MarineNavParams {
            width: 50.0,
            height: 50.0,
            core_r: 0.5,
            v_rel_max: 1.0,
            p: 0.8,
            v_range: [5.0, 10.0],
            obs_r_range: [1.0, 3.0],
            clear_r: 10.0,
            reset_start_and_goal: true,
            start: [5.0, 5.0],
            goal: [45.0, 45.0],
            random_reset_state: true,
            init_theta: PI / 4.0,
            init_speed: 0.0,
            goal_dis: 2.0,
            timestep_penalty: -1.0,
            collision_penalty: -50.0,
            goal_reward: 100.0,
            discount: 0.99,
            num_cores: 8,
            num_obs: 5,
            min_start_goal_dis: 25.0,
            set_boundary: false,
            schedule: None,
            dt: 0.1,
            n: 10,
            robot_r: 0.8,
            max_speed: 2.0,
            a: [-0.4, 0.0, 0.4],
            w: [-PI / 6.0, 0.0, PI / 6.0],
            sonar_range: 10.0,
            sonar_angle: 2.0 * PI / 3.0,
            sonar_beams: 11,
        }
    }
}

impl MarineNavParams {
    /// `run_experiments.py`'s `exp_setup_5`: start (5, 5), goal (45, 45), the robot still and
    /// heading pi/4, the boundary set, 5 steps per action, and `obstacles` and `cores` drawn.
    pub fn evaluation(obstacles: usize, cores: usize) -> Self {
        MarineNavParams {
            reset_start_and_goal: false,
            random_reset_state: false,
            set_boundary: true,
            obs_r_range: [1.0, 3.0],
            start: [5.0, 5.0],
            goal: [45.0, 45.0],
            n: 5,
            num_obs: obstacles,
            num_cores: cores,
            ..Default::default()
        }
    }

    /// The actions' `(a, w)`, accelerations outer (`compute_actions`).
    pub fn actions(&self) -> Vec<(f64, f64)> {
        self.a
            .iter()
            .flat_map(|&a| self.w.iter().map(move |&w| (a, w)))
            .collect()
    }

    /// The observation's length: velocity, goal and two per beam.
    pub fn observation_len(&self) -> usize {
        4 + 2 * self.sonar_beams
    }
}

/// How a step ended (`info["state"]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarineNavState {
    Normal,
    OutOfBoundary,
    TooLongEpisode,
    Collision,
    ReachGoal,
}

impl MarineNavState {
    /// The authors' `info["state"]`.
    pub fn name(self) -> &'static str {
        match self {
            MarineNavState::Normal => "normal",
            MarineNavState::OutOfBoundary => "out of boundary",
            MarineNavState::TooLongEpisode => "too long episode",
            MarineNavState::Collision => "collision",
            MarineNavState::ReachGoal => "reach goal",
        }
    }
}

/// One step's result.
#[derive(Debug, Clone, PartialEq)]
pub struct MarineNavStep {
    pub observation: Vec<f64>,
    pub reward: f64,
    pub done: bool,
    pub state: MarineNavState,
}

/// The robot's state (`Robot`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    pub x: f64,
    pub y: f64,
    /// Heading, rad in `[0, 2 pi)`.
    pub theta: f64,
    /// Forward speed through the water, m/s.
    pub speed: f64,
    /// Velocity over ground, m/s.
    pub velocity: [f64; 2],
}

/// `np.linalg.norm` of a 2-vector: the square root of its dot with itself (the authors'
/// agents use it too).
pub fn norm(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// The env (`MarineNavEnv`).
#[derive(Debug, Clone)]
pub struct MarineNav {
    pub params: MarineNavParams,
    rd: RandomState,
    pub cores: Vec<Core>,
    pub obstacles: Vec<Obstacle>,
    pub start: [f64; 2],
    pub goal: [f64; 2],
    pub robot: Robot,
    /// The robot's heading and speed at this episode's start.
    pub init_theta: f64,
    pub init_speed: f64,
    actions: Vec<(f64, f64)>,
    /// Water resistance, `max(a) / max_speed` (`compute_k`).
    k: f64,
    beam_angles: Vec<f64>,
    /// Each beam's reflection point and whether it is one (`sonar.reflections`).
    reflections: Vec<(f64, f64, bool)>,
    pub episode_timesteps: u64,
    pub total_timesteps: u64,
}

impl MarineNav {
    /// `MarineNavEnv(seed)` with `params` set before the first reset.
    pub fn new(params: MarineNavParams, seed: u32) -> Self {
        let actions = params.actions();
        let k = params.a.iter().copied().fold(f64::NEG_INFINITY, f64::max) / params.max_speed;
        let phi = params.sonar_angle / (params.sonar_beams as f64 - 1.0);
        let beam_angles = (0..params.sonar_beams)
            .map(|i| -params.sonar_angle / 2.0 + i as f64 * phi)
            .collect();
        MarineNav {
            start: params.start,
            goal: params.goal,
            rd: RandomState::new(seed),
            cores: Vec::new(),
            obstacles: Vec::new(),
            robot: Robot {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
                speed: 0.0,
                velocity: [0.0; 2],
            },
            init_theta: 0.0,
            init_speed: 0.0,
            actions,
            k,
            beam_angles,
            reflections: Vec::new(),
            episode_timesteps: 0,
            total_timesteps: 0,
            params,
        }
    }

    pub fn num_actions(&self) -> usize {
        self.actions.len()
    }

    /// `reset()`: the start and goal, the cores, the obstacles and the robot, drawn in the
    /// authors' order; the first observation.
    pub fn reset(&mut self) -> Vec<f64> {
        let (mut num_cores, mut num_obs, mut min_dis) = (
            self.params.num_cores,
            self.params.num_obs,
            self.params.min_start_goal_dis,
        );
        if let Some(s) = &self.params.schedule {
            // The interval the total steps fall in (`len(diffs[diffs <= 0]) - 1`).
            let idx = s
                .timesteps
                .iter()
                .filter(|&&t| t <= self.total_timesteps)
                .count()
                .max(1)
                - 1;
            (num_cores, num_obs, min_dis) = (s.num_cores[idx], s.num_obstacles[idx], s.min_start_goal_dis[idx]);
            (
                self.params.num_cores,
                self.params.num_obs,
                self.params.min_start_goal_dis,
            ) = (num_cores, num_obs, min_dis);
        }
        self.episode_timesteps = 0;
        self.cores.clear();
        self.obstacles.clear();
        let (w, h) = (self.params.width, self.params.height);
        if self.params.reset_start_and_goal {
            let mut iteration = 500;
            let mut max_dist = 0.0;
            loop {
                let start = self.rd.uniform_each([2.0, 2.0], [w - 2.0, h - 2.0]);
                let goal = self.rd.uniform_each([2.0, 2.0], [w - 2.0, h - 2.0]);
                iteration -= 1;
                let d = norm(goal[0] - start[0], goal[1] - start[1]);
                if d > max_dist {
                    max_dist = d;
                    self.start = start;
                    self.goal = goal;
                }
                if max_dist > min_dis || iteration == 0 {
                    break;
                }
            }
        }
        if num_cores > 0 {
            let mut iteration = 500;
            loop {
                let center = self.rd.uniform_each([0.0, 0.0], [w, h]);
                let clockwise = self.rd.binomial(1, 0.5) == 1;
                let v_edge = self.rd.uniform(self.params.v_range[0], self.params.v_range[1]);
                let gamma = 2.0 * PI * self.params.core_r * v_edge;
                let core = Core {
                    x: center[0],
                    y: center[1],
                    clockwise,
                    gamma,
                };
                iteration -= 1;
                if self.check_core(&core) {
                    self.cores.push(core);
                    num_cores -= 1;
                }
                if iteration == 0 || num_cores == 0 {
                    break;
                }
            }
        }
        if num_obs > 0 {
            let mut iteration = 500;
            loop {
                let center = self.rd.uniform_each([5.0, 5.0], [w - 5.0, h - 5.0]);
                let r = self.rd.uniform(self.params.obs_r_range[0], self.params.obs_r_range[1]);
                let obs = Obstacle {
                    x: center[0],
                    y: center[1],
                    r,
                };
                iteration -= 1;
                if self.check_obstacle(&obs) {
                    self.obstacles.push(obs);
                    num_obs -= 1;
                }
                if iteration == 0 || num_obs == 0 {
                    break;
                }
            }
        }
        // reset_robot()
        if self.params.random_reset_state {
            self.init_theta = self.rd.uniform(0.0, 2.0 * PI);
            self.init_speed = self.rd.uniform(0.0, self.params.max_speed);
        } else {
            self.init_theta = self.params.init_theta;
            self.init_speed = self.params.init_speed;
        }
        let current = self.velocity_at(self.start[0], self.start[1]);
        self.robot.x = self.start[0];
        self.robot.y = self.start[1];
        self.robot.theta = self.init_theta;
        self.robot.speed = self.init_speed;
        self.update_velocity(current);
        self.observation()
    }

    /// `step(action)`.
    pub fn step(&mut self, action: usize) -> MarineNavStep {
        let before = self.dist_to_goal();
        for _ in 0..self.params.n {
            let current = self.velocity_at(self.robot.x, self.robot.y);
            self.update_state(action, current);
        }
        let after = self.dist_to_goal();
        let observation = self.observation();
        let mut reward = self.params.timestep_penalty;
        reward += before - after;
        let state = if self.params.set_boundary && self.out_of_boundary() {
            MarineNavState::OutOfBoundary
        } else if self.episode_timesteps >= 1000 {
            MarineNavState::TooLongEpisode
        } else if self.check_collision() {
            reward += self.params.collision_penalty;
            MarineNavState::Collision
        } else if self.check_reach_goal() {
            reward += self.params.goal_reward;
            MarineNavState::ReachGoal
        } else {
            MarineNavState::Normal
        };
        self.episode_timesteps += 1;
        self.total_timesteps += 1;
        MarineNavStep {
            observation,
            reward,
            done: state != MarineNavState::Normal,
            state,
        }
    }

    fn out_of_boundary(&self) -> bool {
        let (x, y) = (self.robot.x, self.robot.y);
        x < 0.0 || x > self.params.width || y < 0.0 || y > self.params.height
    }

    fn dist_to_goal(&self) -> f64 {
        norm(self.goal[0] - self.robot.x, self.goal[1] - self.robot.y)
    }

    /// As the authors' code: the obstacle with the nearest centre, against its radius alone.
    fn check_collision(&self) -> bool {
        let nearest = self.obstacles.iter().min_by(|a, b| {
            let da = norm(a.x - self.robot.x, a.y - self.robot.y);
            let db = norm(b.x - self.robot.x, b.y - self.robot.y);
            da.total_cmp(&db)
        });
        nearest.is_some_and(|o| norm(o.x - self.robot.x, o.y - self.robot.y) <= o.r + self.params.robot_r)
    }

    fn check_reach_goal(&self) -> bool {
        norm(self.robot.x - self.goal[0], self.robot.y - self.goal[1]) <= self.params.goal_dis
    }

    fn check_core(&self, core_j: &Core) -> bool {
        let (r, w) = (self.params.core_r, self.params.width);
        if core_j.x - r < 0.0 || core_j.x + r > w {
            return false;
        }
        // As the authors' code: y against the width.
        if core_j.y - r < 0.0 || core_j.y + r > w {
            return false;
        }
        if norm(core_j.x - self.start[0], core_j.y - self.start[1]) < r + self.params.clear_r {
            return false;
        }
        if norm(core_j.x - self.goal[0], core_j.y - self.goal[1]) < r + self.params.clear_r {
            return false;
        }
        for core_i in &self.cores {
            let (dx, dy) = (core_i.x - core_j.x, core_i.y - core_j.y);
            let dis = (dx * dx + dy * dy).sqrt();
            if core_i.clockwise == core_j.clockwise {
                // Same sense: the currents run into each other between them.
                let boundary_i = core_i.gamma / (2.0 * PI * self.params.v_rel_max);
                let boundary_j = core_j.gamma / (2.0 * PI * self.params.v_rel_max);
                if dis < boundary_i + boundary_j {
                    return false;
                }
            } else {
                // Opposite senses: the stronger one's speed at the other's edge.
                let gamma_l = core_i.gamma.max(core_j.gamma);
                let gamma_s = core_i.gamma.min(core_j.gamma);
                let v_1 = gamma_l / (2.0 * PI * (dis - 2.0 * r));
                let v_2 = gamma_s / (2.0 * PI * r);
                if v_1 > self.params.p * v_2 {
                    return false;
                }
            }
        }
        true
    }

    fn check_obstacle(&self, obs: &Obstacle) -> bool {
        let p = &self.params;
        if obs.x - obs.r < 0.0 || obs.x + obs.r > p.width {
            return false;
        }
        if obs.y - obs.r < 0.0 || obs.y + obs.r > p.height {
            return false;
        }
        if norm(obs.x - self.start[0], obs.y - self.start[1]) < obs.r + p.clear_r {
            return false;
        }
        if norm(obs.x - self.goal[0], obs.y - self.goal[1]) < obs.r + p.clear_r {
            return false;
        }
        for core in &self.cores {
            let (dx, dy) = (core.x - obs.x, core.y - obs.y);
            if (dx * dx + dy * dy).sqrt() <= p.core_r + obs.r {
                return false;
            }
        }
        for o in &self.obstacles {
            let (dx, dy) = (o.x - obs.x, o.y - obs.y);
            if (dx * dx + dy * dy).sqrt() <= o.r + obs.r {
                return false;
            }
        }
        true
    }

    /// The current at `(x, y)` (`get_velocity`): each core's Rankine tangential speed, summed
    /// nearest first (as the authors' code, every core counts; see the module's notes).
    pub fn velocity_at(&self, x: f64, y: f64) -> [f64; 2] {
        if self.cores.is_empty() {
            return [0.0; 2];
        }
        let mut order: Vec<(f64, usize)> = self
            .cores
            .iter()
            .enumerate()
            .map(|(i, c)| (norm(c.x - x, c.y - y), i))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut v = [0.0; 2];
        for (_, i) in order {
            let core = self.cores[i];
            let (rx, ry) = (core.x - x, core.y - y);
            let dis = norm(rx, ry);
            let (ux, uy) = (rx / dis, ry / dis);
            // [[0, -1], [1, 0]] or [[0, 1], [-1, 0]] times the radial unit vector.
            let tangent = if core.clockwise { [-uy, ux] } else { [uy, -ux] };
            let speed = self.compute_speed(core.gamma, dis);
            v[0] += tangent[0] * speed;
            v[1] += tangent[1] * speed;
        }
        v
    }

    /// A Rankine vortex's tangential speed at `d` from its centre (`compute_speed`).
    fn compute_speed(&self, gamma: f64, d: f64) -> f64 {
        let r = self.params.core_r;
        if d <= r {
            gamma / (2.0 * PI * r * r) * d
        } else {
            gamma / (2.0 * PI * d)
        }
    }

    fn update_velocity(&mut self, current: [f64; 2]) {
        let (s, c) = self.robot.theta.sin_cos();
        self.robot.velocity = [self.robot.speed * c + current[0], self.robot.speed * s + current[1]];
    }

    /// One time step of `dt` (`update_state`): moved on the velocity over ground, then the
    /// speed under the acceleration less the water's resistance, clipped, then the heading.
    fn update_state(&mut self, action: usize, current: [f64; 2]) {
        self.update_velocity(current);
        let dt = self.params.dt;
        self.robot.x += self.robot.velocity[0] * dt;
        self.robot.y += self.robot.velocity[1] * dt;
        let (a, w) = self.actions[action];
        self.robot.speed += (a - self.k * self.robot.speed) * dt;
        self.robot.speed = self.robot.speed.clamp(0.0, self.params.max_speed);
        self.robot.theta += w * dt;
        while self.robot.theta < 0.0 {
            self.robot.theta += 2.0 * PI;
        }
        while self.robot.theta >= 2.0 * PI {
            self.robot.theta -= 2.0 * PI;
        }
    }

    /// `sonar_reflection`: each beam's nearest reflection within range, else a virtual point
    /// twice the range out, marked as none.
    fn sonar_reflection(&mut self) {
        self.reflections.clear();
        let (x0, y0) = (self.robot.x, self.robot.y);
        let range = self.params.sonar_range;
        for &rel in &self.beam_angles {
            let angle = self.robot.theta + rel;
            let vertical = (angle - PI / 2.0).abs() < 1e-3 || (angle - 3.0 * PI / 2.0).abs() < 1e-3;
            let virtual_point = if vertical {
                let d = if (angle - PI / 2.0).abs() < 1e-3 { 2.0 } else { -2.0 };
                (x0, y0 + d * range)
            } else {
                let d = 2.0;
                (x0 + d * range * angle.cos(), y0 + d * range * angle.sin())
            };
            self.reflections.push((virtual_point.0, virtual_point.1, false));
            let mut reflection_dist = f64::INFINITY;
            for obs in &self.obstacles {
                let (x1, y1, x2, y2);
                if vertical {
                    let m = obs.r * obs.r - (x0 - obs.x) * (x0 - obs.x);
                    if m < 0.0 {
                        continue;
                    }
                    (x1, x2) = (x0, x0);
                    (y1, y2) = (obs.y - m.sqrt(), obs.y + m.sqrt());
                } else {
                    let k = angle.tan();
                    let a = 1.0 + k * k;
                    let t = y0 - k * x0 - obs.y;
                    let b = 2.0 * k * t - 2.0 * obs.x;
                    let c = obs.x * obs.x + t * t - obs.r * obs.r;
                    let delta = b * b - 4.0 * a * c;
                    if delta < 0.0 {
                        continue;
                    }
                    x1 = (-b - delta.sqrt()) / (2.0 * a);
                    x2 = (-b + delta.sqrt()) / (2.0 * a);
                    y1 = y0 + k * (x1 - x0);
                    y2 = y0 + k * (x2 - x0);
                }
                let v1 = (x1 - x0, y1 - y0);
                let v2 = (x2 - x0, y2 - y0);
                let v = if norm(v1.0, v1.1) < norm(v2.0, v2.1) { v1 } else { v2 };
                let dist = norm(v.0, v.1);
                if dist > range {
                    continue;
                }
                if v.0 * angle.cos() + v.1 * angle.sin() < 0.0 {
                    continue;
                }
                // As the authors' code: a later obstacle no nearer ends the beam's search.
                if self.reflections.last().is_some_and(|r| r.2) && dist >= reflection_dist {
                    break;
                }
                reflection_dist = dist;
                *self.reflections.last_mut().expect("pushed above") = (v.0 + x0, v.1 + y0, true);
            }
        }
    }

    /// `get_observation()`: the velocity over ground, the goal and the beams' reflection
    /// points, in the robot frame (`R_rw = R_wr^T`, `t_rw = -R_rw t_wr`).
    pub fn observation(&mut self) -> Vec<f64> {
        self.sonar_reflection();
        let (s, c) = self.robot.theta.sin_cos();
        let (x, y) = (self.robot.x, self.robot.y);
        let t = (-c * x + -s * y, s * x + -c * y);
        let to_robot = |px: f64, py: f64| (c * px + s * py + t.0, -s * px + c * py + t.1);
        let v = self.robot.velocity;
        let mut obs = vec![c * v[0] + s * v[1], -s * v[0] + c * v[1]];
        let g = to_robot(self.goal[0], self.goal[1]);
        obs.extend([g.0, g.1]);
        for &(px, py, real) in &self.reflections {
            if real {
                let p = to_robot(px, py);
                obs.extend([p.0, p.1]);
            } else {
                obs.extend([0.0, 0.0]);
            }
        }
        obs
    }
}

impl MarineNavParams {
    /// Refuses values the env cannot run with, naming the key (`env.params.<key>`).
    pub fn check(&self) -> Result<()> {
        let bad = |key: &str, what: String, help: &str| -> Result<()> {
            Err(Error::invalid(format!("env.params.{key}: {what}"), help))
        };
        let positive = [
            ("width", self.width),
            ("height", self.height),
            ("core_r", self.core_r),
            ("v_rel_max", self.v_rel_max),
            ("dt", self.dt),
            ("max_speed", self.max_speed),
            ("sonar_range", self.sonar_range),
            ("sonar_angle", self.sonar_angle),
            ("goal_dis", self.goal_dis),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, format!("{v} is not a positive number"), "give a positive number");
            }
        }
        for (key, [lo, hi]) in [("v_range", self.v_range), ("obs_r_range", self.obs_r_range)] {
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
                return bad(
                    key,
                    format!("[{lo}, {hi}] is not an interval of non-negative numbers"),
                    "give [low, high] with 0 <= low <= high",
                );
            }
        }
        if self.n == 0 {
            return bad(
                "n",
                "0 steps per action".into(),
                "give at least 1 (the authors' 10, or 5 in their evaluation)",
            );
        }
        if self.sonar_beams < 2 {
            return bad(
                "sonar_beams",
                format!("{} beams", self.sonar_beams),
                "give at least 2 (the authors' 11)",
            );
        }
        if !self.a.iter().any(|&a| a > 0.0) {
            return bad(
                "a",
                format!(
                    "{:?} has no positive acceleration, which sets the water resistance (max a / max_speed)",
                    self.a
                ),
                "give e.g. [-0.4, 0.0, 0.4]",
            );
        }
        if let Some(s) = &self.schedule {
            let n = s.timesteps.len();
            if n == 0 || s.num_cores.len() != n || s.num_obstacles.len() != n || s.min_start_goal_dis.len() != n {
                return bad("schedule", "timesteps, num_cores, num_obstacles and min_start_goal_dis must be lists of one length, at least 1".into(), "e.g. timesteps = [0, 1000000, 2000000], num_cores = [4, 6, 8], num_obstacles = [6, 8, 10], min_start_goal_dis = [30.0, 35.0, 40.0]");
            }
            if s.timesteps[0] != 0 || s.timesteps.windows(2).any(|w| w[0] >= w[1]) {
                return bad(
                    "schedule.timesteps",
                    format!("{:?} does not start at 0 and rise", s.timesteps),
                    "start at 0, each switch after the last",
                );
            }
        }
        Ok(())
    }
}

/// The numbers [`MarineNavGym`]'s carry holds.
const CARRY_LEN: usize = 2;

/// The env behind Gymnasium's interface ([`Env`]): what `train --env marinenav` and
/// `ipd3qn/MarineNav-v0` run. The observation is the authors' 26 numbers as f32, the reward
/// theirs; "collision", "reach goal" and "out of boundary" end the episode as terminated,
/// "too long episode" (1,000 actions) as truncated. Each reset seeds the authors'
/// `RandomState` from the caller's rng, so that a run is reproducible from its seed while
/// each episode draws its scenario as their reset does. The curriculum reads the steps taken
/// over all episodes, which [`Env::carry`] keeps across a resume.
///
/// With `validation` settings `(obstacles, cores)`, every reset is instead the authors'
/// evaluation setup ([`MarineNavParams::evaluation`]) at the next setting in turn: the
/// episodes a run picks its best model on, drawn from seeds no bench uses.
#[derive(Debug, Clone)]
pub struct MarineNavGym {
    env: MarineNav,
    validation: Vec<(usize, usize)>,
    /// Validation resets so far.
    resets: u64,
    observation: Vec<f32>,
    score: f64,
    /// `info["state"]` after the last step.
    pub last_state: MarineNavState,
}

impl MarineNavGym {
    pub fn new(params: MarineNavParams) -> Result<Self> {
        params.check()?;
        let observation = vec![0.0; params.observation_len()];
        Ok(MarineNavGym {
            env: MarineNav::new(params, 0),
            validation: Vec::new(),
            resets: 0,
            observation,
            score: 0.0,
            last_state: MarineNavState::Normal,
        })
    }

    /// The authors' evaluation setup at each of `settings` in turn.
    pub fn validation(settings: &[(usize, usize)]) -> Result<Self> {
        let Some(&(o, c)) = settings.first() else {
            return Err(Error::invalid(
                "env.validation_settings is empty",
                "give at least one [obstacles, cores], e.g. [[10, 8]]",
            ));
        };
        let mut gym = Self::new(MarineNavParams::evaluation(o, c))?;
        gym.validation = settings.to_vec();
        Ok(gym)
    }

    pub fn inner(&self) -> &MarineNav {
        &self.env
    }

    fn set_observation(&mut self, obs: &[f64]) {
        for (o, &v) in self.observation.iter_mut().zip(obs) {
            *o = v as f32;
        }
    }
}

impl Env for MarineNavGym {
    fn observation_dim(&self) -> usize {
        self.observation.len()
    }

    fn num_actions(&self) -> usize {
        self.env.num_actions()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        if !self.validation.is_empty() {
            let (o, c) = self.validation[(self.resets % self.validation.len() as u64) as usize];
            self.env.params = MarineNavParams::evaluation(o, c);
            self.resets += 1;
        }
        self.env.rd = RandomState::new(rng.next_u32());
        let obs = self.env.reset();
        self.set_observation(&obs);
        self.score = 0.0;
        self.last_state = MarineNavState::Normal;
        &self.observation
    }

    fn step(&mut self, action: usize) -> Step<'_> {
        assert!(action < self.num_actions(), "action {action} of {}", self.num_actions());
        let s = self.env.step(action);
        self.set_observation(&s.observation);
        self.score += s.reward;
        self.last_state = s.state;
        Step {
            observation: &self.observation,
            reward: s.reward,
            terminated: matches!(
                s.state,
                MarineNavState::Collision | MarineNavState::ReachGoal | MarineNavState::OutOfBoundary
            ),
            truncated: s.state == MarineNavState::TooLongEpisode,
        }
    }

    fn observation(&self) -> &[f32] {
        &self.observation
    }

    /// The return so far (the authors' undiscounted reward sum).
    fn score(&self) -> f64 {
        self.score
    }

    /// `[x, y, theta, speed, vx, vy]`: the robot (the scenario is the reset's).
    fn state(&self) -> Vec<f64> {
        let r = &self.env.robot;
        vec![r.x, r.y, r.theta, r.speed, r.velocity[0], r.velocity[1]]
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        super::check_arity("marinenav", state, 6)?;
        let r = &mut self.env.robot;
        (r.x, r.y, r.theta, r.speed, r.velocity) = (state[0], state[1], state[2], state[3], [state[4], state[5]]);
        let obs = self.env.observation();
        self.set_observation(&obs);
        Ok(())
    }

    /// The steps taken over all episodes (the curriculum's clock) and the validation resets.
    fn carry(&self) -> Vec<u64> {
        vec![self.env.total_timesteps, self.resets]
    }

    fn restore_carry(&mut self, carry: &[u64]) -> Result<()> {
        let &[total, resets] = carry else {
            return Err(Error::invalid(
                format!("the checkpoint carries {carry:?}; the marinenav env carries {CARRY_LEN} numbers"),
                "resume from the checkpoint's own directory; do not edit its plan",
            ));
        };
        (self.env.total_timesteps, self.resets) = (total, resets);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference() -> serde_json::Value {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../bench/peers/marinenav/env_reference.json"
        );
        serde_json::from_str(&std::fs::read_to_string(path).expect("env_reference.json")).unwrap()
    }

    fn floats(v: &serde_json::Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    }

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
    }

    /// The authors' own trajectories, replayed: for each of their three settings (their
    /// evaluation at seed 15 with 10 obstacles and 8 cores and with 6 and 4, and the env's
    /// training defaults at seed 3), four episodes in a row on one env, each reset's
    /// scenario (start, goal, cores, obstacles, start state) and first observation, and
    /// every step's observation, reward, end and `info["state"]`, to 1e-9.
    #[test]
    fn the_port_replays_the_authors_trajectories() {
        let r = reference();
        let mut steps_checked = 0;
        let mut ends = std::collections::BTreeSet::new();
        for setting in r["settings"].as_array().unwrap() {
            let name = setting["name"].as_str().unwrap();
            let params = match setting["setup"].as_array() {
                Some(s) => {
                    MarineNavParams::evaluation(s[0].as_u64().unwrap() as usize, s[1].as_u64().unwrap() as usize)
                }
                None => MarineNavParams::default(),
            };
            let mut env = MarineNav::new(params, setting["seed"].as_u64().unwrap() as u32);
            for (k, ep) in setting["episodes"].as_array().unwrap().iter().enumerate() {
                let first = env.reset();
                let sc = &ep["scenario"];
                assert_eq!(env.start.to_vec(), floats(&sc["start"]), "{name} {k}: start");
                assert_eq!(env.goal.to_vec(), floats(&sc["goal"]), "{name} {k}: goal");
                let cores: Vec<f64> = env.cores.iter().flat_map(|c| [c.x, c.y]).collect();
                let want: Vec<f64> = sc["cores"].as_array().unwrap().iter().flat_map(floats).collect();
                assert_eq!(cores, want, "{name} {k}: cores");
                let cw: Vec<u64> = env.cores.iter().map(|c| c.clockwise as u64).collect();
                let want: Vec<u64> = sc["clockwise"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap())
                    .collect();
                assert_eq!(cw, want, "{name} {k}: senses");
                let gamma: Vec<f64> = env.cores.iter().map(|c| c.gamma).collect();
                assert!(close(&gamma, &floats(&sc["gamma"]), 1e-12), "{name} {k}: circulations");
                let obstacles: Vec<f64> = env.obstacles.iter().flat_map(|o| [o.x, o.y, o.r]).collect();
                let want: Vec<f64> = sc["obstacles"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .zip(sc["radii"].as_array().unwrap())
                    .flat_map(|(p, r)| [floats(p)[0], floats(p)[1], r.as_f64().unwrap()])
                    .collect();
                assert_eq!(obstacles, want, "{name} {k}: obstacles");
                assert_eq!(
                    (env.init_theta, env.init_speed),
                    (sc["init_theta"].as_f64().unwrap(), sc["init_speed"].as_f64().unwrap()),
                    "{name} {k}: start state"
                );
                assert!(
                    close(&first, &floats(&ep["first_obs"]), 1e-9),
                    "{name} {k}: first observation"
                );
                for (j, step) in ep["steps"].as_array().unwrap().iter().enumerate() {
                    let s = env.step(step["action"].as_u64().unwrap() as usize);
                    let at = format!("{name} episode {k} step {j}");
                    assert!(
                        close(&s.observation, &floats(&step["obs"]), 1e-9),
                        "{at}: {:?} against {}",
                        s.observation,
                        step["obs"]
                    );
                    let reward = step["reward"].as_f64().unwrap();
                    assert!(
                        (s.reward - reward).abs() <= 1e-9 * (1.0 + reward.abs()),
                        "{at}: reward {} against {reward}",
                        s.reward
                    );
                    assert_eq!(s.done, step["done"].as_bool().unwrap(), "{at}");
                    assert_eq!(s.state.name(), step["state"].as_str().unwrap(), "{at}");
                    ends.insert(s.state.name());
                    steps_checked += 1;
                }
            }
        }
        assert!(steps_checked > 1000, "{steps_checked}");
        // The reference reaches every end but the time limit: collision, goal, boundary, and
        // episodes cut at 150 steps (normal).
        assert_eq!(ends.len(), 4, "{ends:?}");
    }

    /// A Rankine core's current by hand: inside the core it grows linearly, outside it falls
    /// as 1/d; clockwise turns the radial unit vector by +90 degrees as the authors' matrix.
    #[test]
    fn a_single_core_gives_the_rankine_speed() {
        let mut env = MarineNav::new(MarineNavParams::default(), 0);
        let gamma = 2.0 * PI * 0.5 * 6.0;
        env.cores = vec![Core {
            x: 10.0,
            y: 10.0,
            clockwise: true,
            gamma,
        }];
        // 3 m east of the core: the radial vector (to the core) points west.
        let v = env.velocity_at(13.0, 10.0);
        let speed = gamma / (2.0 * PI * 3.0);
        assert!((v[0] - 0.0).abs() < 1e-12 && (v[1] - (-speed)).abs() < 1e-12, "{v:?}");
        // Inside the core, 0.25 m off: speed Gamma d / (2 pi r^2).
        let v = env.velocity_at(10.25, 10.0);
        assert!((v[1] + gamma * 0.25 / (2.0 * PI * 0.25)).abs() < 1e-12, "{v:?}");
    }
}
