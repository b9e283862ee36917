//! The vessel env's settings as the env uses them: the sensors, what the observation says
//! of the current and of the way to the goal, the rewards, and [`UsvParams`], everything
//! resolved from `[env]`.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::current::CurrentConfig;
use super::current_file;
use super::traffic::{self, ais};
use super::vessel::Vessel;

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

/// `env.action`: what the agent's discrete action is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ActionSpace {
    /// A rudder command of `rudder_commands_deg`, held for the decision.
    #[default]
    Rudder,
    /// A heading offset of `heading_offsets_deg` from the guidance direction
    /// (`env.relative_to`; whatever the observation's `guidance`): the vessel's heading
    /// autopilot (Fossen 2021, Sec. 15.2: PD on the heading error, the yaw rate damping)
    /// turns the desired heading into the nearest rudder command, held for the decision.
    /// "Follow the route" is then the 0 offset, so it need not be learned at every bend.
    Relative,
}

/// `env.relative_to`: the guidance direction a relative action's offset is from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RelativeTo {
    /// LOS's desired heading along the episode's route: the any-angle path with a clearance
    /// from reefs, planned from where the vessel is placed (the chart is known). The 0
    /// offset then is LOS guidance with the gains it was tuned to.
    #[default]
    Route,
    /// The carrot of `geodesic_lookahead`: the distance field's steepest descent, string
    /// pulled over a few cells.
    Carrot,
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
    /// With `train.shield`: added to a decision's reward when the shield overrode the
    /// agent's command (a penalty, negative; 0, the default, leaves the reward as it was).
    /// The agent's own choice is what the replay stores, so the penalty marks it.
    #[serde(skip_serializing_if = "is_zero")]
    pub shield_veto: f64,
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
            shield_veto: 0.0,
        }
    }
}

/// Everything the vessel env needs, resolved from `[env]` (see `UsvEnv::params`).
#[derive(Debug, Clone, PartialEq)]
pub struct UsvParams {
    pub vessel: Vessel,
    pub cell_m: f64,
    /// Rudder commands, rad.
    pub rudder_commands: Vec<f64>,
    /// What an action is (`env.action`).
    pub action: ActionSpace,
    /// With [`ActionSpace::Relative`]: the heading offsets from the guidance direction, rad.
    pub heading_offsets: Vec<f64>,
    /// ... and that guidance direction (`env.relative_to`).
    pub relative_to: RelativeTo,
    pub decision_s: f64,
    pub substeps: usize,
    pub current: CurrentConfig,
    pub sensors: SensorConfig,
    pub guidance: Guidance,
    pub current_observation: CurrentObservation,
    /// `env.shield`: planners' commands pass through it (`planners::shield`).
    pub shield: Option<ShieldConfig>,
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

/// `env.shield`: the safety shield planners' commands pass through
/// (`planners::shield` applies it; the env only carries its settings, and never imports
/// a planner).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShieldConfig {
    /// The floor of the recovery horizon, s: each decision's horizon is this or, when longer,
    /// the time the worst closing target in view needs (time to turn away plus its range over
    /// its closing speed).
    pub horizon_s: f64,
    /// The prediction margin: a predicted contact counts within this much more than the
    /// safety domain, growing with the lookahead.
    #[serde(default)]
    pub margin: ShieldMargin,
    /// How many decisions beyond the horizon the recovery must stay clear, so that the next
    /// decisions again have an accepted command (recursive feasibility to this depth).
    #[serde(default = "ShieldConfig::default_depth")]
    pub depth: usize,
    /// What the shield predicts the current with: `current_observation`'s setting when
    /// absent (what the planner observes), or another (`"none"`: a stress test of a ship
    /// that does not know the current).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current: Option<CurrentObservation>,
    /// Roll out in a copy of the true world (the env's own current and every target's real
    /// future, AIS reports not yet received included), with the fixed horizon and no
    /// feasibility check: the shield before issue #40, an oracle no vessel has, kept to
    /// measure beside the honest one.
    #[serde(default)]
    pub oracle: bool,
}

impl ShieldConfig {
    /// The honest shield with horizon floor `horizon_s` and the default margin and depth.
    pub fn new(horizon_s: f64) -> Self {
        ShieldConfig {
            horizon_s,
            margin: ShieldMargin::default(),
            depth: Self::default_depth(),
            current: None,
            oracle: false,
        }
    }

    fn default_depth() -> usize {
        1
    }

    /// The same settings with the oracle on or off: the benches run both side by side.
    pub fn with_oracle(self, oracle: bool) -> Self {
        ShieldConfig { oracle, ..self }
    }

    /// The two shields a bench measures: the honest one, then the oracle.
    pub fn both(self) -> [ShieldConfig; 2] {
        [self.with_oracle(false), self.with_oracle(true)]
    }
}

/// `env.shield.margin`: how far off a prediction may be, `radius_m + rate_mps x t` at `t`
/// seconds of lookahead: added to the safety domain of every target, and kept from land.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShieldMargin {
    /// At the decision, m.
    pub radius_m: f64,
    /// Its growth, m/s: a bound on the unforeseen drift of the own ship and a target
    /// together (a current not observed, a target's unannounced turn).
    pub rate_mps: f64,
}

impl Default for ShieldMargin {
    /// 10 m, growing at 0.1 m/s (70 m after ten minutes).
    fn default() -> Self {
        ShieldMargin {
            radius_m: 10.0,
            rate_mps: 0.1,
        }
    }
}
