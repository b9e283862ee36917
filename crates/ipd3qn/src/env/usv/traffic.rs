//! Other ships (issue #31): target ships on straight courses, the closest point of approach,
//! the COLREGs encounter an own ship is in, and whether it complied.
//!
//! Frame and angles as the vessel env's: metres north and east, headings and courses from
//! north, clockwise, in radians. A ship's velocity is `speed (cos course, sin course)`.
//!
//! **Encounters** (COLREGs Rules 13-15, by sectors as in Tam & Bucknall 2010), from the own
//! ship's side, with `beta` the target's bearing relative to the own heading and `alpha` the
//! own ship's bearing relative to the target's heading (both in `[0, 360)` degrees):
//! - *overtaking* (Rule 13): the own ship comes up from more than 22.5 degrees abaft the
//!   target's beam (`alpha` in `[112.5, 247.5]`): it keeps out of the way;
//! - *being overtaken*: the target comes up from abaft the own beam (`beta` in
//!   `[112.5, 247.5]`): the own ship stands on (Rule 17);
//! - *head-on* (Rule 14): each sees the other ahead, within `head_on_deg` of its bow: both
//!   alter to starboard;
//! - *crossing* (Rule 15): the target on the own starboard side (`beta` in
//!   `(head_on_deg, 112.5)`) makes the own ship give way; on its port side (`beta` in
//!   `(247.5, 360 - head_on_deg)`), stand on (Rule 17).
//!
//! The Imazu problems (Imazu 1987) are built as Sawada et al. (J. Mar. Sci. Technol. 2021)
//! give them and as TU Dresden's `tud_rl` (`MMG_Imazu.py`) implements them: the own ship
//! heads north, every ship reaches one point at the same time, 25 minutes on, and the
//! target's course is the case's. The ship being overtaken sails at 0.7/1.8 of the others'
//! speed (`tud_rl` gives it 0.7 of 1.8 propeller revolutions per second).

use serde::{Deserialize, Serialize};

use super::ais::AisTrack;

/// A ship's position and velocity at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShipState {
    pub north: f64,
    pub east: f64,
    /// Course over ground, rad.
    pub course: f64,
    /// Speed over ground, m/s.
    pub speed: f64,
}

impl ShipState {
    pub fn velocity(&self) -> (f64, f64) {
        (self.speed * self.course.cos(), self.speed * self.course.sin())
    }

    /// Where it is after `t` seconds on its course.
    pub fn after(&self, t: f64) -> ShipState {
        let (vn, ve) = self.velocity();
        ShipState {
            north: self.north + vn * t,
            east: self.east + ve * t,
            ..*self
        }
    }
}

/// The closest point of approach of two ships on constant velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cpa {
    /// The distance at the closest approach (DCPA), m.
    pub distance_m: f64,
    /// When it is, s from now (TCPA); negative when it has passed, 0 when the ships do not
    /// move relative to each other.
    pub time_s: f64,
}

/// The CPA of `target` from `own`: with `p` the target's position relative to the own ship
/// and `v` its relative velocity, `TCPA = -p.v / |v|^2` and `DCPA = |p + v TCPA|`.
pub fn cpa(own: &ShipState, target: &ShipState) -> Cpa {
    let (pn, pe) = (target.north - own.north, target.east - own.east);
    let ((an, ae), (bn, be)) = (own.velocity(), target.velocity());
    let (vn, ve) = (bn - an, be - ae);
    let v2 = vn * vn + ve * ve;
    if v2 < 1e-12 {
        return Cpa {
            distance_m: pn.hypot(pe),
            time_s: 0.0,
        };
    }
    let t = -(pn * vn + pe * ve) / v2;
    Cpa {
        distance_m: (pn + vn * t).hypot(pe + ve * t),
        time_s: t,
    }
}

/// The bearing of `to` from `from`, relative to `heading`, degrees in `[0, 360)`.
pub fn relative_bearing_deg(from: (f64, f64), heading: f64, to: (f64, f64)) -> f64 {
    let absolute = (to.1 - from.1).atan2(to.0 - from.0);
    (absolute - heading).to_degrees().rem_euclid(360.0)
}

/// The encounter an own ship is in, by COLREGs Rules 13-15.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Encounter {
    HeadOn,
    CrossingGiveWay,
    CrossingStandOn,
    Overtaking,
    BeingOvertaken,
}

impl Encounter {
    pub const ALL: [Encounter; 5] = [
        Encounter::HeadOn,
        Encounter::CrossingGiveWay,
        Encounter::CrossingStandOn,
        Encounter::Overtaking,
        Encounter::BeingOvertaken,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Encounter::HeadOn => "head-on",
            Encounter::CrossingGiveWay => "crossing give-way",
            Encounter::CrossingStandOn => "crossing stand-on",
            Encounter::Overtaking => "overtaking",
            Encounter::BeingOvertaken => "being overtaken",
        }
    }

    /// Whether the own ship must keep out of the way (Rules 14-16), else stand on (Rule 17).
    pub fn gives_way(self) -> bool {
        matches!(
            self,
            Encounter::HeadOn | Encounter::CrossingGiveWay | Encounter::Overtaking
        )
    }
}

/// The thresholds of the classification and of compliance (`[env.traffic.colregs]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ColregRules {
    /// Head-on: each ship within this many degrees of the other's bow (Rule 14's "ahead or
    /// nearly ahead").
    pub head_on_deg: f64,
    /// A give-way ship's starboard alteration of course, at least this many degrees (Rule 8:
    /// "large enough to be readily apparent"), ...
    pub give_way_alteration_deg: f64,
    /// ... reached before the range falls below this, m (Rules 8 and 16: "early").
    pub give_way_range_m: f64,
    /// In a head-on encounter a turn to port of more than this many degrees breaks Rule 14.
    pub port_turn_tolerance_deg: f64,
    /// A stand-on ship keeps its course within this many degrees (Rule 17(a)(i)) ...
    pub stand_on_tolerance_deg: f64,
    /// ... until the range falls below this, m, where Rule 17(a)(ii) and (b) let it act.
    pub stand_on_range_m: f64,
    /// An encounter begins when a target within this range, m, ...
    pub encounter_range_m: f64,
    /// ... will pass closer than this, m (risk of collision, Rule 7).
    pub risk_dcpa_m: f64,
}

impl Default for ColregRules {
    fn default() -> Self {
        ColregRules {
            head_on_deg: 6.0,
            give_way_alteration_deg: 30.0,
            give_way_range_m: 3704.0,
            port_turn_tolerance_deg: 5.0,
            stand_on_tolerance_deg: 10.0,
            stand_on_range_m: 1852.0,
            encounter_range_m: 11_112.0,
            risk_dcpa_m: 926.0,
        }
    }
}

/// The encounter of `own` with `target` by the sectors above.
pub fn classify(own: &ShipState, target: &ShipState, rules: &ColregRules) -> Encounter {
    let (o, t) = ((own.north, own.east), (target.north, target.east));
    let beta = relative_bearing_deg(o, own.course, t);
    let alpha = relative_bearing_deg(t, target.course, o);
    let abaft = |b: f64| (112.5..=247.5).contains(&b);
    let ahead = |b: f64| b <= rules.head_on_deg || b >= 360.0 - rules.head_on_deg;
    if abaft(alpha) {
        Encounter::Overtaking
    } else if abaft(beta) {
        Encounter::BeingOvertaken
    } else if ahead(beta) && ahead(alpha) {
        Encounter::HeadOn
    } else if beta < 180.0 {
        Encounter::CrossingGiveWay
    } else {
        Encounter::CrossingStandOn
    }
}

/// One instant of an encounter: both ships, as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub own: ShipState,
    /// The own ship's heading, rad (its course through the water; what the rules judge).
    pub own_heading: f64,
    pub target: ShipState,
}

/// Whether the own ship complied in one encounter, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Compliance {
    pub encounter: Encounter,
    pub complied: bool,
    /// The closest the ships came, m.
    pub min_range_m: f64,
    pub reason: String,
}

/// The signed change of heading from `from` to `to`, degrees in `(-180, 180]`
/// (positive: to starboard).
fn turn_deg(from: f64, to: f64) -> f64 {
    let d = (to - from).to_degrees().rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// Judges an encounter classified at `samples[0]` over the samples that follow it.
pub fn comply(encounter: Encounter, samples: &[Sample], rules: &ColregRules) -> Compliance {
    let range = |s: &Sample| (s.target.north - s.own.north).hypot(s.target.east - s.own.east);
    let min_range_m = samples.iter().map(range).fold(f64::INFINITY, f64::min);
    if samples.is_empty() {
        return Compliance {
            encounter,
            complied: true,
            min_range_m,
            reason: "no samples".into(),
        };
    }
    // The heading's change since the first sample, unwrapped (summed decision by decision, so
    // that a starboard turn past 180 degrees is not read as one to port).
    let mut turned = vec![0.0];
    for w in samples.windows(2) {
        let last = turned[turned.len() - 1];
        turned.push(last + turn_deg(w[0].own_heading, w[1].own_heading));
    }
    // The samples until the closest approach: what the own ship did to avoid it.
    let closest = samples
        .iter()
        .enumerate()
        .min_by(|a, b| range(a.1).total_cmp(&range(b.1)))
        .map_or(0, |(i, _)| i);
    let before_cpa = &samples[..=closest];
    let (complied, reason) = if encounter.gives_way() {
        // An encounter that begins inside give_way_range_m (a target that starts close, or
        // closes slowly from abeam) cannot be met "before" it: then the alteration counts
        // anywhere before the CPA.
        let early = if range(&samples[0]) >= rules.give_way_range_m {
            rules.give_way_range_m
        } else {
            0.0
        };
        let starboard = before_cpa
            .iter()
            .zip(&turned)
            .filter(|(s, _)| range(s) >= early)
            .map(|(_, t)| *t)
            .fold(f64::NEG_INFINITY, f64::max);
        let port = turned[..=closest].iter().copied().fold(0.0, f64::min);
        if encounter == Encounter::HeadOn && port < -rules.port_turn_tolerance_deg {
            (
                false,
                format!("turned {:.0} deg to port in a head-on encounter (Rule 14)", -port),
            )
        } else if starboard >= rules.give_way_alteration_deg {
            (
                true,
                if early > 0.0 {
                    format!(
                        "altered {starboard:.0} deg to starboard before {:.0} m",
                        rules.give_way_range_m
                    )
                } else {
                    format!(
                        "altered {starboard:.0} deg to starboard before the CPA (the encounter began inside {:.0} m)",
                        rules.give_way_range_m
                    )
                },
            )
        } else {
            let most = if starboard.is_finite() { starboard } else { 0.0 };
            (
                false,
                format!(
                    "altered at most {most:.0} deg to starboard before {:.0} m, short of {:.0} deg (Rules 8 and 16)",
                    rules.give_way_range_m, rules.give_way_alteration_deg
                ),
            )
        }
    } else {
        let held = before_cpa
            .iter()
            .zip(&turned)
            .filter(|(s, _)| range(s) >= rules.stand_on_range_m)
            .map(|(_, t)| t.abs())
            .fold(0.0, f64::max);
        if held <= rules.stand_on_tolerance_deg {
            (
                true,
                format!(
                    "kept its course within {held:.0} deg until {:.0} m",
                    rules.stand_on_range_m
                ),
            )
        } else {
            (
                false,
                format!(
                    "changed course by {held:.0} deg before {:.0} m (Rule 17)",
                    rules.stand_on_range_m
                ),
            )
        }
    };
    Compliance {
        encounter,
        complied,
        min_range_m,
        reason,
    }
}

/// What a planned path met: each target's track and its encounter (`path.json`'s `traffic`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrafficReport {
    /// The closest any target came, m.
    pub min_range_m: f64,
    pub targets: Vec<TargetReport>,
}

/// One target over a planned path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetReport {
    /// `[north, east]` m, one point per decision.
    pub track_m: Vec<[f64; 2]>,
    /// The closest it came, m.
    pub min_range_m: f64,
    /// The encounter, when one began: the first decision at which the target was within
    /// `encounter_range_m` and would pass closer than `risk_dcpa_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub encounter: Option<EncounterReport>,
}

/// An encounter, classified when it began and judged over the rest of the path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EncounterReport {
    pub kind: Encounter,
    pub begins_s: f64,
    pub complied: bool,
    pub reason: String,
}

/// The report of `samples` (one list per target, one sample per decision).
pub fn report(samples: &[Vec<Sample>], rules: &ColregRules) -> TrafficReport {
    let range = |s: &Sample| (s.target.north - s.own.north).hypot(s.target.east - s.own.east);
    let targets: Vec<TargetReport> = samples
        .iter()
        .map(|list| {
            let min_range_m = list.iter().map(range).fold(f64::INFINITY, f64::min);
            let heading = |s: &Sample| ShipState {
                course: s.own_heading,
                ..s.own
            };
            let begins = list.iter().position(|s| {
                let c = cpa(&s.own, &s.target);
                range(s) <= rules.encounter_range_m && c.time_s > 0.0 && c.distance_m < rules.risk_dcpa_m
            });
            let encounter = begins.map(|k| {
                let kind = classify(&heading(&list[k]), &list[k].target, rules);
                let judged = comply(kind, &list[k..], rules);
                EncounterReport {
                    kind,
                    begins_s: list[k].time_s,
                    complied: judged.complied,
                    reason: judged.reason,
                }
            });
            TargetReport {
                track_m: list.iter().map(|s| [s.target.north, s.target.east]).collect(),
                min_range_m,
                encounter,
            }
        })
        .collect();
    TrafficReport {
        min_range_m: targets.iter().map(|t| t.min_range_m).fold(f64::INFINITY, f64::min),
        targets,
    }
}

/// The overtaken ship's speed in the Imazu cases, as a fraction of the others'.
pub const IMAZU_OVERTAKEN_SPEED: f64 = 0.7 / 1.8;

/// Time from the start to the common point, s (25 minutes).
pub const IMAZU_TIME_S: f64 = 25.0 * 60.0;

/// The targets' courses (degrees) of Imazu case `n` (1 to 22), as `tud_rl` gives them; a
/// course of 0 is the ship the own ship overtakes.
pub fn imazu_courses(n: usize) -> Option<&'static [f64]> {
    const CASES: [&[f64]; 22] = [
        &[180.0],
        &[270.0],
        &[0.0],
        &[45.0],
        &[180.0, 270.0],
        &[350.0, 315.0],
        &[0.0, 315.0],
        &[180.0, 270.0],
        &[330.0, 270.0],
        &[270.0, 15.0],
        &[90.0, 330.0],
        &[180.0, 315.0, 350.0],
        &[180.0, 10.0, 45.0],
        &[350.0, 315.0, 270.0],
        &[0.0, 315.0, 270.0],
        &[45.0, 90.0, 270.0],
        &[0.0, 10.0, 315.0],
        &[225.0, 345.0, 330.0],
        &[15.0, 345.0, 225.0],
        &[0.0, 345.0, 270.0],
        &[345.0, 15.0, 270.0],
        &[0.0, 315.0, 270.0],
    ];
    n.checked_sub(1).and_then(|i| CASES.get(i).copied())
}

/// Imazu case `n`: the own ship at `own` heading north at `own_speed`, and the targets'
/// states at the start, at `speed` (the overtaken one slower), each reaching the own ship's
/// position of [`IMAZU_TIME_S`] on at that moment.
pub fn imazu(n: usize, own: (f64, f64), own_speed: f64, speed: f64) -> Option<Vec<ShipState>> {
    let courses = imazu_courses(n)?;
    let meet = (own.0 + own_speed * IMAZU_TIME_S, own.1);
    Some(
        courses
            .iter()
            .map(|&deg| {
                let course = deg.to_radians();
                let v = if deg == 0.0 {
                    speed * IMAZU_OVERTAKEN_SPEED
                } else {
                    speed
                };
                ShipState {
                    north: meet.0 - v * course.cos() * IMAZU_TIME_S,
                    east: meet.1 - v * course.sin() * IMAZU_TIME_S,
                    course,
                    speed: v,
                }
            })
            .collect(),
    )
}

/// `[env.traffic]`: the target ships of every episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrafficConfig {
    /// Target ships given one by one (`[[env.traffic.ship]]`).
    #[serde(default, rename = "ship", skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<TargetShipConfig>,
    /// One of the 22 Imazu problems, `"imazu-1"` to `"imazu-22"`, placed about the own
    /// ship's start and heading: every ship reaches the point 25 minutes ahead of the own
    /// ship at the same moment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<String>,
    /// The targets' speed in a scenario, m/s (default: the own ship's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario_speed_mps: Option<f64>,
    /// The own ship's safety domain: a circle of this many own-ship lengths. A target's hull
    /// (a circle of half its length) touching it is a collision (the episode ends, with the
    /// collision reward).
    #[serde(default = "default_domain_lengths")]
    pub domain_lengths: f64,
    /// How many targets the observation gives: the nearest within `range_m`.
    #[serde(default = "default_observed")]
    pub observed: usize,
    /// How far the own ship sees targets, m (AIS and radar reach farther than the beams that
    /// find land; default: the sensors' range). Their positions and DCPA are observed over it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_m: Option<f64>,
    /// The COLREGs thresholds of the encounters a planned path reports (`path.json`'s
    /// `traffic`), and of the reactive targets' give-way rule.
    #[serde(default)]
    pub colregs: ColregRules,
    /// Ships drawn every episode from its rng, each on a course that crosses the own ship's
    /// free-water route to the goal when the own ship gets there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<RandomTraffic>,
    /// An AIS-like CSV (`mmsi,time_s,lon,lat,sog_kn,cog_deg`, WGS84) on a georeferenced
    /// chart: each ship moves between its reports linearly in time, and is on the chart only
    /// within them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ais: Option<std::path::PathBuf>,
    /// With `ais`: the file's `time_s` at which the episode starts (default: its earliest
    /// report).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ais_start_s: Option<f64>,
    /// Whether targets give way by a simple rule: a target that must keep out of the own
    /// ship's way (it sees a head-on, a crossing with the own ship on its starboard side, or
    /// it is overtaking), once that encounter begins (`colregs.encounter_range_m`,
    /// `colregs.risk_dcpa_m`), alters `colregs.give_way_alteration_deg` to starboard and
    /// resumes its course or its waypoints when the own ship has passed (TCPA below 0).
    /// AIS ships sail as recorded. Default false: targets hold their course, as in the Imazu
    /// tests.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub reactive: bool,
}

/// `env.traffic.random`: how many ships, how fast.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomTraffic {
    /// `[min, max]`: how many ships an episode has, uniform, both included.
    pub ships: [usize; 2],
    /// `[lo, hi]` m/s: each ship's speed, uniform.
    pub speed_mps: [f64; 2],
    /// Each ship's length, m.
    #[serde(default = "default_length")]
    pub length_m: f64,
}

impl RandomTraffic {
    /// The episode's ships, drawn from `rng` about `route`: the own ship's way to the goal,
    /// `(north, east)` m from its start, sailed at `speed`. Each ship (count, then for each
    /// one where along the route, course, speed, in that order) picks a point between a
    /// quarter and three quarters of the route's length, a course uniform over the compass
    /// and a speed in `speed_mps`, and starts where that course and speed bring it to the
    /// point when the own ship, at its speed through the water, gets there: a collision
    /// course unless someone alters.
    pub fn draw(&self, rng: &mut dyn rand::RngCore, route: &[(f64, f64)], speed: f64) -> Vec<Target> {
        use rand::Rng;
        let [lo, hi] = self.ships;
        let count = rng.random_range(lo..=hi);
        let legs: Vec<f64> = route
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .collect();
        let total: f64 = legs.iter().sum();
        (0..count)
            .map(|_| {
                let along = total * rng.random_range(0.25..=0.75);
                let course = rng.random::<f64>() * std::f64::consts::TAU;
                let [vlo, vhi] = self.speed_mps;
                let v = if vhi > vlo { rng.random_range(vlo..=vhi) } else { vlo };
                let point = point_along(route, &legs, along);
                let t = along / speed.max(1e-9);
                let state = ShipState {
                    north: point.0 - v * course.cos() * t,
                    east: point.1 - v * course.sin() * t,
                    course,
                    speed: v,
                };
                Target::new(state, self.length_m, Vec::new())
            })
            .collect()
    }
}

/// The point `along` metres down the polyline `route` (`legs` its legs' lengths).
fn point_along(route: &[(f64, f64)], legs: &[f64], mut along: f64) -> (f64, f64) {
    for (w, &len) in route.windows(2).zip(legs) {
        if along <= len && len > 0.0 {
            let f = along / len;
            return (w[0].0 + f * (w[1].0 - w[0].0), w[0].1 + f * (w[1].1 - w[0].1));
        }
        along -= len;
    }
    route.last().copied().unwrap_or((0.0, 0.0))
}

fn default_domain_lengths() -> f64 {
    1.0
}

fn default_observed() -> usize {
    3
}

/// `[[env.traffic.ship]]`: a target ship on a constant course, or along waypoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TargetShipConfig {
    /// Where it starts, `[north, east]` m in the chart's frame.
    pub start: [f64; 2],
    /// Speed over ground, m/s.
    pub speed_mps: f64,
    /// Its course, degrees from north (not beside `waypoints`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub course_deg: Option<f64>,
    /// `[[north, east], ...]` m: it sails from `start` to each in turn, then on along the last
    /// leg.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waypoints: Vec<[f64; 2]>,
    /// Its length, m: a collision is its hull (a circle of half this) touching the own
    /// ship's safety domain.
    #[serde(default = "default_length")]
    pub length_m: f64,
}

fn default_length() -> f64 {
    100.0
}

/// The length of an AIS ship, m (the CSV has no length column): the default target's.
pub const AIS_LENGTH_M: f64 = 100.0;

/// A target ship under way: where it is and where it goes next.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub state: ShipState,
    pub length_m: f64,
    waypoints: Vec<[f64; 2]>,
    /// An AIS ship's recorded track and the file's time now.
    ais: Option<(std::sync::Arc<AisTrack>, f64)>,
    /// Whether it is on the chart now (an AIS ship is only within its reports).
    present: bool,
    /// With `reactive`: the course it held before it gave way, while it is giving way.
    gave_way_from: Option<f64>,
}

impl Target {
    pub fn new(state: ShipState, length_m: f64, waypoints: Vec<[f64; 2]>) -> Target {
        let mut t = Target {
            state,
            length_m,
            waypoints,
            ais: None,
            present: true,
            gave_way_from: None,
        };
        t.aim();
        t
    }

    /// An AIS ship of `length_m` along `track`, from the file's `time_s`.
    pub fn recorded(track: std::sync::Arc<AisTrack>, time_s: f64, length_m: f64) -> Target {
        let state = track.at(time_s);
        Target {
            state: state.unwrap_or(ShipState {
                north: 0.0,
                east: 0.0,
                course: 0.0,
                speed: 0.0,
            }),
            length_m,
            waypoints: Vec::new(),
            present: state.is_some(),
            ais: Some((track, time_s)),
            gave_way_from: None,
        }
    }

    /// Whether it is on the chart now.
    pub fn present(&self) -> bool {
        self.present
    }

    /// Whether it is giving way now (`reactive`).
    pub fn giving_way(&self) -> bool {
        self.gave_way_from.is_some()
    }

    /// The simple give-way rule of `reactive` (see [`TrafficConfig::reactive`]), judged once
    /// a decision against the own ship `own`.
    pub fn react(&mut self, own: &ShipState, rules: &ColregRules) {
        if self.ais.is_some() || !self.present {
            return;
        }
        let c = cpa(&self.state, own);
        match self.gave_way_from {
            None => {
                let range = (own.north - self.state.north).hypot(own.east - self.state.east);
                let risk = range <= rules.encounter_range_m && c.time_s > 0.0 && c.distance_m < rules.risk_dcpa_m;
                if risk && classify(&self.state, own, rules).gives_way() {
                    self.gave_way_from = Some(self.state.course);
                    self.state.course += rules.give_way_alteration_deg.to_radians();
                }
            }
            Some(course) if c.time_s < 0.0 => {
                self.gave_way_from = None;
                self.state.course = course;
                self.aim();
            }
            Some(_) => {}
        }
    }

    /// Points the course at the next waypoint.
    fn aim(&mut self) {
        if let Some(&[n, e]) = self.waypoints.first() {
            self.state.course = (e - self.state.east).atan2(n - self.state.north);
        }
    }

    /// Sails `dt` seconds: along its course, turning at each waypoint it reaches (an AIS ship
    /// along its record; one giving way holds its altered course).
    pub fn advance(&mut self, mut dt: f64) {
        if let Some((track, time_s)) = &mut self.ais {
            *time_s += dt;
            match track.at(*time_s) {
                Some(s) => (self.state, self.present) = (s, true),
                None => self.present = false,
            }
            return;
        }
        if self.gave_way_from.is_some() {
            self.state = self.state.after(dt);
            return;
        }
        while dt > 0.0 {
            let Some(&[n, e]) = self.waypoints.first() else {
                self.state = self.state.after(dt);
                return;
            };
            let left = (n - self.state.north).hypot(e - self.state.east);
            let time_to = left / self.state.speed.max(1e-9);
            if time_to > dt {
                self.state = self.state.after(dt);
                return;
            }
            self.state.north = n;
            self.state.east = e;
            dt -= time_to;
            let course = self.state.course;
            self.waypoints.remove(0);
            self.aim();
            if self.waypoints.is_empty() {
                // On along the last leg.
                self.state.course = course;
            }
        }
    }
}

impl TrafficConfig {
    /// Checks the values; a failure names the key.
    pub fn check(&self) -> std::result::Result<(), (String, String)> {
        if let Some(s) = &self.scenario
            && imazu_case(s).is_none()
        {
            return Err((
                format!("env.traffic.scenario = {s:?} is not a scenario"),
                "give \"imazu-1\" to \"imazu-22\" (the Imazu problems), or [[env.traffic.ship]] tables".into(),
            ));
        }
        if !(self.domain_lengths.is_finite() && self.domain_lengths > 0.0) {
            return Err((
                format!("env.traffic.domain_lengths = {} must be positive", self.domain_lengths),
                "the safety domain's radius in own-ship lengths, e.g. 1.0".into(),
            ));
        }
        for (i, ship) in self.ships.iter().enumerate() {
            let at = format!("env.traffic.ship[{i}]");
            if !(ship.length_m.is_finite() && ship.length_m > 0.0) {
                return Err((
                    format!("{at}.length_m = {} must be positive", ship.length_m),
                    "a length in m".into(),
                ));
            }
            if !(ship.speed_mps.is_finite() && ship.speed_mps >= 0.0) {
                return Err((
                    format!("{at}.speed_mps = {} must be at least 0", ship.speed_mps),
                    "a speed in m/s".into(),
                ));
            }
            if ship.course_deg.is_some() != ship.waypoints.is_empty() {
                return Err((
                    format!("{at} needs exactly one of course_deg and waypoints"),
                    "give course_deg = 90.0, or waypoints = [[n, e], ...]".into(),
                ));
            }
            if !ship
                .start
                .iter()
                .chain(ship.waypoints.iter().flatten())
                .all(|v| v.is_finite())
            {
                return Err((
                    format!("{at}: a position is not finite"),
                    "positions are [north, east] metres".into(),
                ));
            }
        }
        if let Some(r) = self.range_m
            && !(r.is_finite() && r > 0.0)
        {
            return Err((
                format!("env.traffic.range_m = {r} must be positive"),
                "how far targets are seen, m, e.g. 12000.0 (beyond colregs.encounter_range_m)".into(),
            ));
        }
        if let Some(r) = &self.random {
            let ([n0, n1], [v0, v1]) = (r.ships, r.speed_mps);
            if n0 > n1 {
                return Err((
                    format!("env.traffic.random.ships = [{n0}, {n1}] has its minimum above its maximum"),
                    "give [min, max], e.g. ships = [1, 3]".into(),
                ));
            }
            if !(v0.is_finite() && v1.is_finite() && 0.0 < v0 && v0 <= v1) {
                return Err((
                    format!("env.traffic.random.speed_mps = [{v0}, {v1}] is not a range of positive speeds"),
                    "give [lo, hi] m/s with 0 < lo <= hi, e.g. speed_mps = [3.0, 8.0]".into(),
                ));
            }
            if !(r.length_m.is_finite() && r.length_m > 0.0) {
                return Err((
                    format!("env.traffic.random.length_m = {} must be positive", r.length_m),
                    "a length in m".into(),
                ));
            }
        }
        if let Some(t) = self.ais_start_s {
            if self.ais.is_none() {
                return Err((
                    format!("env.traffic.ais_start_s = {t} is read only with env.traffic.ais"),
                    "give env.traffic.ais = \"tracks.csv\", or remove ais_start_s".into(),
                ));
            }
            if !t.is_finite() {
                return Err((
                    format!("env.traffic.ais_start_s = {t} is not a time"),
                    "a time in the file's time_s, s".into(),
                ));
            }
        }
        if let Some(v) = self.scenario_speed_mps
            && !(v.is_finite() && v > 0.0)
        {
            return Err((
                format!("env.traffic.scenario_speed_mps = {v} must be positive"),
                "a speed in m/s".into(),
            ));
        }
        Ok(())
    }

    /// The episode's targets, for an own ship of `own_length_m` starting at `own` with heading
    /// `psi` and speed `speed`.
    pub fn targets(&self, own: (f64, f64), psi: f64, speed: f64, own_length_m: f64) -> Vec<Target> {
        let mut out: Vec<Target> = self
            .ships
            .iter()
            .map(|s| {
                let state = ShipState {
                    north: s.start[0],
                    east: s.start[1],
                    course: s.course_deg.unwrap_or(0.0).to_radians(),
                    speed: s.speed_mps,
                };
                Target::new(state, s.length_m, s.waypoints.clone())
            })
            .collect();
        if let Some(n) = self.scenario.as_deref().and_then(imazu_case) {
            // The case north-up about the origin, turned to the own heading and moved to the
            // own start.
            let (sin, cos) = psi.sin_cos();
            for t in imazu(n, (0.0, 0.0), speed, self.scenario_speed_mps.unwrap_or(speed)).expect("checked") {
                let state = ShipState {
                    north: own.0 + t.north * cos - t.east * sin,
                    east: own.1 + t.north * sin + t.east * cos,
                    course: t.course + psi,
                    speed: t.speed,
                };
                // As in tud_rl, every ship of a case is the own ship's size.
                out.push(Target::new(state, own_length_m, Vec::new()));
            }
        }
        out
    }
}

/// `"imazu-N"` as N, 1 to 22.
pub fn imazu_case(name: &str) -> Option<usize> {
    let n: usize = name.strip_prefix("imazu-")?.parse().ok()?;
    imazu_courses(n).map(|_| n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ship(north: f64, east: f64, course_deg: f64, speed: f64) -> ShipState {
        ShipState {
            north,
            east,
            course: course_deg.to_radians(),
            speed,
        }
    }

    /// Two ships on constant velocities against the closed form, worked by hand: own at the
    /// origin north at 5 m/s, the target 1000 m north and 1000 m east heading west at 5 m/s.
    /// Relative position (1000, 1000), relative velocity (-5, -5): they meet, TCPA 200 s.
    /// Heading south-west at 10 m/s instead: relative velocity (-12.07, -7.07) m/s.
    #[test]
    fn cpa_and_tcpa_equal_their_closed_forms() {
        let own = ship(0.0, 0.0, 0.0, 5.0);
        let c = cpa(&own, &ship(1000.0, 1000.0, 270.0, 5.0));
        assert!((c.time_s - 200.0).abs() < 1e-9 && c.distance_m < 1e-6, "{c:?}");
        let target = ship(1000.0, 1000.0, 225.0, 10.0);
        let (vn, ve) = (-10.0 * 0.5f64.sqrt() - 5.0, -10.0 * 0.5f64.sqrt());
        let t = -(1000.0 * vn + 1000.0 * ve) / (vn * vn + ve * ve);
        let d = (1000.0 + vn * t).hypot(1000.0 + ve * t);
        let c = cpa(&own, &target);
        assert!(
            (c.time_s - t).abs() < 1e-9 && (c.distance_m - d).abs() < 1e-9,
            "{c:?} against {t} {d}"
        );
        // The CPA is the minimum of the distance over time.
        let at = |s: f64| {
            let (a, b) = (own.after(s), target.after(s));
            (a.north - b.north).hypot(a.east - b.east)
        };
        assert!(at(t) <= at(t - 1.0) && at(t) <= at(t + 1.0));
        // Parallel at one speed: no relative motion, TCPA 0, DCPA the range.
        let c = cpa(&own, &ship(0.0, 300.0, 0.0, 5.0));
        assert_eq!((c.time_s, c.distance_m), (0.0, 300.0));
        // Diverging: TCPA negative.
        assert!(cpa(&own, &ship(-1000.0, 0.0, 180.0, 5.0)).time_s < 0.0);
    }

    /// Each Imazu case's encounters. The expected types are worked out by hand from the
    /// geometry: with equal speeds V and a target course h, the target starts at
    /// `V T (1 - cos h, -sin h)` from the own ship, at the relative bearing
    /// `atan2(-sin h, 1 - cos h)`: 0 for h = 180 (head-on), 45 for 270, 67.5 for 315, 75 for
    /// 330, 82.5 for 345, 85 for 350 and 22.5 for 225 (starboard: give way), and -45 for 90,
    /// -67.5 for 45, -82.5 for 15 and -85 for 10 (port: stand on); h = 0 is the slower ship
    /// dead ahead, which the own ship overtakes.
    #[test]
    fn the_imazu_cases_are_classified_as_their_geometry_says() {
        use Encounter::{CrossingGiveWay as Gw, CrossingStandOn as So, HeadOn as Ho, Overtaking as Ot};
        let expected: [&[Encounter]; 22] = [
            &[Ho],
            &[Gw],
            &[Ot],
            &[So],
            &[Ho, Gw],
            &[Gw, Gw],
            &[Ot, Gw],
            &[Ho, Gw],
            &[Gw, Gw],
            &[Gw, So],
            &[So, Gw],
            &[Ho, Gw, Gw],
            &[Ho, So, So],
            &[Gw, Gw, Gw],
            &[Ot, Gw, Gw],
            &[So, So, Gw],
            &[Ot, So, Gw],
            &[Gw, Gw, Gw],
            &[So, Gw, Gw],
            &[Ot, Gw, Gw],
            &[Gw, So, Gw],
            &[Ot, Gw, Gw],
        ];
        let rules = ColregRules::default();
        let speed = 7.7;
        let own = ship(0.0, 0.0, 0.0, speed);
        for (n, want) in (1..=22).zip(expected) {
            let targets = imazu(n, (0.0, 0.0), speed, speed).unwrap();
            let got: Vec<Encounter> = targets.iter().map(|t| classify(&own, t, &rules)).collect();
            assert_eq!(got, want, "Imazu case {n}");
            // Every target is on a collision course: it reaches the own ship's point at the
            // common time.
            for t in &targets {
                let c = cpa(&own, t);
                assert!(
                    c.distance_m < 1e-6 && (c.time_s - IMAZU_TIME_S).abs() < 1e-6,
                    "case {n}: {c:?}"
                );
            }
        }
        assert!(imazu(0, (0.0, 0.0), speed, speed).is_none() && imazu(23, (0.0, 0.0), speed, speed).is_none());
    }

    /// The samples of an own ship that sails north and changes heading by `turn(t)` degrees,
    /// against a target on its course.
    fn samples(target: ShipState, turn: impl Fn(f64) -> f64) -> Vec<Sample> {
        let mut own = ship(0.0, 0.0, 0.0, 7.7);
        (0..=150)
            .map(|k| {
                let t = 10.0 * k as f64;
                own.course = turn(t).to_radians();
                let s = Sample {
                    time_s: t,
                    own,
                    own_heading: own.course,
                    target: target.after(t),
                };
                // On to the next sample, 10 s later, on this heading.
                own = own.after(10.0);
                s
            })
            .collect()
    }

    #[test]
    fn a_turn_to_port_in_a_head_on_encounter_does_not_comply() {
        let rules = ColregRules::default();
        let target = imazu(1, (0.0, 0.0), 7.7, 7.7).unwrap()[0];
        let own = ship(0.0, 0.0, 0.0, 7.7);
        assert_eq!(classify(&own, &target, &rules), Encounter::HeadOn);
        // Port 40 degrees from 300 s on.
        let port = comply(
            Encounter::HeadOn,
            &samples(target, |t| if t >= 300.0 { -40.0 } else { 0.0 }),
            &rules,
        );
        assert!(!port.complied && port.reason.contains("port"), "{port:?}");
        // Starboard 40 degrees from 300 s on, while still 10 km off.
        let starboard = comply(
            Encounter::HeadOn,
            &samples(target, |t| if t >= 300.0 { 40.0 } else { 0.0 }),
            &rules,
        );
        assert!(starboard.complied, "{starboard:?}");
        // Holding course: no alteration, not compliant, and the ships meet.
        let held = comply(Encounter::HeadOn, &samples(target, |_| 0.0), &rules);
        assert!(!held.complied && held.min_range_m < 100.0, "{held:?}");
    }

    /// Imazu 6's first target (course 350) starts 2 km off the own starboard beam, inside the
    /// 2 NM by which a give-way alteration is due: then the alteration counts until the CPA.
    #[test]
    fn a_give_way_encounter_that_begins_close_is_judged_until_the_cpa() {
        let rules = ColregRules::default();
        let target = imazu(6, (0.0, 0.0), 7.7, 7.7).unwrap()[0];
        let own = ship(0.0, 0.0, 0.0, 7.7);
        assert!(target.north.hypot(target.east) < rules.give_way_range_m);
        assert_eq!(classify(&own, &target, &rules), Encounter::CrossingGiveWay);
        let turned = comply(
            Encounter::CrossingGiveWay,
            &samples(target, |t| if t >= 100.0 { 35.0 } else { 0.0 }),
            &rules,
        );
        assert!(
            turned.complied && turned.reason.contains("before the CPA"),
            "{turned:?}"
        );
        let held = comply(Encounter::CrossingGiveWay, &samples(target, |_| 0.0), &rules);
        assert!(!held.complied, "{held:?}");
    }

    #[test]
    fn a_stand_on_ship_complies_by_keeping_its_course() {
        let rules = ColregRules::default();
        let target = imazu(4, (0.0, 0.0), 7.7, 7.7).unwrap()[0];
        assert_eq!(
            classify(&ship(0.0, 0.0, 0.0, 7.7), &target, &rules),
            Encounter::CrossingStandOn
        );
        assert!(comply(Encounter::CrossingStandOn, &samples(target, |_| 0.0), &rules).complied);
        let turned = comply(
            Encounter::CrossingStandOn,
            &samples(target, |t| if t > 200.0 { 30.0 } else { 0.0 }),
            &rules,
        );
        assert!(!turned.complied && turned.reason.contains("Rule 17"), "{turned:?}");
    }

    #[test]
    fn being_overtaken_and_the_sectors_edges() {
        let rules = ColregRules::default();
        let own = ship(0.0, 0.0, 0.0, 3.0);
        // A faster ship coming up from dead astern.
        assert_eq!(
            classify(&own, &ship(-2000.0, 0.0, 0.0, 8.0), &rules),
            Encounter::BeingOvertaken
        );
        // A target 5 degrees off the bow on a reciprocal course is head-on; at 10 it is a
        // crossing (starboard: give way).
        let at = |deg: f64, course: f64| {
            let b = deg.to_radians();
            ship(5000.0 * b.cos(), 5000.0 * b.sin(), course, 7.7)
        };
        assert_eq!(classify(&own, &at(5.0, 185.0), &rules), Encounter::HeadOn);
        assert_eq!(classify(&own, &at(10.0, 190.0), &rules), Encounter::CrossingGiveWay);
        assert_eq!(classify(&own, &at(-10.0, 170.0), &rules), Encounter::CrossingStandOn);
        assert_eq!(Encounter::ALL.iter().filter(|e| e.gives_way()).count(), 3);
    }
}
