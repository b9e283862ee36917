//! A safety shield for any vessel planner (Alshiekh et al. 2018, "Safe Reinforcement
//! Learning via Shielding"): before a rudder command is taken, it is rolled out over its
//! hold and then over a recovery horizon three ways (rudder amidships, hard to port, hard to
//! starboard). The planner's command stands when it is accepted, else the accepted command
//! nearest to it in rudder angle.
//!
//! **What it predicts with.** The rollouts run in [`Usv::predicted`]: the world as the ship
//! knows it at the decision (the chart; the current as `current_observation` gives it; each
//! target at constant velocity from its last report, no later AIS report, no waypoint turn,
//! no give-way rule), with contacts counted within the margin `env.shield.margin` (a radius
//! plus a rate times the lookahead) of every target's safety domain and of land.
//!
//! **When it accepts.** A command is accepted when, from the state after its hold, one
//! recovery held for the horizon and `depth` decisions more stays clear: then the next
//! decision again has an accepted command (that recovery, continued), and so on to `depth`
//! decisions (recursive feasibility, searched over the recovery set). The horizon is each
//! decision's own: `horizon_s`, or longer when a target within the COLREGs encounter range
//! closes, the time to turn away ([`Shield::turn_away_s`]) plus its range over its closing
//! speed, up to [`MAX_HORIZON_S`].
//!
//! **When nothing is accepted** (the prediction was wrong, or the ship was already cornered),
//! it takes the command whose best recovery collides latest, and the path records the
//! decision as `shield_infeasible` with its time and the collision it foresaw.
//!
//! **What it guarantees**: no contact within the margin while the world moves as predicted
//! (targets at constant velocity, the current as observed, drift within the margin's rate)
//! and a recovery exists at the start. It cannot foresee a target's turn, a current it does
//! not observe beyond the margin, or AIS reports it has not received.
//!
//! `env.shield.oracle = true` keeps the shield before issue #40: rollouts in a copy of the
//! true world (the episode's own current, every target's real future), the fixed horizon and
//! no feasibility beyond it. No vessel has that knowledge; it is kept to measure beside.

use serde::{Deserialize, Serialize};

use crate::env::usv::{ActionSpace, ShieldConfig, Status, Usv};
use crate::env::{Env, TimeLimit};

/// The longest horizon a closing target can ask for, s (half an hour).
pub const MAX_HORIZON_S: f64 = 1800.0;

/// The shield of `env.shield`'s settings ([`ShieldConfig`], which the env carries).
#[derive(Debug, Clone, Copy)]
pub struct Shield<'a>(pub &'a ShieldConfig);

/// What the shield did at one decision.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The command to take.
    pub action: usize,
    /// Whether it differs from the planner's.
    pub intervened: bool,
    /// Set when no command was accepted.
    pub infeasible: Option<Infeasible>,
}

/// A decision at which no command was accepted: when, and the collision the latest-colliding
/// recovery foresaw (`land`, `left_chart` or `target`) and when.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Infeasible {
    pub time_s: f64,
    pub cause: String,
    pub foreseen_s: f64,
}

/// How a rollout from a command ends: accepted, or its latest-colliding recovery's time and
/// end.
enum Outcome {
    Safe,
    Collides(f64, Status),
}

impl Shield<'_> {
    /// The command to take: `proposed` when it is accepted, else as the module says.
    pub fn filter(&self, env: &TimeLimit<Usv>, proposed: usize) -> Verdict {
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
        let world = self.world(env);
        let horizon_s = self.horizon_s(env.inner());
        let mut latest = (f64::NEG_INFINITY, proposed, Status::Collision);
        for a in order {
            match self.outcome(&world, a, horizon_s) {
                Outcome::Safe => {
                    return Verdict {
                        action: a,
                        intervened: a != proposed,
                        infeasible: None,
                    };
                }
                Outcome::Collides(t, why) if t > latest.0 => latest = (t, a, why),
                Outcome::Collides(..) => {}
            }
        }
        let (foreseen_s, action, why) = latest;
        Verdict {
            action,
            intervened: action != proposed,
            infeasible: Some(Infeasible {
                time_s: env.inner().time_s(),
                cause: match why {
                    Status::LeftChart => "left_chart",
                    Status::TargetCollision => "target",
                    _ => "land",
                }
                .to_string(),
                foreseen_s,
            }),
        }
    }

    /// The copy the rollouts run in: the predicted world, or the true one for the oracle.
    fn world(&self, env: &TimeLimit<Usv>) -> TimeLimit<Usv> {
        let mut world = env.clone();
        if !self.0.oracle {
            let m = self.0.margin;
            *world.inner_mut() = env.inner().predicted(m.radius_m, m.rate_mps, self.0.current);
        }
        world
    }

    /// The time to turn 90 degrees away at full rudder, s: the rudder's travel to its limit,
    /// Nomoto's time constant `T` for the yaw rate to build, then `pi/2` at the steady rate
    /// `K delta_max` (first-order Nomoto, Fossen 2021, Sec. 7.1).
    pub fn turn_away_s(u: &Usv) -> f64 {
        let v = &u.params().vessel;
        v.rudder_max / v.rudder_rate + v.t + std::f64::consts::FRAC_PI_2 / (v.k * v.rudder_max)
    }

    /// This decision's recovery horizon, s (see the module); the fixed `horizon_s` for the
    /// oracle.
    pub fn horizon_s(&self, u: &Usv) -> f64 {
        let floor = self.0.horizon_s;
        let Some(traffic) = u.params().traffic.as_ref().filter(|_| !self.0.oracle) else {
            return floor;
        };
        let own = u.own_state();
        let (ovn, ove) = own.velocity();
        let turn = Self::turn_away_s(u);
        let mut horizon = floor;
        for t in u.targets().iter().map(|t| t.known()).filter(|t| t.present()) {
            let (dn, de) = (t.state.north - own.north, t.state.east - own.east);
            let range = dn.hypot(de);
            if range > traffic.colregs.encounter_range_m || range <= 0.0 {
                continue;
            }
            let (tvn, tve) = t.state.velocity();
            let closing = -(dn * (tvn - ovn) + de * (tve - ove)) / range;
            if closing > 1e-9 {
                horizon = horizon.max(turn + range / closing);
            }
        }
        horizon.min(MAX_HORIZON_S.max(floor))
    }

    fn outcome(&self, world: &TimeLimit<Usv>, action: usize, horizon_s: f64) -> Outcome {
        let mut e = world.clone();
        let truncated = e.step(action).truncated;
        match e.inner().status() {
            Status::Goal => return Outcome::Safe,
            why @ (Status::Collision | Status::LeftChart | Status::TargetCollision) => {
                return Outcome::Collides(e.inner().time_s(), why);
            }
            Status::Running if truncated => return Outcome::Safe,
            Status::Running => {}
        }
        let p = e.inner().params();
        let depth = if self.0.oracle { 0 } else { self.0.depth };
        let steps = (horizon_s / p.decision_s).ceil().max(1.0) as usize + depth;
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
        let mut latest = (f64::NEG_INFINITY, Status::Collision);
        for recovery in [amidships, port, starboard] {
            let mut f = e.clone();
            let mut safe = true;
            for _ in 0..steps {
                let truncated = f.step(recovery).truncated;
                match f.inner().status() {
                    why @ (Status::Collision | Status::LeftChart | Status::TargetCollision) => {
                        if f.inner().time_s() > latest.0 {
                            latest = (f.inner().time_s(), why);
                        }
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
        Outcome::Collides(latest.0, latest.1)
    }
}

/// The env `train.shield = true` trains in (issue #42): the vessel env whose every command
/// passes the shield first. The agent's choice is filtered as a planner's is at planning
/// time ([`Shield::filter`], on the same prediction), the shield's command is the one
/// executed, and where it differs from the agent's the step's reward carries
/// `usv_rewards.shield_veto` on top. The trainer stores the agent's own choice with that
/// reward, so it learns where the shield had to step in, as Alshiekh et al. (2018, Sec. 5,
/// "post-posed shielding" with a punishment for the unsafe action) train.
///
/// Everything else (the observation, the episode's end, its score) is the env's own; the
/// score does not carry the veto penalties, so that the convergence criterion reads the
/// same return as without the shield.
#[derive(Debug, Clone)]
pub struct ShieldedEnv {
    env: TimeLimit<Usv>,
    config: ShieldConfig,
    veto: f64,
    interventions: u64,
}

impl ShieldedEnv {
    /// `env` shielded by its own `env.shield`; `None` when it has none.
    pub fn new(env: TimeLimit<Usv>) -> Option<Self> {
        let config = env.inner().params().shield?;
        let veto = env.inner().params().rewards.shield_veto;
        Some(ShieldedEnv {
            env,
            config,
            veto,
            interventions: 0,
        })
    }

    /// The decisions at which the shield overrode the agent, over every episode so far.
    pub fn interventions(&self) -> u64 {
        self.interventions
    }
}

impl Env for ShieldedEnv {
    fn observation_dim(&self) -> usize {
        self.env.observation_dim()
    }

    fn num_actions(&self) -> usize {
        self.env.num_actions()
    }

    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        self.env.observation_bounds()
    }

    fn reset(&mut self, rng: &mut dyn rand::RngCore) -> &[f32] {
        self.env.reset(rng)
    }

    fn step(&mut self, action: usize) -> crate::env::Step<'_> {
        // The agent's choice as a rudder command (a relative action through the autopilot),
        // then the shield's verdict on it, stepped as a rudder command, as `rollout` does.
        let space = self.env.inner().params().action;
        let proposed = self.env.inner().rudder_index(action);
        self.env.inner_mut().set_action_space(ActionSpace::Rudder);
        let verdict = Shield(&self.config).filter(&self.env, proposed);
        self.interventions += u64::from(verdict.intervened);
        let penalty = if verdict.intervened { self.veto } else { 0.0 };
        let step = self.env.step(verdict.action);
        let (reward, terminated, truncated) = (step.reward + penalty, step.terminated, step.truncated);
        self.env.inner_mut().set_action_space(space);
        crate::env::Step {
            observation: self.env.observation(),
            reward,
            terminated,
            truncated,
        }
    }

    fn observation(&self) -> &[f32] {
        self.env.observation()
    }

    fn score(&self) -> f64 {
        self.env.score()
    }

    fn state(&self) -> Vec<f64> {
        self.env.state()
    }

    fn set_state(&mut self, state: &[f64]) -> crate::error::Result<()> {
        self.env.set_state(state)
    }

    fn scene(&self) -> Option<crate::env::render::Scene<'_>> {
        self.env.scene()
    }

    fn carry(&self) -> Vec<u64> {
        self.env.carry()
    }

    fn restore_carry(&mut self, carry: &[u64]) -> crate::error::Result<()> {
        self.env.restore_carry(carry)
    }
}
