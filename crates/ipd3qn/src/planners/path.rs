//! `path.json`: one planned path on either env. The fields every path has (who planned it,
//! on which env, whether and why it ended) come first; the env's own track and measures
//! follow, flattened into the same object: [`CellTrack`] for the maze's grid moves,
//! [`VesselTrack`] for the vessel's sailed track.

use serde::{Deserialize, Serialize};

use crate::env::{Cell, EnvName};

/// Why a planned path ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    Goal,
    /// The maze: a move into a blocked cell.
    Obstacle,
    /// The vessel: its hull crossed land.
    Collision,
    /// The vessel: it sailed off the chart.
    LeftChart,
    /// The vessel: a target ship came inside its safety domain.
    TargetCollision,
    StepLimit,
    /// The maze: a cell was visited twice. Under a deterministic policy on a deterministic
    /// chart the vessel would go round forever.
    Loop,
}

impl EndReason {
    /// The name `path.json` and the tables use.
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Goal => "goal",
            EndReason::Obstacle => "obstacle",
            EndReason::Collision => "collision",
            EndReason::LeftChart => "left_chart",
            EndReason::TargetCollision => "target_collision",
            EndReason::StepLimit => "step_limit",
            EndReason::Loop => "loop",
        }
    }
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `path.json`, for a track `T` of either env.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPath<T> {
    /// `learned`, `los` or `search`.
    pub planner: String,
    pub env: EnvName,
    pub reached_goal: bool,
    pub end_reason: EndReason,
    #[serde(flatten)]
    pub track: T,
}

/// The maze's path.
pub type MazePath = PlannedPath<CellTrack>;
/// The vessel's path.
pub type VesselPath = PlannedPath<VesselTrack>;

/// The maze's track: grid moves, against the exact shortest path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellTrack {
    /// From the start, including it.
    pub cells: Vec<Cell>,
    /// Moves (1 straight, sqrt(2) diagonal).
    pub length: f64,
    pub shortest_length: f64,
    pub shortest_path: Vec<Cell>,
    /// `shortest_length / length`: 1 is optimal; 0 when the goal was not reached.
    pub optimality: f64,
}

/// One decision's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackPoint {
    pub north: f64,
    pub east: f64,
    pub psi: f64,
    pub delta: f64,
}

/// The vessel's track, against the any-angle shortest path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VesselTrack {
    /// From the start, one point per decision (and the last where the episode ended).
    pub trajectory: Vec<TrackPoint>,
    /// Sailed over ground, m (integrated over the substeps).
    pub length_m: f64,
    pub time_s: f64,
    /// The any-angle shortest path from the start to the goal's centre, m.
    pub shortest_length_m: f64,
    pub shortest_path_m: Vec<[f64; 2]>,
    /// `length_m / shortest_length_m` when the goal was reached (1 is the shortest possible;
    /// the goal circle lets it dip just below 1); `None` otherwise.
    pub length_ratio: Option<f64>,
    /// `time_s / least_time_s` when the goal was reached (1 is the least time possible,
    /// within the reference's discretisation error); `None` otherwise or without the
    /// reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_ratio: Option<f64>,
    /// The least-time route's time in the same current, to where it enters the goal circle
    /// (as `time_s` counts), s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub least_time_s: Option<f64>,
    /// The least-time route, `[north, east]` m, to the goal's centre.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub least_time_path_m: Vec<[f64; 2]>,
    pub start_m: [f64; 2],
    pub goal_m: [f64; 2],
    /// The target ships met (`[env.traffic]`): their tracks, the closest approach, and each
    /// encounter's COLREGs type and compliance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traffic: Option<crate::env::usv::traffic::TrafficReport>,
    /// With `env.shield`: at how many decisions it changed the planner's command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield_interventions: Option<usize>,
    /// With `env.shield`: the decisions at which it accepted no command (see
    /// `planners::shield`), each with its time and the collision it foresaw.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shield_infeasible: Vec<super::shield::Infeasible>,
}
