//! The world as the own ship predicts it: what a safety check may look ahead with.
//!
//! [`Usv::predicted`] copies the env with the world replaced by what the vessel knows at the
//! decision: the chart and its own state exactly; the current as `current_observation`
//! gives it (the field, taken as a forecast the ship carries, for `"true"`; the drift
//! measured over the last hold, held constant everywhere, for `"drift"`; none for
//! `"none"`); every target at constant velocity from its last report at or before now
//! ([`super::traffic::Target::known`]: no later AIS report, no waypoint turn, no give-way
//! rule). Stepping the copy moves that predicted world, never the true one, and a contact
//! counts within a margin `radius + rate x (t - now)` of the safety domain and of land.

use super::current::CurrentField;
use super::{CurrentObservation, Usv};

/// The settings of a predicting copy: when it was made, and its margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    pub from_s: f64,
    pub radius_m: f64,
    pub rate_mps: f64,
}

impl Usv {
    /// A copy of the env whose world moves as the ship predicts it from what it knows now,
    /// with a contact margin of `radius_m + rate_mps x` the lookahead (see the module).
    /// `current`: what it knows of the current (`current_observation`'s setting when `None`).
    pub fn predicted(&self, radius_m: f64, rate_mps: f64, current: Option<CurrentObservation>) -> Usv {
        let mut u = self.clone();
        u.current = match current.unwrap_or(self.p.current_observation) {
            CurrentObservation::True => self.current.clone(),
            CurrentObservation::Drift => CurrentField {
                uniform: self.drift,
                ..CurrentField::default()
            },
            CurrentObservation::None => CurrentField::default(),
        };
        u.targets = self.targets.iter().map(|t| t.known()).collect();
        u.prediction = Some(Prediction {
            from_s: self.time_s,
            radius_m,
            rate_mps,
        });
        u
    }

    /// Whether this is a predicting copy.
    pub fn is_prediction(&self) -> bool {
        self.prediction.is_some()
    }

    /// The contact margin now, m: 0 in the true world.
    pub(super) fn margin_m(&self) -> f64 {
        self.prediction
            .map_or(0.0, |p| p.radius_m + p.rate_mps * (self.time_s - p.from_s).max(0.0))
    }

    /// Whether land (a blocked cell, or off the chart) lies within `margin_m` of the
    /// vessel: the nearest point of every cell in the square around it.
    pub(super) fn land_within(&self, margin_m: f64) -> bool {
        if margin_m <= 0.0 {
            return false;
        }
        let (x, y) = self.to_cells(self.north, self.east);
        let m = margin_m / self.p.cell_m;
        let (c0, c1) = ((x - m).floor() as isize, (x + m).floor() as isize);
        let (r0, r1) = ((y - m).floor() as isize, (y + m).floor() as isize);
        for r in r0..=r1 {
            for c in c0..=c1 {
                let land = !self.map.in_bounds(r, c) || self.map.is_blocked((r as usize, c as usize));
                if !land {
                    continue;
                }
                let dx = (c as f64 - x).max(0.0).max(x - (c + 1) as f64);
                let dy = (r as f64 - y).max(0.0).max(y - (r + 1) as f64);
                if dx.hypot(dy) < m {
                    return true;
                }
            }
        }
        false
    }
}
