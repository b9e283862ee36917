//! The reactive baseline among other ships (`--planner vo`): velocity obstacles with the
//! COLREG constraints of Kuwata, Wolf, Zarzhitsky and Huntsberger, "Safe Maritime Autonomous
//! Navigation With COLREGS, Using Velocity Obstacles" (IEEE J. Oceanic Eng. 39(1), 2014),
//! tracking the any-angle route with LOS guidance ([`super::los`]) when no target threatens.
//!
//! At every decision:
//! 1. LOS gives the desired heading `psi_d` along the route.
//! 2. The candidate velocities are the vessel's speed through the water on headings every
//!    `step_deg` around the compass from `psi_d`, plus the current where it is: the velocity
//!    over ground each heading would make good.
//! 3. A candidate is forbidden when, for any target within `colregs.encounter_range_m`:
//!    - **the velocity obstacle** (Fiorini & Shiller 1998): the relative velocity
//!      `w = v - v_target` brings the ships within `R` of each other within `horizon_s`,
//!      with `R` the larger of `colregs.risk_dcpa_m` and the safety domain plus half the
//!      target's length (the collision radius the env uses), i.e. `0 < TCPA <= horizon_s`
//!      and `DCPA < R` for that `w`; inside `R`, any `w` that closes;
//!    - **the COLREG constraint** (Kuwata et al. Sec. III-C): in a head-on or crossing
//!      give-way encounter, a `w` that passes the target on the own ship's starboard side,
//!      i.e. to port of the line of sight (`p x w < 0`, `p` the target's relative position,
//!      north-east axes), so that the own ship passes astern of a crossing ship and port to
//!      port with a head-on one;
//!    - **Rule 8 (b)'s "readily apparent" alteration** (ours; Kuwata et al. leave the size of
//!      the alteration to the cost): while it gives way (head-on, crossing give-way,
//!      overtaking), a heading less than `colregs.give_way_alteration_deg` to starboard of
//!      the heading the encounter began at, until the target is past and clear;
//!    - **land**: a heading whose beam reaches land or the chart's edge within `land_m`.
//!
//!    A stand-on encounter (crossing stand-on, being overtaken) is left out until the range
//!    falls below `colregs.stand_on_range_m` (Rule 17 (a)(i): keep course and speed); below
//!    it only its velocity obstacle counts (Rule 17 (b)).
//! 4. The allowed candidate nearest `psi_d` is steered to by LOS's PD heading controller over
//!    the env's discrete rudder commands (a tie goes to starboard). With none allowed, the
//!    land-free candidate whose nearest approach within the horizon is farthest.
//!
//! An encounter is engaged, and classified (by [`traffic::classify`]), at the first decision
//! a target is within `encounter_range_m` with `DCPA < risk_dcpa_m` ahead, exactly as
//! `path.json`'s traffic report begins it; it is released when the target is past and clear
//! (its TCPA negative, and the route's heading would open the range as well, or, overtaking,
//! the target abaft the own beam) or out of that range.

use crate::env::usv::traffic::{self, ColregRules, Encounter, ShipState};
use crate::env::usv::{Usv, sensors};

use super::los::{Los, wrap};

/// The VO planner's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoParams {
    /// How far ahead a velocity obstacle looks, s.
    pub horizon_s: f64,
    /// The spacing of the candidate headings, degrees.
    pub step_deg: f64,
    /// How much open water a candidate heading needs ahead, m.
    pub land_m: f64,
}

impl VoParams {
    /// Defaults for the env's vessel: a 20-minute horizon (an Imazu encounter begins about
    /// 15 minutes out), 5-degree headings, and open water of 2.5 `U T` ahead (the Mariner's
    /// turning lag is `U T`, 830 m). The 2.5 was chosen on validation encounters (the coast
    /// charts' pairs of `traffic-bench --seed 1`, never the bench's seed 0): 33 of 40 reached
    /// at 2.5 against 30 at 1.5 and 32 at 3.5.
    pub fn default_for(u: &Usv) -> Self {
        let v = u.params().vessel;
        VoParams {
            horizon_s: 1200.0,
            step_deg: 5.0,
            land_m: 2.5 * v.speed * v.t,
        }
    }
}

/// An engaged encounter: its kind, and the own heading when it began.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Engaged {
    kind: Encounter,
    heading: f64,
}

/// The VO planner's state: the route follower and the engaged encounters, one place per
/// target.
#[derive(Debug, Clone)]
pub struct Vo {
    pub los: Los,
    pub params: VoParams,
    rules: ColregRules,
    engaged: Vec<Option<Engaged>>,
}

impl Vo {
    pub fn new(los: Los, params: VoParams, rules: ColregRules) -> Self {
        Vo {
            los,
            params,
            rules,
            engaged: Vec::new(),
        }
    }

    /// The rudder command for the env's state.
    pub fn act(&mut self, env: &Usv) -> usize {
        let (north, east) = env.position_m();
        let psi_d = self.los.desired_heading(north, east);
        let psi = self.heading(env, psi_d);
        self.los.rudder_toward(env, psi)
    }

    /// Engages and releases the encounters for the own ship's state now; `desired` is the
    /// velocity over ground on the route's heading.
    fn update_encounters(&mut self, env: &Usv, own: &ShipState, desired: (f64, f64)) {
        let targets = env.targets();
        self.engaged.resize(targets.len(), None);
        let rules = self.rules;
        let heading = env.yaw().psi;
        for (slot, t) in self.engaged.iter_mut().zip(targets) {
            if !t.present() {
                *slot = None;
                continue;
            }
            let c = traffic::cpa(own, &t.state);
            let range = (t.state.north - own.north).hypot(t.state.east - own.east);
            // Past and clear: the CPA behind, and the route's heading opening the range too
            // (a turn back to the route at the CPA itself would close it again).
            let (tn, te) = t.state.velocity();
            let (pn, pe) = (t.state.north - own.north, t.state.east - own.east);
            let opening = pn * (desired.0 - tn) + pe * (desired.1 - te) < 0.0;
            // An overtaking ship keeps clear "until finally past and clear" (Rule 13): with
            // the target abaft the own beam (back to the route, the range to a slower ship on
            // it would never open).
            let bearing = traffic::relative_bearing_deg((own.north, own.east), heading, (t.state.north, t.state.east));
            let overtaken =
                matches!(slot, Some(e) if e.kind == Encounter::Overtaking) && (90.0..=270.0).contains(&bearing);
            let past = c.time_s < 0.0 && (opening || overtaken);
            match slot {
                Some(_) if past || range > rules.encounter_range_m => *slot = None,
                Some(_) => {}
                None if range <= rules.encounter_range_m && c.time_s > 0.0 && c.distance_m < rules.risk_dcpa_m => {
                    let as_heading = ShipState {
                        course: heading,
                        ..*own
                    };
                    *slot = Some(Engaged {
                        kind: traffic::classify(&as_heading, &t.state, &rules),
                        heading,
                    });
                }
                None => {}
            }
        }
    }

    /// The heading to steer: the allowed candidate nearest `psi_d` (see the module's steps).
    fn heading(&mut self, env: &Usv, psi_d: f64) -> f64 {
        let own = env.own_state();
        let p = env.params();
        let speed = p.vessel.speed;
        // The current where the vessel is: its velocity over ground less its way through the
        // water.
        let psi = env.yaw().psi;
        let (vn, ve) = own.velocity();
        let current = (vn - speed * psi.cos(), ve - speed * psi.sin());
        let desired = (speed * psi_d.cos() + current.0, speed * psi_d.sin() + current.1);
        self.update_encounters(env, &own, desired);
        let domain = p.traffic.as_ref().map_or(0.0, |t| t.domain_lengths * p.vessel.length_m);
        let n = (360.0 / self.params.step_deg).round().max(4.0) as i64;
        let half = n / 2;
        let mut best: Option<(f64, f64)> = None;
        let mut fallback: Option<(f64, f64)> = None;
        for k in (-half + 1)..=half {
            let cand = wrap(psi_d + (k as f64 * self.params.step_deg).to_radians());
            if !self.open_water(env, cand) {
                continue;
            }
            let v = (speed * cand.cos() + current.0, speed * cand.sin() + current.1);
            let (allowed, nearest) = self.judge(env, &own, v, cand, domain);
            // Nearest psi_d first; on a tie the starboard one (k > 0).
            let cost = (k as f64).abs() - if k > 0 { 0.25 } else { 0.0 };
            if allowed && best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, cand));
            }
            if fallback.is_none_or(|(d, _)| nearest > d) {
                fallback = Some((nearest, cand));
            }
        }
        best.or(fallback).map_or(psi_d, |(_, h)| h)
    }

    /// Whether the candidate over-ground velocity `v` (on heading `cand`) is allowed, and the
    /// nearest any target comes within the horizon on it.
    fn judge(&self, env: &Usv, own: &ShipState, v: (f64, f64), cand: f64, domain: f64) -> (bool, f64) {
        let rules = &self.rules;
        let mut allowed = true;
        let mut nearest = f64::INFINITY;
        for (t, engaged) in env.targets().iter().zip(&self.engaged) {
            if !t.present() {
                continue;
            }
            let (pn, pe) = (t.state.north - own.north, t.state.east - own.east);
            let range = pn.hypot(pe);
            if range > rules.encounter_range_m {
                continue;
            }
            let stand_on = engaged.is_some_and(|e| !e.kind.gives_way());
            if stand_on && range > rules.stand_on_range_m {
                continue;
            }
            let radius = rules.risk_dcpa_m.max(domain + 0.5 * t.length_m);
            let (tn, te) = t.state.velocity();
            let (wn, we) = (v.0 - tn, v.1 - te);
            let w2 = wn * wn + we * we;
            // The relative motion of the target is -w: its TCPA along w.
            let tcpa = if w2 > 1e-12 { (pn * wn + pe * we) / w2 } else { 0.0 };
            let within = tcpa.clamp(0.0, self.params.horizon_s);
            let dcpa = (pn - wn * within).hypot(pe - we * within);
            nearest = nearest.min(dcpa);
            if (range <= radius && tcpa > 0.0) || (tcpa > 0.0 && tcpa <= self.params.horizon_s && dcpa < radius) {
                allowed = false;
            }
            if let Some(e) = engaged {
                if matches!(e.kind, Encounter::HeadOn | Encounter::CrossingGiveWay) && pn * we - pe * wn < 0.0 {
                    allowed = false;
                }
                if e.kind.gives_way() && wrap(cand - e.heading).to_degrees() < rules.give_way_alteration_deg - 1e-9 {
                    allowed = false;
                }
            }
        }
        (allowed, nearest)
    }

    /// Whether the beam on heading `psi` meets no land or chart edge within `land_m`.
    fn open_water(&self, env: &Usv, psi: f64) -> bool {
        let (north, east) = env.position_m();
        let (x, y) = env.to_cells(north, east);
        let len = self.params.land_m / env.params().cell_m;
        sensors::ray_distance(env.map(), x, y, psi.sin(), -psi.cos(), len) >= len
    }
}
