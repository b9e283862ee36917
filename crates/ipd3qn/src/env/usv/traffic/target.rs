//! A target ship under way: along its course or waypoints, along its AIS record, and
//! giving way by a simple rule when `reactive`.

use super::ais::AisTrack;
use super::colregs::{ColregRules, classify};
use super::ship::{ShipState, cpa};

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

    /// The target as the own ship knows it now, to predict with: at constant velocity from
    /// its last report at or before now, with no waypoints and no give-way rule (which the
    /// own ship cannot know). A ship seen directly (not by AIS) reports its state now; an
    /// AIS ship its last report's position, SOG and COG, carried to now. A ship not yet
    /// reported stays unknown (absent) for the whole prediction.
    pub fn known(&self) -> Target {
        let (state, present) = match &self.ais {
            None => (self.state, self.present),
            Some((track, now)) => match track.last_report(*now) {
                Some(r) if self.present => {
                    let reported = ShipState {
                        north: r.north,
                        east: r.east,
                        course: r.cog,
                        speed: r.sog,
                    };
                    (reported.after(now - r.time_s), true)
                }
                _ => (self.state, false),
            },
        };
        Target {
            state,
            length_m: self.length_m,
            waypoints: Vec::new(),
            ais: None,
            present,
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
