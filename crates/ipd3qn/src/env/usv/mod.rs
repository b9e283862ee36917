//! `usv`: a vessel with Nomoto steering on a sea chart, under currents, seeing the chart
//! through range beams. The paper's own next step ("IPD3QN ... uses USV as a mass point ...
//! constructing the USV's motion model in the complex sea area ... [is] the focus of the next
//! step", Sec. 5), with discrete rudder commands so that the six algorithms apply unchanged.
//!
//! The parts are apart, so that the physics can be read without the reward:
//! [`vessel`] (Nomoto yaw and the rudder, closed forms), [`current`] (the water's velocity
//! anywhere), [`sensors`] (ray traversal over the chart), and this file (the `Env`:
//! observation, reward, ends).
//!
//! **Frame.** Metres in the marine NED convention: `north` and `east` from the chart's
//! south-west corner, so the chart spans `north` in `[0, H cell_m]` and `east` in
//! `[0, W cell_m]`, row 0 being its north edge; the heading `psi` is from north, clockwise.
//! Ground velocity is `U (cos psi, sin psi)` plus the current at the vessel's position.
//!
//! **A decision** holds one rudder command for `decision_s` seconds, in `substeps` equal
//! substeps (at least 4, and enough that the vessel moves at most a quarter of a cell in
//! one). The yaw is integrated exactly ([`vessel::advance`]); the position by composite
//! Simpson over the closed-form heading for the vessel's own velocity (4 intervals a
//! substep), and at the substep's midpoint for the current. Each substep's chord is
//! traversed cell by cell, so a collision or the goal is found wherever it happens along
//! it, and no step tunnels through a reef's corner.

pub mod ais;
pub mod current;
pub mod current_file;
pub mod sensors;
pub mod traffic;
pub mod vessel;

use std::sync::Arc;

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

use self::current::{CurrentConfig, CurrentField};
use self::vessel::{Vessel, Yaw};
use super::{Cell, Connectivity, Env, GridMap, Step};
use crate::error::{Error, Result};
use crate::planning::field::DistanceField;

/// `[env.sensors]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// How many range beams (distances to the nearest blocked cell or chart edge).
    #[serde(default = "default_beams")]
    pub beams: usize,
    /// The sector the beams span, centred on the heading; 360 spreads them all round.
    #[serde(default = "default_sector")]
    pub sector_deg: f64,
    /// Range, m; `range_cells` cells when absent, else 4 cells.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_m: Option<f64>,
    /// Range in cells, for a config that works on charts of any cell size (not beside
    /// `range_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_cells: Option<f64>,
}

fn default_beams() -> usize {
    12
}
fn default_sector() -> f64 {
    360.0
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            beams: default_beams(),
            sector_deg: default_sector(),
            range_m: None,
            range_cells: None,
        }
    }
}

/// `env.current_observation`: what the observation says of the current at the vessel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum CurrentObservation {
    /// The true current at the vessel (no instrument gives it).
    #[default]
    True,
    /// The drift as GPS and compass measure it: the displacement over ground during the
    /// last hold less the vessel's own through the water (`U` along the heading, integrated),
    /// over the hold's time, i.e. the current averaged along the last hold's track. Zero
    /// before the first hold of an episode.
    Drift,
    /// Nothing: the two inputs are 0.
    None,
}

/// `env.guidance`: what the observation adds about the way to the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Guidance {
    /// The goal's bearing and distance only.
    #[default]
    None,
    /// Also the direction in which the free-water distance to the goal falls fastest
    /// (from the distance field): a global plan handed to a local policy.
    Geodesic,
    /// `geodesic`, and that direction also relative to the course over ground (Fossen 2021,
    /// Sec. 2.5: the course chi = psi + beta, with beta the crab angle the current makes): in
    /// a current the vessel must steer off the way it wants to go, and this says how far.
    #[serde(rename = "geodesic_course")]
    GeodesicCourse,
    /// `geodesic`, and the direction to a point further along the way: the farthest of the
    /// next [`LOOKAHEAD_CELLS`] cells of the steepest descent that the vessel sees in a
    /// straight line (string pulling, the carrot of line-of-sight guidance; Fossen 2021,
    /// Sec. 12.4). The Mariner's time constant (T = 107 s) spans several decisions, so a turn
    /// must begin before the corner that needs it; the next cell alone says so too late.
    #[serde(rename = "geodesic_lookahead")]
    GeodesicLookahead,
}

/// How many cells of the steepest-descent chain `geodesic_lookahead` looks along.
pub const LOOKAHEAD_CELLS: usize = 4;

impl Guidance {
    /// How many observation entries it adds.
    pub fn inputs(self) -> usize {
        match self {
            Guidance::None => 0,
            Guidance::Geodesic => 2,
            Guidance::GeodesicCourse | Guidance::GeodesicLookahead => 4,
        }
    }
}

/// `[env.usv_rewards]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct UsvRewards {
    /// On reaching the goal (terminated).
    pub goal: f64,
    /// On entering a blocked cell or leaving the chart (terminated).
    pub collision: f64,
    /// Per cell of decrease in the free-water distance to the goal.
    pub progress: f64,
    /// Per decision (the time penalty; negative).
    pub step: f64,
    /// Per decision and target, with `[env.traffic]`, while an encounter lasts (from when it
    /// begins as `path.json`'s report begins it, classified from the own heading, until its
    /// TCPA turns negative): in a head-on or crossing give-way encounter, when the own ship's
    /// way relative to the target passes it on the wrong side (to port of the line of sight:
    /// the VO planner's COLREG constraint), or, head-on, it has turned more than
    /// `colregs.port_turn_tolerance_deg` to port since the encounter began; in any give-way
    /// encounter (overtaking too), when the range is inside `colregs.give_way_range_m` and
    /// the own ship had not altered `colregs.give_way_alteration_deg` to starboard before it
    /// (the report's Rule 8 and 16 test, charged each decision it stays failed); in a stand-on
    /// encounter beyond `colregs.stand_on_range_m`, when its heading has left the one it had
    /// by more than `colregs.stand_on_tolerance_deg`. Negative; 0 (the default) leaves the
    /// reward as it was.
    #[serde(skip_serializing_if = "is_zero")]
    pub colregs: f64,
    /// Per decision and target, with `[env.traffic]`: times `1 - range / colregs.risk_dcpa_m`
    /// for a target nearer than `colregs.risk_dcpa_m` (a closeness penalty; negative; 0, the
    /// default, leaves the reward as it was).
    #[serde(skip_serializing_if = "is_zero")]
    pub near_target: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for UsvRewards {
    fn default() -> Self {
        UsvRewards {
            goal: 100.0,
            collision: -100.0,
            progress: 1.0,
            step: -0.1,
            colregs: 0.0,
            near_target: 0.0,
        }
    }
}

/// Everything the vessel env needs, resolved from `[env]` (see `EnvConfig::usv_params`).
#[derive(Debug, Clone, PartialEq)]
pub struct UsvParams {
    pub vessel: Vessel,
    pub cell_m: f64,
    /// Rudder commands, rad.
    pub rudder_commands: Vec<f64>,
    pub decision_s: f64,
    pub substeps: usize,
    pub current: CurrentConfig,
    pub sensors: SensorConfig,
    pub guidance: Guidance,
    pub current_observation: CurrentObservation,
    /// `env.shield`: planners' commands pass through it ([`crate::planners::shield`]).
    pub shield: Option<crate::planners::shield::Shield>,
    pub traffic: Option<traffic::TrafficConfig>,
    /// `env.traffic.ais` on this chart, shared by every episode.
    pub ais_tracks: Option<Arc<Vec<Arc<ais::AisTrack>>>>,
    pub goal_radius_m: f64,
    pub random_start_goal: bool,
    pub min_distance_m: f64,
    pub rewards: UsvRewards,
    /// A new generated chart every episode (issue #14), with its own start and goal a
    /// quarter of its diagonal or more apart and a random heading.
    pub generator: Option<crate::planning::generator::ChartGenerator>,
    /// `env.current.file` on this chart's cells.
    pub current_grid: Option<Arc<current_file::CurrentGrid>>,
}

impl UsvParams {
    /// The substeps a decision needs: at least 4, and at most a quarter cell of travel each
    /// at the highest ground speed the current allows (`grid_speed`: the file's largest).
    pub fn substeps_for(
        vessel: &Vessel,
        current: &CurrentConfig,
        grid_speed: f64,
        cell_m: f64,
        decision_s: f64,
    ) -> usize {
        let travel = decision_s * (vessel.speed + current.max_speed() + grid_speed);
        ((travel / (0.25 * cell_m)).ceil() as usize).max(4)
    }
}

/// Where an episode stands: running, or why it ended (a planner's path names its end with
/// [`crate::planners::path::EndReason`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Running,
    Goal,
    Collision,
    LeftChart,
    /// A target ship inside the own ship's safety domain (`[env.traffic]`).
    TargetCollision,
}

/// The vessel env. Wrap it in [`super::TimeLimit`] for truncation.
#[derive(Debug, Clone)]
pub struct Usv {
    map: Arc<GridMap>,
    p: UsvParams,
    /// The chart's start and goal cells (used unless starts and goals are random).
    start_cell: Cell,
    chart_goal: Cell,
    /// This episode's goal (m) and its distance field.
    goal: (f64, f64),
    goal_of_field: Cell,
    field: DistanceField,
    current: CurrentField,
    /// The drift measured over the last hold, `(north, east)` m/s (`current_observation =
    /// "drift"`), and the vessel's own displacement through the water during the hold so far.
    drift: (f64, f64),
    own_m: (f64, f64),
    north: f64,
    east: f64,
    yaw: Yaw,
    time_s: f64,
    /// The track sailed this episode over ground, m: the substeps' chords, each cut where
    /// the episode ended in it.
    sailed_m: f64,
    distance_cells: f64,
    episode_return: f64,
    end: Status,
    observation: Vec<f32>,
    /// Beam directions relative to the heading, rad.
    beam_angles: Vec<f64>,
    /// The chart generator's state when it keeps a chart for several episodes.
    block: crate::planning::generator::ChartBlock,
    /// The target ships (`[env.traffic]`), where they are now.
    targets: Vec<traffic::Target>,
    /// The targets in range and their inputs, a buffer kept so that a step allocates nothing.
    seen: Vec<(f64, [f32; TARGET_INPUTS])>,
    /// Each target's encounter, once begun: its kind, the own heading then, the most it has
    /// turned to starboard since, and the range it began at (for `usv_rewards.colregs`).
    engaged: Vec<Option<(traffic::Encounter, f64, f64, f64)>>,
}

/// Inputs per observed target ([`Usv::encode_targets`]).
pub const TARGET_INPUTS: usize = 6;

/// Composite Simpson over 4 intervals: weights of the 5 points.
const SIMPSON: [f64; 5] = [1.0, 4.0, 2.0, 4.0, 1.0];

impl Usv {
    pub fn new(map: Arc<GridMap>, start: Cell, goal: Cell, p: UsvParams) -> Result<Self> {
        map.check_free(start, "start")?;
        map.check_free(goal, "goal")?;
        let field = DistanceField::new(&map, goal);
        if !p.random_start_goal && !field.at(start).is_finite() {
            return Err(Error::invalid(
                format!(
                    "{}: the goal {goal:?} cannot be reached from the start {start:?} through free water",
                    map.source
                ),
                "open a passage, or move the start or the goal",
            ));
        }
        if p.random_start_goal && map.obstacle_count() + 2 > map.height() * map.width() {
            return Err(Error::invalid(
                format!("{}: random starts and goals need two free cells", map.source),
                "give a chart with more free water",
            ));
        }
        let b = p.sensors.beams;
        let sector = p.sensors.sector_deg.to_radians();
        let beam_angles = (0..b)
            .map(|i| {
                if p.sensors.sector_deg >= 360.0 {
                    i as f64 * std::f64::consts::TAU / b as f64
                } else if b == 1 {
                    0.0
                } else {
                    -0.5 * sector + sector * i as f64 / (b - 1) as f64
                }
            })
            .collect();
        let dim = Self::dim(&p);
        let goal_m = Self::centre_m(&map, p.cell_m, goal);
        let mut env = Usv {
            map,
            start_cell: start,
            chart_goal: goal,
            goal: goal_m,
            goal_of_field: goal,
            field,
            current: CurrentField::default(),
            north: 0.0,
            east: 0.0,
            yaw: Yaw {
                psi: 0.0,
                r: 0.0,
                delta: 0.0,
            },
            time_s: 0.0,
            sailed_m: 0.0,
            drift: (0.0, 0.0),
            own_m: (0.0, 0.0),
            distance_cells: 0.0,
            episode_return: 0.0,
            end: Status::Running,
            observation: vec![0.0; dim],
            beam_angles,
            p,
            block: Default::default(),
            targets: Vec::new(),
            seen: Vec::new(),
            engaged: Vec::new(),
        };
        env.current = env.fixed_current();
        env.place(start, None, None);
        Ok(env)
    }

    fn dim(p: &UsvParams) -> usize {
        p.sensors.beams + 7 + p.guidance.inputs() + p.traffic.as_ref().map_or(0, |t| TARGET_INPUTS * t.observed)
    }

    /// The target ships now.
    pub fn targets(&self) -> &[traffic::Target] {
        &self.targets
    }

    /// The own ship's state for the encounter geometry: its position and its velocity over
    /// ground (the way through the water plus the current).
    pub fn own_state(&self) -> traffic::ShipState {
        let (s, c) = self.yaw.psi.sin_cos();
        let (cn, ce) = self.current.at(self.north, self.east);
        let (vn, ve) = (self.p.vessel.speed * c + cn, self.p.vessel.speed * s + ce);
        traffic::ShipState {
            north: self.north,
            east: self.east,
            course: ve.atan2(vn),
            speed: vn.hypot(ve),
        }
    }

    /// The safety domain's radius, m.
    fn domain_m(&self) -> f64 {
        self.p
            .traffic
            .as_ref()
            .map_or(0.0, |t| t.domain_lengths * self.p.vessel.length_m)
    }

    /// When in this substep (a fraction of it) a target's hull (a circle of half its length)
    /// first touches the safety domain (so `R` is the domain's radius plus that), the
    /// own ship sailing the chord to `(n1, e1)` and each target its course, both straight and
    /// steady over the substep: the earliest root in `[0, h]` of `|p0 + w s| = R`, with `p0`
    /// the relative position and `w` the relative velocity.
    fn target_contact(&self, n1: f64, e1: f64, h: f64) -> Option<f64> {
        let (von, voe) = ((n1 - self.north) / h, (e1 - self.east) / h);
        self.targets
            .iter()
            .filter(|t| t.present())
            .filter_map(|t| {
                let r = self.domain_m() + 0.5 * t.length_m;
                let (tvn, tve) = t.state.velocity();
                let (pn, pe) = (t.state.north - self.north, t.state.east - self.east);
                let (wn, we) = (tvn - von, tve - voe);
                let c = pn * pn + pe * pe - r * r;
                if c <= 0.0 {
                    return Some(0.0);
                }
                let a = wn * wn + we * we;
                let b = 2.0 * (pn * wn + pe * we);
                let disc = b * b - 4.0 * a * c;
                if a <= 0.0 || disc < 0.0 {
                    return None;
                }
                let s = (-b - disc.sqrt()) / (2.0 * a);
                (0.0..=h).contains(&s).then_some(s / h)
            })
            .min_by(f64::total_cmp)
    }

    /// The shaping terms of `usv_rewards.colregs` and `usv_rewards.near_target` after a
    /// decision, engaging and releasing each target's encounter as the traffic report does.
    fn traffic_reward(&mut self) -> f64 {
        let (Some(t), r) = (&self.p.traffic, self.p.rewards) else {
            return 0.0;
        };
        let rules = &t.colregs;
        let own = self.own_state();
        let psi = self.yaw.psi;
        let heading = traffic::ShipState { course: psi, ..own };
        self.engaged.resize(self.targets.len(), None);
        let mut reward = 0.0;
        for (target, slot) in self.targets.iter().zip(self.engaged.iter_mut()) {
            if !target.present() {
                continue;
            }
            let s = target.state;
            let (pn, pe) = (s.north - own.north, s.east - own.east);
            let range = pn.hypot(pe);
            if range < rules.risk_dcpa_m {
                reward += r.near_target * (1.0 - range / rules.risk_dcpa_m);
            }
            let c = traffic::cpa(&own, &s);
            match slot {
                Some(_) if c.time_s < 0.0 => *slot = None,
                None if range <= rules.encounter_range_m && c.time_s > 0.0 && c.distance_m < rules.risk_dcpa_m => {
                    *slot = Some((traffic::classify(&heading, &s, rules), psi, 0.0, range));
                }
                _ => {}
            }
            let Some((kind, psi0, most, begun)) = slot else {
                continue;
            };
            // The heading's change since the encounter began, degrees (positive: starboard),
            // and the most to starboard while the range was still beyond give_way_range_m (or
            // at all, for an encounter that began inside it, as the report judges it).
            let turned = (psi - *psi0).to_degrees();
            if range >= rules.give_way_range_m || *begun < rules.give_way_range_m {
                *most = most.max(turned);
            }
            let late = range < rules.give_way_range_m && *most < rules.give_way_alteration_deg;
            let (kind, wrong_late) = (*kind, late);
            let (ovn, ove) = own.velocity();
            let (tvn, tve) = s.velocity();
            let wrong_side = pn * (ove - tve) - pe * (ovn - tvn) < 0.0;
            let breaks = match kind {
                traffic::Encounter::HeadOn => wrong_side || wrong_late || turned < -rules.port_turn_tolerance_deg,
                traffic::Encounter::CrossingGiveWay => wrong_side || wrong_late,
                traffic::Encounter::Overtaking => wrong_late,
                traffic::Encounter::CrossingStandOn | traffic::Encounter::BeingOvertaken => {
                    range > rules.stand_on_range_m && turned.abs() > rules.stand_on_tolerance_deg
                }
            };
            if breaks {
                reward += r.colregs;
            }
        }
        reward
    }

    /// The targets' part of the observation, from `at`: the nearest `observed` within
    /// `range_m`, nearest first, each as its position and velocity relative to the own
    /// ship in the body frame (surge ahead, sway to starboard; over the range and over U),
    /// its DCPA over the range and its TCPA over the time to cross the range at U (clipped
    /// to [-1, 1]); zeros for the places no target fills.
    fn encode_targets(&mut self, at: usize) {
        let Some(t) = &self.p.traffic else { return };
        let observed = t.observed;
        let range = t
            .range_m
            .unwrap_or_else(|| self.p.sensors.range_m.unwrap_or(4.0 * self.p.cell_m));
        let own = self.own_state();
        let (s, c) = self.yaw.psi.sin_cos();
        let u = self.p.vessel.speed;
        let mut seen = std::mem::take(&mut self.seen);
        seen.clear();
        seen.extend(self.targets.iter().filter(|t| t.present()).filter_map(|t| {
            let (dn, de) = (t.state.north - own.north, t.state.east - own.east);
            let d = dn.hypot(de);
            if d > range {
                return None;
            }
            let ((tvn, tve), (ovn, ove)) = (t.state.velocity(), own.velocity());
            let (vn, ve) = (tvn - ovn, tve - ove);
            let cpa = traffic::cpa(&own, &t.state);
            let dcpa = if cpa.time_s > 0.0 { cpa.distance_m } else { d };
            let features = [
                (dn * c + de * s) / range,
                (-dn * s + de * c) / range,
                (vn * c + ve * s) / u,
                (-vn * s + ve * c) / u,
                dcpa / range,
                (cpa.time_s / (range / u)).clamp(-1.0, 1.0),
            ];
            Some((d, features.map(|f| f as f32)))
        }));
        // Unstable: it sorts in place, without the buffer a stable sort allocates.
        seen.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let out = &mut self.observation[at..at + TARGET_INPUTS * observed];
        out.fill(0.0);
        for (k, (_, f)) in seen.iter().take(observed).enumerate() {
            out[k * TARGET_INPUTS..(k + 1) * TARGET_INPUTS].copy_from_slice(f);
        }
        self.seen = seen;
    }

    /// The centre of a cell, m `(north, east)`.
    pub fn centre_m(map: &GridMap, cell_m: f64, (r, c): Cell) -> (f64, f64) {
        (
            (map.height() - r) as f64 * cell_m - 0.5 * cell_m,
            (c as f64 + 0.5) * cell_m,
        )
    }

    /// Metres to cell coordinates `(x east, y south)` (see [`sensors`]).
    /// A point `(north, east)` m as `(x, y)` in cells (x east, y down from the north edge).
    pub fn to_cells(&self, north: f64, east: f64) -> (f64, f64) {
        (east / self.p.cell_m, self.map.height() as f64 - north / self.p.cell_m)
    }

    /// The cell under a point on the chart (its east and south edges belong to the last
    /// column and row).
    fn cell_of(&self, x: f64, y: f64) -> Cell {
        let r = (y.max(0.0).floor() as usize).min(self.map.height() - 1);
        let c = (x.max(0.0).floor() as usize).min(self.map.width() - 1);
        (r, c)
    }

    pub fn map(&self) -> &GridMap {
        &self.map
    }
    /// Turns the vessel to heading `psi` (rad) where it stands, at rest in yaw: a bench's own
    /// start rule.
    pub fn set_heading(&mut self, psi: f64) {
        self.yaw = Yaw {
            psi,
            r: 0.0,
            delta: 0.0,
        };
        self.encode();
    }

    /// Sets or clears the shield planners use (a bench runs each planner with and without).
    pub fn set_shield(&mut self, shield: Option<crate::planners::shield::Shield>) {
        self.p.shield = shield;
    }

    pub fn params(&self) -> &UsvParams {
        &self.p
    }
    pub fn current_field(&self) -> &CurrentField {
        &self.current
    }
    pub fn goal_m(&self) -> (f64, f64) {
        self.goal
    }
    /// This episode's goal cell.
    pub fn episode_goal(&self) -> Cell {
        self.goal_of_field
    }
    pub fn position_m(&self) -> (f64, f64) {
        (self.north, self.east)
    }
    pub fn yaw(&self) -> Yaw {
        self.yaw
    }
    /// The time since the reset, s, to the moment of the goal or collision when the episode
    /// ended partway through a substep.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// The track length sailed over ground since the reset, m: each substep's arc by Simpson's
    /// rule (not the chords between decisions, which cut the corners of a turn).
    pub fn sailed_m(&self) -> f64 {
        self.sailed_m
    }
    pub fn status(&self) -> Status {
        self.end
    }
    /// The free-water distance to the goal from the vessel, in cells (what the progress
    /// reward reads).
    pub fn distance_to_goal_cells(&self) -> f64 {
        self.distance_cells
    }

    /// The free-water distance to the goal from a position, in cells: the distance field
    /// interpolated as the shortest way through the cell's own centre or a neighbour's that
    /// an 8-way move reaches, `min_q field(q) + |p - centre(q)|`. It is continuous, equals
    /// the straight distance inside the goal's cell, and goes around islands.
    fn geodesic_distance(&self, x: f64, y: f64) -> f64 {
        let (r, c) = self.cell_of(x, y);
        let mut best = f64::INFINITY;
        let own = self.field.at((r, c));
        if own.is_finite() {
            best = own + (x - c as f64 - 0.5).hypot(y - r as f64 - 0.5);
        }
        for ((nr, nc), _) in Connectivity::Eight.neighbours(&self.map, (r, c)) {
            let d = self.field.at((nr, nc));
            if d.is_finite() {
                best = best.min(d + (x - nc as f64 - 0.5).hypot(y - nr as f64 - 0.5));
            }
        }
        best
    }

    /// The direction (rad, from north) toward the centre of the neighbouring cell through
    /// which the free-water distance falls fastest; the goal's bearing inside its cell.
    fn geodesic_bearing(&self, x: f64, y: f64) -> f64 {
        let (r, c) = self.cell_of(x, y);
        let mut target = (self.goal_of_field.1 as f64 + 0.5, self.goal_of_field.0 as f64 + 0.5);
        if (r, c) != self.goal_of_field {
            let mut best = f64::INFINITY;
            for ((nr, nc), _) in Connectivity::Eight.neighbours(&self.map, (r, c)) {
                let (cx, cy) = (nc as f64 + 0.5, nr as f64 + 0.5);
                let d = self.field.at((nr, nc)) + (x - cx).hypot(y - cy);
                if d < best {
                    best = d;
                    target = (cx, cy);
                }
            }
        }
        // East is +x, north is -y.
        (target.0 - x).atan2(y - target.1)
    }

    /// The carrot of `geodesic_lookahead` (cells): along the chain of steepest descent from
    /// the vessel's cell (each step to the 8-way neighbour of least field value),
    /// the farthest of the next `LOOKAHEAD_CELLS` cell centres in straight sight of the
    /// vessel; the goal's centre if the chain reaches it; the first cell if none is in sight.
    fn lookahead_point(&self, x: f64, y: f64) -> (f64, f64) {
        let centre = |(r, c): Cell| (c as f64 + 0.5, r as f64 + 0.5);
        let mut cell = self.cell_of(x, y);
        let mut carrot = None;
        for _ in 0..LOOKAHEAD_CELLS {
            if cell == self.goal_of_field {
                break;
            }
            let next = Connectivity::Eight
                .neighbours(&self.map, cell)
                .map(|(n, _)| n)
                .min_by(|&a, &b| self.field.at(a).total_cmp(&self.field.at(b)));
            let Some(next) = next.filter(|&n| self.field.at(n) < self.field.at(cell)) else {
                break;
            };
            cell = next;
            if carrot.is_none() || crate::planning::any_angle::visible(&self.map, (x, y), centre(cell)) {
                carrot = Some(centre(cell));
            } else {
                break;
            }
        }
        carrot.unwrap_or_else(|| centre(self.goal_of_field))
    }

    /// The free-water route from `cell`'s centre to the goal, `(north, east)` m: the distance
    /// field's steepest descent, cell centre to cell centre.
    fn route_m(&self, cell: Cell) -> Vec<(f64, f64)> {
        let mut out = vec![Self::centre_m(&self.map, self.p.cell_m, cell)];
        let mut at = cell;
        while at != self.goal_of_field {
            let next = Connectivity::Eight
                .neighbours(&self.map, at)
                .map(|(n, _)| n)
                .min_by(|&a, &b| self.field.at(a).total_cmp(&self.field.at(b)));
            match next.filter(|&n| self.field.at(n) < self.field.at(at)) {
                Some(n) => at = n,
                None => break,
            }
            out.push(Self::centre_m(&self.map, self.p.cell_m, at));
        }
        out
    }

    /// Puts the vessel at a cell's centre, heading toward the goal (or `psi`). `rng` draws
    /// the episode's random traffic (none without it).
    fn place(&mut self, cell: Cell, psi: Option<f64>, rng: Option<&mut dyn RngCore>) {
        let (n, e) = Self::centre_m(&self.map, self.p.cell_m, cell);
        self.north = n;
        self.east = e;
        let psi = psi.unwrap_or_else(|| (self.goal.1 - e).atan2(self.goal.0 - n));
        self.yaw = Yaw {
            psi,
            r: 0.0,
            delta: 0.0,
        };
        self.time_s = 0.0;
        self.sailed_m = 0.0;
        self.drift = (0.0, 0.0);
        self.episode_return = 0.0;
        self.end = Status::Running;
        self.targets = self.p.traffic.as_ref().map_or_else(Vec::new, |t| {
            t.targets((n, e), psi, self.p.vessel.speed, self.p.vessel.length_m)
        });
        if let (Some(t), Some(tracks)) = (&self.p.traffic, &self.p.ais_tracks) {
            let first = tracks
                .iter()
                .filter_map(|k| k.reports.first())
                .map(|r| r.time_s)
                .fold(f64::INFINITY, f64::min);
            let start = t.ais_start_s.unwrap_or(first);
            self.targets.extend(
                tracks
                    .iter()
                    .map(|k| traffic::Target::recorded(k.clone(), start, traffic::AIS_LENGTH_M)),
            );
        }
        self.engaged.clear();
        if let (Some(random), Some(rng)) = (self.p.traffic.as_ref().and_then(|t| t.random.as_ref()), rng) {
            let route = self.route_m(cell);
            self.targets.extend(random.draw(rng, &route, self.p.vessel.speed));
        }
        let (x, y) = self.to_cells(n, e);
        self.distance_cells = self.geodesic_distance(x, y);
        self.encode();
    }

    fn set_goal(&mut self, goal: Cell) {
        self.goal = Self::centre_m(&self.map, self.p.cell_m, goal);
        if goal != self.goal_of_field {
            self.field.refill(&self.map, goal);
            self.goal_of_field = goal;
        }
    }

    /// This episode's current: the fixed part and a draw of the random part, in the buffers
    /// of the last one.
    fn draw_current(&mut self, rng: &mut dyn RngCore) {
        let (h, w) = (
            self.map.height() as f64 * self.p.cell_m,
            self.map.width() as f64 * self.p.cell_m,
        );
        let mut field = std::mem::take(&mut self.current);
        self.p.current.draw(rng, h, w, &mut field);
        field.grid.clone_from(&self.p.current_grid);
        self.current = field;
    }

    /// The fixed part of `[env.current]` with the file's grid.
    fn fixed_current(&self) -> CurrentField {
        let mut field = self.p.current.fixed_field();
        field.grid.clone_from(&self.p.current_grid);
        field
    }

    /// Starts an episode from `start` toward `goal` (cell centres, heading toward the goal),
    /// whatever `random_start_goal` says: for planning from given pairs. The current is the
    /// fixed part of `[env.current]` unless `rng` is given to draw its random part.
    pub fn reset_to(&mut self, start: Cell, goal: Cell, rng: Option<&mut dyn RngCore>) -> Result<&[f32]> {
        self.map.check_free(start, "start")?;
        self.map.check_free(goal, "goal")?;
        let mut rng = rng;
        match rng.as_deref_mut() {
            Some(rng) => self.draw_current(rng),
            None => self.current = self.fixed_current(),
        }
        self.set_goal(goal);
        if !self.field.at(start).is_finite() {
            return Err(Error::invalid(
                format!(
                    "{}: the goal {goal:?} cannot be reached from the start {start:?}",
                    self.map.source
                ),
                "give a reachable pair",
            ));
        }
        self.place(start, None, rng);
        Ok(&self.observation)
    }

    /// A random free cell (rejection sampling: the chart has free water, checked in `new`).
    fn random_free_cell(&self, rng: &mut dyn RngCore) -> Cell {
        loop {
            let cell = (
                rng.random_range(0..self.map.height()),
                rng.random_range(0..self.map.width()),
            );
            if !self.map.is_blocked(cell) {
                return cell;
            }
        }
    }

    fn encode(&mut self) {
        let (x, y) = self.to_cells(self.north, self.east);
        let range_cells = self.p.sensors.range_m.unwrap_or(4.0 * self.p.cell_m) / self.p.cell_m;
        let psi = self.yaw.psi;
        let mut i = 0;
        for k in 0..self.beam_angles.len() {
            let a = psi + self.beam_angles[k];
            // Heading a: north component cos a (y decreases), east sin a (x increases).
            let d = sensors::ray_distance(&self.map, x, y, a.sin(), -a.cos(), range_cells);
            self.observation[i] = (d / range_cells) as f32;
            i += 1;
        }
        let (dn, de) = (self.goal.0 - self.north, self.goal.1 - self.east);
        let diagonal = (self.map.height() as f64).hypot(self.map.width() as f64) * self.p.cell_m;
        self.observation[i] = (dn.hypot(de) / diagonal).min(1.0) as f32;
        let bearing = de.atan2(dn) - psi;
        self.observation[i + 1] = bearing.sin() as f32;
        self.observation[i + 2] = bearing.cos() as f32;
        let v = &self.p.vessel;
        self.observation[i + 3] = (self.yaw.r / (v.k * v.rudder_max)) as f32;
        self.observation[i + 4] = (self.yaw.delta / v.rudder_max) as f32;
        // The current in the body frame (surge, sway), over U: what the vessel is let know.
        let (cn, ce) = match self.p.current_observation {
            CurrentObservation::True => self.current.at(self.north, self.east),
            CurrentObservation::Drift => self.drift,
            CurrentObservation::None => (0.0, 0.0),
        };
        let (s, c) = psi.sin_cos();
        self.observation[i + 5] = ((cn * c + ce * s) / v.speed) as f32;
        self.observation[i + 6] = ((-cn * s + ce * c) / v.speed) as f32;
        if self.p.guidance != Guidance::None {
            let way = self.geodesic_bearing(x, y);
            let g = way - psi;
            self.observation[i + 7] = g.sin() as f32;
            self.observation[i + 8] = g.cos() as f32;
            if self.p.guidance == Guidance::GeodesicLookahead {
                let (tx, ty) = self.lookahead_point(x, y);
                let g = (tx - x).atan2(y - ty) - psi;
                self.observation[i + 9] = g.sin() as f32;
                self.observation[i + 10] = g.cos() as f32;
            }
            if self.p.guidance == Guidance::GeodesicCourse {
                // The course over ground: the vessel's own velocity plus the current.
                let chi = (v.speed * s + ce).atan2(v.speed * c + cn);
                let g = way - chi;
                self.observation[i + 9] = g.sin() as f32;
                self.observation[i + 10] = g.cos() as f32;
            }
        }
        let at = i + 7 + self.p.guidance.inputs();
        self.encode_targets(at);
    }

    /// One substep of `h` seconds under `command`: the new yaw and position, and what the
    /// chord between the old and new positions met.
    fn substep(&mut self, command: f64, h: f64) -> Status {
        let v = self.p.vessel;
        let start = self.yaw;
        let end_yaw = vessel::advance(&v, start, command, h);
        // The vessel's own displacement: composite Simpson over the exact heading.
        let (mut sn, mut se) = (0.0, 0.0);
        // The heading's (cos, sin) at the five Simpson nodes, kept for the track length.
        let mut nodes = [(0.0, 0.0); 5];
        for (j, w) in SIMPSON.iter().enumerate() {
            let psi = match j {
                0 => start.psi,
                4 => end_yaw.psi,
                _ => vessel::advance(&v, start, command, h * j as f64 / 4.0).psi,
            };
            let (sin, cos) = psi.sin_cos();
            nodes[j] = (cos, sin);
            sn += w * cos;
            se += w * sin;
        }
        let scale = v.speed * h / 12.0;
        let (own_n, own_e) = (sn * scale, se * scale);
        // The current at the midpoint of the substep (the midpoint rule; exact for a uniform
        // current).
        let (mn, me) = (self.north + 0.5 * own_n, self.east + 0.5 * own_e);
        let (c0n, c0e) = self.current.at(self.north, self.east);
        let (cn, ce) = self.current.at(mn + 0.5 * h * c0n, me + 0.5 * h * c0e);
        let (n1, e1) = (self.north + own_n + h * cn, self.east + own_e + h * ce);
        // The track over ground: the same Simpson rule over the ground speed |U e(psi) + c|,
        // an arc rather than the substep's chord, which cuts a tight turn's corner.
        let ground: f64 = SIMPSON
            .iter()
            .zip(nodes)
            .map(|(w, (cos, sin))| w * (v.speed * cos + cn).hypot(v.speed * sin + ce))
            .sum::<f64>()
            * h
            / 12.0;
        let contact = if self.targets.is_empty() {
            None
        } else {
            self.target_contact(n1, e1, h)
        };
        let (end, frac) = self.yaw_and_move(command, h, end_yaw, n1, e1, contact);
        for t in &mut self.targets {
            t.advance(h * frac);
        }
        // An event partway through the substep ends the episode at that moment, there.
        self.own_m.0 += own_n * frac;
        self.own_m.1 += own_e * frac;
        self.time_s += h * frac;
        self.sailed_m += ground * frac;
        end
    }

    /// Moves along the chord to `(n1, e1)` and checks it; on an event the vessel stops where
    /// it happened (the yaw advanced to that fraction of the substep). Returns the end and the
    /// fraction of the substep sailed.
    /// `contact`: the fraction of the substep at which a target enters the safety domain.
    fn yaw_and_move(
        &mut self,
        command: f64,
        h: f64,
        end_yaw: Yaw,
        n1: f64,
        e1: f64,
        contact: Option<f64>,
    ) -> (Status, f64) {
        let v = self.p.vessel;
        let (x0, y0) = self.to_cells(self.north, self.east);
        let (x1, y1) = self.to_cells(n1, e1);
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len = dx.hypot(dy);
        // Where along the chord (0..len, cells) the goal circle is first entered.
        let radius = self.p.goal_radius_m / self.p.cell_m;
        let (gx, gy) = self.to_cells(self.goal.0, self.goal.1);
        let t_goal = if len > 0.0 {
            let (ux, uy) = (dx / len, dy / len);
            let (fx, fy) = (x0 - gx, y0 - gy);
            let b = fx * ux + fy * uy;
            let c = fx * fx + fy * fy - radius * radius;
            let disc = b * b - c;
            if c <= 0.0 {
                Some(0.0)
            } else if disc >= 0.0 {
                let t = -b - disc.sqrt();
                (t >= 0.0 && t <= len).then_some(t)
            } else {
                None
            }
        } else {
            ((x0 - gx).hypot(y0 - gy) <= radius).then_some(0.0)
        };
        let t_hit = if len > 0.0 {
            let d = sensors::ray_distance(&self.map, x0, y0, dx / len, dy / len, len);
            (d < len).then_some(d)
        } else {
            None
        };
        let (t_stop, end) = match (t_goal, t_hit) {
            (Some(g), Some(c)) if g <= c => (g, Status::Goal),
            (Some(g), None) => (g, Status::Goal),
            (_, Some(c)) => {
                // Off the chart, or into a reef?
                let (xe, ye) = (x0 + dx / len * (c + 1e-9), y0 + dy / len * (c + 1e-9));
                let outside = !self.map.in_bounds(ye.floor() as isize, xe.floor() as isize);
                (c, if outside { Status::LeftChart } else { Status::Collision })
            }
            (None, None) => (len, Status::Running),
        };
        let mut frac = if len > 0.0 { t_stop / len } else { 1.0 };
        let mut end = end;
        // A target first, unless the goal or the shore come at or before it.
        if let Some(f) = contact
            && (end == Status::Running || f < frac)
        {
            (frac, end) = (f, Status::TargetCollision);
        }
        if end == Status::Running {
            self.yaw = end_yaw;
            self.north = n1;
            self.east = e1;
        } else {
            self.yaw = vessel::advance(&v, self.yaw, command, h * frac);
            self.north += (n1 - self.north) * frac;
            self.east += (e1 - self.east) * frac;
        }
        (end, frac)
    }
}

impl Env for Usv {
    fn observation_dim(&self) -> usize {
        self.observation.len()
    }

    fn num_actions(&self) -> usize {
        self.p.rudder_commands.len()
    }

    /// The beams and the goal distance lie in [0, 1], the sines and cosines in [-1, 1], and
    /// so do the yaw rate over K delta_max and the rudder over delta_max: under Nomoto's
    /// `T r' + r = K delta` (`vessel.rs`) with |delta| <= delta_max, a yaw rate that starts
    /// within K delta_max (as every reset does) stays within it. The current over U is
    /// unbounded: a current may outrun the vessel. So is a target's relative velocity.
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let n = self.observation.len();
        let beams = self.beam_angles.len();
        let mut low = vec![-1.0; n];
        let mut high = vec![1.0; n];
        low[..=beams].fill(0.0);
        for i in [beams + 5, beams + 6] {
            low[i] = f32::NEG_INFINITY;
            high[i] = f32::INFINITY;
        }
        // A target's relative velocity over U is unbounded too (a target may be faster).
        let targets = self.p.traffic.as_ref().map_or(0, |t| t.observed);
        let at = n - TARGET_INPUTS * targets;
        for k in 0..targets {
            for i in [at + k * TARGET_INPUTS + 2, at + k * TARGET_INPUTS + 3] {
                low[i] = f32::NEG_INFINITY;
                high[i] = f32::INFINITY;
            }
        }
        (low, high)
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        if let Some(g) = &self.p.generator {
            // A new chart (or a new pair on the kept one), then its current (vortices placed
            // over it), start and goal.
            let (start, goal) = match g.next(&mut self.block, &self.map, rng) {
                crate::planning::generator::Drawn::Chart(drawn) => {
                    self.map = Arc::new(drawn.map);
                    (drawn.start, drawn.goal)
                }
                crate::planning::generator::Drawn::Pair(start, goal) => (start, goal),
            };
            self.draw_current(rng);
            self.field.refill(&self.map, goal);
            self.goal_of_field = goal;
            self.set_goal(goal);
            let psi = rng.random::<f64>() * std::f64::consts::TAU;
            self.place(start, Some(psi), Some(rng));
            return &self.observation;
        }
        self.draw_current(rng);
        if self.p.random_start_goal {
            // A goal, then a start that reaches it and lies at least min_distance_m away
            // (by the straight line); a new goal if no start qualifies after many draws. A
            // chart whose connected water never spans min_distance_m (many islands) would
            // loop forever: after 100 goals, the last goal's farthest reachable cell.
            let mut placed = false;
            'draw: for _ in 0..100 {
                let goal = self.random_free_cell(rng);
                self.set_goal(goal);
                let g = Self::centre_m(&self.map, self.p.cell_m, goal);
                for _ in 0..200 {
                    let start = self.random_free_cell(rng);
                    let s = Self::centre_m(&self.map, self.p.cell_m, start);
                    if self.field.at(start).is_finite() && (s.0 - g.0).hypot(s.1 - g.1) >= self.p.min_distance_m {
                        let psi = rng.random::<f64>() * std::f64::consts::TAU;
                        self.place(start, Some(psi), Some(rng));
                        placed = true;
                        break 'draw;
                    }
                }
            }
            if !placed {
                let w = self.map.width();
                let far = (0..self.field.distance.len())
                    .filter(|&i| self.field.distance[i].is_finite())
                    .max_by(|&a, &b| self.field.distance[a].total_cmp(&self.field.distance[b]))
                    .map_or(self.goal_of_field, |i| (i / w, i % w));
                let psi = rng.random::<f64>() * std::f64::consts::TAU;
                self.place(far, Some(psi), Some(rng));
            }
        } else {
            self.set_goal(self.chart_goal);
            self.place(self.start_cell, None, Some(rng));
        }
        &self.observation
    }

    fn step(&mut self, action: usize) -> Step<'_> {
        assert!(
            action < self.num_actions(),
            "usv action {action} is out of range 0..{}",
            self.num_actions()
        );
        let command = self.p.rudder_commands[action];
        let h = self.p.decision_s / self.p.substeps as f64;
        let mut end = Status::Running;
        let (n0, e0, t0) = (self.north, self.east, self.time_s);
        self.own_m = (0.0, 0.0);
        if let Some(t) = self.p.traffic.as_ref().filter(|t| t.reactive) {
            let own = self.own_state();
            for target in &mut self.targets {
                target.react(&own, &t.colregs);
            }
        }
        for _ in 0..self.p.substeps {
            end = self.substep(command, h);
            if end != Status::Running {
                break;
            }
        }
        // The drift over the hold: over ground, less the vessel's own way through the water.
        let dt = self.time_s - t0;
        if dt > 0.0 {
            self.drift = (
                (self.north - n0 - self.own_m.0) / dt,
                (self.east - e0 - self.own_m.1) / dt,
            );
        }
        self.end = end;
        let r = self.p.rewards;
        let (x, y) = self.to_cells(self.north, self.east);
        let mut reward = r.step;
        if (r.colregs != 0.0 || r.near_target != 0.0) && !self.targets.is_empty() {
            reward += self.traffic_reward();
        }
        let terminated = match end {
            Status::Goal => {
                reward += r.progress * self.distance_cells + r.goal;
                self.distance_cells = 0.0;
                true
            }
            Status::Collision | Status::LeftChart | Status::TargetCollision => {
                reward += r.collision;
                true
            }
            Status::Running => {
                let d = self.geodesic_distance(x, y);
                reward += r.progress * (self.distance_cells - d);
                self.distance_cells = d;
                false
            }
        };
        self.episode_return += reward;
        // Off the chart there is nothing to see; the episode is over anyway.
        if end != Status::LeftChart {
            self.encode();
        }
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

    fn score(&self) -> f64 {
        self.episode_return
    }

    /// `[north_m, east_m, psi_rad, r_rad_s, delta_rad]`.
    fn state(&self) -> Vec<f64> {
        vec![self.north, self.east, self.yaw.psi, self.yaw.r, self.yaw.delta]
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        super::check_arity("usv", state, 5)?;
        let (h, w) = (
            self.map.height() as f64 * self.p.cell_m,
            self.map.width() as f64 * self.p.cell_m,
        );
        let (n, e) = (state[0], state[1]);
        if !(0.0..=h).contains(&n) || !(0.0..=w).contains(&e) {
            return Err(Error::invalid(
                format!(
                    "the position ({n} m north, {e} m east) is off the chart, which spans 0-{h} m north and 0-{w} m east"
                ),
                "give a position on the chart (metres from its south-west corner)",
            ));
        }
        let (x, y) = self.to_cells(n, e);
        let cell = self.cell_of(x, y);
        if self.map.is_blocked(cell) {
            return Err(Error::invalid(
                format!("the position ({n} m north, {e} m east) is in the blocked cell {cell:?}"),
                "give a position in free water",
            ));
        }
        // NaN fails every comparison, so each value is checked to be finite first: a NaN
        // heading would pass a range test and poison every later step.
        let names = [
            "north",
            "east",
            "heading psi (rad)",
            "yaw rate r (rad/s)",
            "rudder angle delta (rad)",
        ];
        if let Some(i) = state.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("the state's {} is {}, not a finite number", names[i], state[i]),
                "give the state [north m, east m, psi rad, r rad/s, delta rad] as finite numbers",
            ));
        }
        let max = self.p.vessel.rudder_max;
        // Under Nomoto's T r' + r = K delta with |delta| <= delta_max, |r| never leaves
        // K delta_max once within it; the observation's bounds rely on that.
        let r_max = self.p.vessel.k * max;
        if state[3].abs() > r_max * (1.0 + 1e-12) {
            return Err(Error::invalid(
                format!(
                    "the yaw rate r = {} rad/s exceeds K delta_max = {r_max} rad/s, the steady turn at full rudder",
                    state[3]
                ),
                "give a yaw rate within K delta_max",
            ));
        }
        if state[4].abs() > max + 1e-12 {
            return Err(Error::invalid(
                format!(
                    "the rudder angle {} deg exceeds the rudder limit {} deg",
                    state[4].to_degrees(),
                    max.to_degrees()
                ),
                "give a rudder angle within the limit",
            ));
        }
        self.north = n;
        self.east = e;
        self.yaw = Yaw {
            psi: state[2],
            r: state[3],
            delta: state[4],
        };
        self.end = Status::Running;
        self.distance_cells = self.geodesic_distance(x, y);
        self.encode();
        Ok(())
    }

    fn scene(&self) -> Option<super::render::Scene<'_>> {
        Some(super::render::Scene {
            map: &self.map,
            goal: self.to_cells(self.goal.0, self.goal.1),
            goal_radius: self.p.goal_radius_m / self.p.cell_m,
            vessel: self.to_cells(self.north, self.east),
            heading: Some(self.yaw.psi),
        })
    }

    fn carry(&self) -> Vec<u64> {
        crate::planning::generator::ChartGenerator::carry(self.p.generator.as_ref(), &self.block)
    }

    fn restore_carry(&mut self, carry: &[u64]) -> Result<()> {
        let g = self.p.generator.as_ref();
        if let Some(map) =
            crate::planning::generator::ChartGenerator::restore_carry(g, &mut self.block, carry, "a vessel")?
        {
            self.map = Arc::new(map);
        }
        Ok(())
    }
}
