//! The vessel env's observation: the beams, the goal's bearing and
//! distance along the route, the current, the guidance inputs and the targets.

use super::{CurrentObservation, Guidance, LOOKAHEAD_CELLS, Usv, UsvParams, sensors, traffic};
use crate::env::{Cell, Connectivity};

/// Inputs per observed target ([`Usv::encode_targets`]).
pub const TARGET_INPUTS: usize = 6;

impl Usv {
    pub(super) fn dim(p: &UsvParams) -> usize {
        p.sensors.beams + 7 + p.guidance.inputs() + p.traffic.as_ref().map_or(0, |t| TARGET_INPUTS * t.observed)
    }

    pub(super) fn encode(&mut self) {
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

    /// The targets' part of the observation, from `at`: the nearest `observed` within
    /// `range_m`, nearest first, each as its position and velocity relative to the own
    /// ship in the body frame (surge ahead, sway to starboard; over the range and over U),
    /// its DCPA over the range and its TCPA over the time to cross the range at U (clipped
    /// to [-1, 1]); zeros for the places no target fills.
    pub(super) fn encode_targets(&mut self, at: usize) {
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

    /// The free-water distance to the goal from a position, in cells: the distance field
    /// interpolated as the shortest way through the cell's own centre or a neighbour's that
    /// an 8-way move reaches, `min_q field(q) + |p - centre(q)|`. It is continuous, equals
    /// the straight distance inside the goal's cell, and goes around islands.
    pub(super) fn geodesic_distance(&self, x: f64, y: f64) -> f64 {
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
    pub(super) fn geodesic_bearing(&self, x: f64, y: f64) -> f64 {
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
    pub(super) fn lookahead_point(&self, x: f64, y: f64) -> (f64, f64) {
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
    pub(super) fn route_m(&self, cell: Cell) -> Vec<(f64, f64)> {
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
}
