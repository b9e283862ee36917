//! The sea current: a field that gives the water's velocity (north, east; m/s) at any
//! position. A uniform part plus any number of Rankine vortices (Rankine 1858; the usual
//! model of an eddy in USV path-planning studies): inside the core of radius `rc` the water
//! turns as a solid body, outside it as a free vortex, so the tangential speed at distance
//! `d` from the centre is
//!
//! ```text
//! v(d) = G d / (2 pi rc^2)   for d <= rc,
//! v(d) = G / (2 pi d)        for d >  rc,
//! ```
//!
//! continuous at `d = rc`, where it peaks at `G / (2 pi rc)`. Positive circulation `G`
//! (m^2/s) turns clockwise seen from above (north toward east), as a heading does.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// One Rankine vortex (`[[env.current.vortex]]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Vortex {
    /// Centre, m (the chart's frame: north and east of its south-west corner).
    pub north: f64,
    /// Centre, m east of the chart's south-west corner.
    pub east: f64,
    /// Core radius, m.
    pub core_m: f64,
    /// Circulation, m^2/s; positive clockwise.
    pub circulation: f64,
}

impl Vortex {
    /// The tangential speed at distance `d` (m/s, signed as the circulation).
    pub fn tangential_speed(&self, d: f64) -> f64 {
        let two_pi = 2.0 * std::f64::consts::PI;
        if d <= self.core_m {
            self.circulation * d / (two_pi * self.core_m * self.core_m)
        } else {
            self.circulation / (two_pi * d)
        }
    }

    /// Its largest speed, at the edge of its core: `|G| / (2 pi rc)`.
    pub fn peak_speed(&self) -> f64 {
        self.circulation.abs() / (2.0 * std::f64::consts::PI * self.core_m)
    }

    /// The velocity it induces at `(north, east)`.
    pub fn velocity(&self, north: f64, east: f64) -> (f64, f64) {
        let (dn, de) = (north - self.north, east - self.east);
        let d = dn.hypot(de);
        if d == 0.0 {
            return (0.0, 0.0);
        }
        // Clockwise seen from above: the unit tangent at (dn, de) is (-de, dn) / d.
        let v = self.tangential_speed(d);
        (-de / d * v, dn / d * v)
    }
}

/// A per-episode random field for robustness training (`[env.current.random]`): a uniform
/// part of speed up to `max_speed` in a random direction, and `vortices` vortices at random
/// positions over the chart with cores in `core_m` and circulations up to
/// `max_circulation` in magnitude, either sign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomCurrent {
    /// The uniform part's largest speed, m/s (drawn uniformly up to it).
    #[serde(default)]
    pub max_speed: f64,
    /// How many vortices.
    #[serde(default)]
    pub vortices: usize,
    /// `[min, max]` of the vortices' core radii, m.
    #[serde(default = "default_core_range")]
    pub core_m: [f64; 2],
    /// The vortices' largest circulation, m^2/s (either sign).
    #[serde(default)]
    pub max_circulation: f64,
}

fn default_core_range() -> [f64; 2] {
    [250.0, 750.0]
}

/// `[env.current]`: the water's velocity over the chart, the sum of a uniform part, vortices
/// and a gridded field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurrentConfig {
    /// Speed of the uniform part, m/s.
    #[serde(default)]
    pub speed: f64,
    /// The compass direction the uniform part flows toward, degrees (90: toward east).
    #[serde(default)]
    pub direction_deg: f64,
    /// Rankine vortices added to the uniform part (`[[env.current.vortex]]`, one table each).
    #[serde(default, rename = "vortex", skip_serializing_if = "Vec::is_empty")]
    pub vortices: Vec<Vortex>,
    /// A new random field every episode instead of a fixed one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<RandomCurrent>,
    /// A gridded current from a NetCDF file (CF conventions: u eastward, v northward, m/s),
    /// interpolated onto the chart's cells and added to the parts above (see
    /// [`super::current_file`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<std::path::PathBuf>,
    /// With `file`: the index of the time slice (0-based).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<usize>,
    /// With `file`: the eastward velocity's variable (default: the CF standard name
    /// `eastward_sea_water_velocity`, else `uo`, `u`, `water_u`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_variable: Option<String>,
    /// With `file`: the northward velocity's variable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_variable: Option<String>,
}

impl CurrentConfig {
    pub fn validate(&self) -> Result<(), String> {
        let finite_nonneg = |name: &str, x: f64| {
            if x.is_finite() && x >= 0.0 {
                Ok(())
            } else {
                Err(format!("env.current.{name} = {x} must be a finite number >= 0"))
            }
        };
        finite_nonneg("speed", self.speed)?;
        if !self.direction_deg.is_finite() {
            return Err("env.current.direction_deg must be a finite number".into());
        }
        for (i, v) in self.vortices.iter().enumerate() {
            if !(v.core_m.is_finite() && v.core_m > 0.0) {
                return Err(format!(
                    "env.current.vortex[{i}].core_m = {} must be positive",
                    v.core_m
                ));
            }
            if !(v.north.is_finite() && v.east.is_finite() && v.circulation.is_finite()) {
                return Err(format!(
                    "env.current.vortex[{i}]: north, east and circulation must be finite"
                ));
            }
        }
        if self.file.is_none() {
            for (key, given) in [
                ("time", self.time.is_some()),
                ("u_variable", self.u_variable.is_some()),
                ("v_variable", self.v_variable.is_some()),
            ] {
                if given {
                    return Err(format!("env.current.{key} is read only with env.current.file"));
                }
            }
        }
        if let Some(r) = &self.random {
            finite_nonneg("random.max_speed", r.max_speed)?;
            finite_nonneg("random.max_circulation", r.max_circulation)?;
            let [lo, hi] = r.core_m;
            if !(lo.is_finite() && lo > 0.0 && lo <= hi && hi.is_finite()) {
                return Err(format!(
                    "env.current.random.core_m = [{lo}, {hi}] must be 0 < low <= high"
                ));
            }
        }
        Ok(())
    }

    /// The current in words, for reports: "none", or its parts.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.speed > 0.0 {
            parts.push(format!("uniform {} m/s toward {} deg", self.speed, self.direction_deg));
        }
        for v in &self.vortices {
            parts.push(format!(
                "a Rankine vortex at ({} m N, {} m E), core {} m, circulation {} m^2/s",
                v.north, v.east, v.core_m, v.circulation
            ));
        }
        if let Some(r) = &self.random {
            parts.push(format!(
                "a random part drawn per episode (uniform up to {} m/s in any direction; {} vortices with cores {}-{} m and circulations up to {} m^2/s, either sign)",
                r.max_speed, r.vortices, r.core_m[0], r.core_m[1], r.max_circulation
            ));
        }
        if let Some(f) = &self.file {
            parts.push(format!(
                "the field of {}, time slice {}",
                f.display(),
                self.time.unwrap_or(0)
            ));
        }
        if parts.is_empty() {
            "none".into()
        } else {
            parts.join("; plus ")
        }
    }

    /// The fixed part of the field (the random part is drawn per episode).
    pub fn fixed_field(&self) -> CurrentField {
        let dir = self.direction_deg.to_radians();
        CurrentField {
            uniform: (self.speed * dir.cos(), self.speed * dir.sin()),
            vortices: self.vortices.clone(),
            grid: None,
        }
    }

    /// The field of one episode: the fixed part plus, with `[env.current.random]`, a draw of
    /// the random part over a chart of `height_m` x `width_m`. `out` is reused (no
    /// allocation once its vortex list has grown to size).
    pub fn draw(&self, rng: &mut dyn rand::RngCore, height_m: f64, width_m: f64, out: &mut CurrentField) {
        let dir = self.direction_deg.to_radians();
        out.uniform = (self.speed * dir.cos(), self.speed * dir.sin());
        out.vortices.clear();
        out.vortices.extend_from_slice(&self.vortices);
        if let Some(r) = &self.random {
            let speed = r.max_speed * rng.random::<f64>();
            let dir = rng.random::<f64>() * std::f64::consts::TAU;
            out.uniform.0 += speed * dir.cos();
            out.uniform.1 += speed * dir.sin();
            for _ in 0..r.vortices {
                let north = rng.random::<f64>() * height_m;
                let east = rng.random::<f64>() * width_m;
                let core_m = r.core_m[0] + (r.core_m[1] - r.core_m[0]) * rng.random::<f64>();
                let circulation = r.max_circulation * (2.0 * rng.random::<f64>() - 1.0);
                out.vortices.push(Vortex {
                    north,
                    east,
                    core_m,
                    circulation,
                });
            }
        }
    }

    /// The largest speed the field can reach anywhere (for the substep size).
    pub fn max_speed(&self) -> f64 {
        let two_pi = 2.0 * std::f64::consts::PI;
        let vortices: f64 = self.vortices.iter().map(Vortex::peak_speed).sum();
        let random = self.random.as_ref().map_or(0.0, |r| {
            r.max_speed + r.vortices as f64 * r.max_circulation / (two_pi * r.core_m[0])
        });
        self.speed + vortices + random
    }
}

/// The current of one episode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurrentField {
    /// `(north, east)` velocity of the uniform part, m/s.
    pub uniform: (f64, f64),
    pub vortices: Vec<Vortex>,
    /// The file's current on the chart's cells (`env.current.file`), shared by every episode.
    pub grid: Option<std::sync::Arc<super::current_file::CurrentGrid>>,
}

impl CurrentField {
    /// A bound on the speed anywhere: the uniform part's plus each vortex's peak, at the
    /// edge of its core, `|G| / (2 pi rc)`.
    pub fn max_speed(&self) -> f64 {
        let peaks: f64 = self.vortices.iter().map(Vortex::peak_speed).sum();
        self.uniform.0.hypot(self.uniform.1) + peaks + self.grid.as_ref().map_or(0.0, |g| g.max_speed)
    }

    /// The water's velocity `(north, east)` at a position, m/s.
    pub fn at(&self, north: f64, east: f64) -> (f64, f64) {
        let (mut vn, mut ve) = self.uniform;
        for v in &self.vortices {
            let (a, b) = v.velocity(north, east);
            vn += a;
            ve += b;
        }
        if let Some(g) = &self.grid {
            let (a, b) = g.at(north, east);
            vn += a;
            ve += b;
        }
        (vn, ve)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rankine_profile_on_both_sides_of_the_core() {
        let v = Vortex {
            north: 0.0,
            east: 0.0,
            core_m: 100.0,
            circulation: 2000.0,
        };
        let peak = 2000.0 / (2.0 * std::f64::consts::PI * 100.0);
        assert!((v.tangential_speed(100.0) - peak).abs() < 1e-12);
        assert!(
            (v.tangential_speed(50.0) - peak / 2.0).abs() < 1e-12,
            "solid body inside"
        );
        assert!(
            (v.tangential_speed(200.0) - peak / 2.0).abs() < 1e-12,
            "free vortex outside"
        );
        assert!((v.tangential_speed(400.0) - peak / 4.0).abs() < 1e-12);
        // Clockwise: north of the centre the water flows east, east of it south.
        let (n, e) = v.velocity(200.0, 0.0);
        assert!(n.abs() < 1e-15 && (e - peak / 2.0).abs() < 1e-12);
        let (n, e) = v.velocity(0.0, 50.0);
        assert!((n + peak / 2.0).abs() < 1e-12 && e.abs() < 1e-15);
    }

    #[test]
    fn uniform_current_flows_toward_its_direction() {
        let c = CurrentConfig {
            speed: 0.5,
            direction_deg: 90.0,
            ..Default::default()
        };
        let (n, e) = c.fixed_field().at(123.0, 456.0);
        assert!(n.abs() < 1e-15 && (e - 0.5).abs() < 1e-15);
    }

    #[test]
    fn bad_fields_are_refused() {
        let c = CurrentConfig {
            speed: -1.0,
            ..Default::default()
        };
        assert!(c.validate().unwrap_err().contains("speed"));
        let c = CurrentConfig {
            vortices: vec![Vortex {
                north: 0.0,
                east: 0.0,
                core_m: 0.0,
                circulation: 1.0,
            }],
            ..Default::default()
        };
        assert!(c.validate().unwrap_err().contains("core_m"));
    }
}
