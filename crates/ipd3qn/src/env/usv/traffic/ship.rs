//! A ship's state on a straight course and the closest point of approach of two ships.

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
