//! Where the targets of an episode come from: ships given one by one, an Imazu problem,
//! random crossing ships and an AIS record (`[env.traffic]`).

use serde::{Deserialize, Serialize};

use super::colregs::ColregRules;
use super::imazu::{imazu, imazu_case};
use super::ship::ShipState;
use super::target::Target;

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
