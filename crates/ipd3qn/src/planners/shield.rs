//! A safety shield for any vessel planner (Alshiekh et al. 2018, "Safe Reinforcement
//! Learning via Shielding"): before a rudder command is taken, the env's own vessel model
//! rolls it out over the hold, then over a recovery horizon three ways (rudder amidships,
//! hard to port, hard to starboard). A command none of whose recoveries avoids land is
//! vetoed; the planner's command stands when it is safe, else the safe command nearest to it
//! in rudder angle, else (every command vetoed) the one whose best recovery collides latest.
//!
//! The rollouts use the episode's own current: the shield assumes the field is forecast.

use crate::env::usv::{ShieldConfig, Status, Usv};
use crate::env::{Env, TimeLimit};

/// The shield of `env.shield`'s settings ([`ShieldConfig`], which the env carries).
#[derive(Debug, Clone, Copy)]
pub struct Shield<'a>(pub &'a ShieldConfig);

/// How a rollout from a command ends: safe (no collision within the horizon, or the goal),
/// or the time of its latest-colliding recovery.
enum Outcome {
    Safe,
    Collides(f64),
}

impl Shield<'_> {
    /// The command to take: `proposed` when it is safe, else the safest as above.
    pub fn filter(&self, env: &TimeLimit<Usv>, proposed: usize) -> usize {
        let commands = &env.inner().params().rudder_commands;
        let mut order: Vec<usize> = (0..commands.len()).collect();
        // The proposed command first, then the others by their distance from it in angle
        // (the lower index first on ties).
        let c0 = commands[proposed];
        order.sort_by(|&a, &b| {
            (a != proposed)
                .cmp(&(b != proposed))
                .then((commands[a] - c0).abs().total_cmp(&(commands[b] - c0).abs()))
                .then(a.cmp(&b))
        });
        let mut latest = (f64::NEG_INFINITY, proposed);
        for a in order {
            match self.outcome(env, a) {
                Outcome::Safe => return a,
                Outcome::Collides(t) if t > latest.0 => latest = (t, a),
                Outcome::Collides(_) => {}
            }
        }
        latest.1
    }

    fn outcome(&self, env: &TimeLimit<Usv>, action: usize) -> Outcome {
        let mut e = env.clone();
        let truncated = e.step(action).truncated;
        match e.inner().status() {
            Status::Goal => return Outcome::Safe,
            Status::Collision | Status::LeftChart | Status::TargetCollision => {
                return Outcome::Collides(e.inner().time_s());
            }
            Status::Running if truncated => return Outcome::Safe,
            Status::Running => {}
        }
        let p = e.inner().params();
        let steps = (self.0.horizon_s / p.decision_s).ceil().max(1.0) as usize;
        let commands = &p.rudder_commands;
        let amidships = (0..commands.len())
            .min_by(|&a, &b| commands[a].abs().total_cmp(&commands[b].abs()))
            .expect("rudder commands");
        let port = (0..commands.len())
            .min_by(|&a, &b| commands[a].total_cmp(&commands[b]))
            .expect("rudder commands");
        let starboard = (0..commands.len())
            .max_by(|&a, &b| commands[a].total_cmp(&commands[b]))
            .expect("rudder commands");
        let mut latest = f64::NEG_INFINITY;
        for recovery in [amidships, port, starboard] {
            let mut f = e.clone();
            let mut safe = true;
            for _ in 0..steps {
                let truncated = f.step(recovery).truncated;
                match f.inner().status() {
                    Status::Collision | Status::LeftChart | Status::TargetCollision => {
                        latest = latest.max(f.inner().time_s());
                        safe = false;
                        break;
                    }
                    Status::Goal => break,
                    Status::Running if truncated => break,
                    Status::Running => {}
                }
            }
            if safe {
                return Outcome::Safe;
            }
        }
        Outcome::Collides(latest)
    }
}
