//! The `[agent]`, `[train]` and `[convergence]` parts of a plan's checks: each value in
//! range, each failure naming its key for `Plan::validate` to place.

use super::{Checked, Plan, fail, positive};
use crate::agent::TargetUpdate;
use crate::metrics::Direction;
use crate::replay::Sampling;
use crate::schedule::Schedule;

impl Plan {
    /// The agent's numbers: learning rate, discount, layers, buffer and batch.
    pub(super) fn check_agent_values(&self) -> Checked {
        let a = &self.agent;
        if !(a.lr > 0.0 && a.lr.is_finite()) {
            return fail(
                "agent.lr",
                format!("the learning rate is {}, it must be positive", a.lr),
                "give e.g. agent.lr = 0.01",
            );
        }
        if !(0.0..=1.0).contains(&a.gamma) {
            return fail(
                "agent.gamma",
                format!("the discount factor is {}, it must be in [0, 1]", a.gamma),
                "give e.g. agent.gamma = 0.9",
            );
        }
        if a.hidden.contains(&0) {
            return fail(
                "agent.hidden",
                "a hidden layer has 0 units".into(),
                "give positive layer sizes, e.g. hidden = [20]",
            );
        }
        if a.n_step == 0 || a.n_step > 1000 {
            return fail(
                "agent.n_step",
                format!("n_step is {}, it must be from 1 (one-step targets) to 1000", a.n_step),
                "give e.g. agent.n_step = 3",
            );
        }
        if let Some(k) = a.distributional.map(crate::agent::Distributional::quantiles)
            && !(2..=256).contains(&k)
        {
            return fail(
                "agent.distributional.quantiles",
                format!("{k} quantiles; QR-DQN needs from 2 to 256"),
                "give e.g. agent.distributional = { kind = \"quantile\", quantiles = 16 }",
            );
        }
        if a.buffer_capacity == 0 {
            return fail(
                "agent.buffer_capacity",
                "the replay buffer has capacity 0".into(),
                "give e.g. buffer_capacity = 2000",
            );
        }
        if a.batch_size == 0 || a.batch_size > a.buffer_capacity {
            return fail(
                "agent.batch_size",
                format!(
                    "the batch size is {}, it must be from 1 to the buffer capacity {}",
                    a.batch_size, a.buffer_capacity
                ),
                "lower agent.batch_size or raise agent.buffer_capacity",
            );
        }
        if a.batch_parts == 0 || a.batch_parts > a.batch_size {
            return fail(
                "agent.batch_parts",
                format!(
                    "the batch is cut into {} parts, it must be from 1 to the batch size {}",
                    a.batch_parts, a.batch_size
                ),
                "give e.g. batch_parts = 2 (one part a thread of train.threads)",
            );
        }
        Ok(())
    }

    /// When learning starts and how often, the optimizer's epsilon and the gradient clip.
    pub(super) fn check_learning(&self) -> Checked {
        let a = &self.agent;
        if a.learning_starts > a.buffer_capacity as u64 {
            return fail(
                "agent.learning_starts",
                format!(
                    "learning starts after {} stored steps but the buffer holds only {}, so training would never start",
                    a.learning_starts, a.buffer_capacity
                ),
                "lower agent.learning_starts or raise agent.buffer_capacity",
            );
        }
        if a.train_every == 0 {
            return fail(
                "agent.train_every",
                "train_every is 0".into(),
                "give 1 to learn after every step",
            );
        }
        if !positive(a.optimizer_eps)
            || !(0.0..1.0).contains(&a.rmsprop_rho)
            || a.adam_betas.iter().any(|b| !(0.0..1.0).contains(b))
        {
            return fail(
                "agent.optimizer_eps",
                "the optimizer constants are out of range".into(),
                "eps > 0, rmsprop_rho and adam_betas in [0, 1)",
            );
        }
        if let Some(c) = a.grad_clip
            && !positive(c)
        {
            return fail(
                "agent.grad_clip",
                format!("grad_clip is {c}, it must be positive"),
                "give e.g. grad_clip = 10, or remove it",
            );
        }
        Ok(())
    }

    /// Prioritized replay's alpha, beta and eps, in the agent and in [presets].
    pub(super) fn check_sampling(&self) -> Checked {
        let a = &self.agent;
        for (prefix, sampling) in [
            ("agent.sampling", a.sampling),
            ("presets.prioritized", self.presets.prioritized),
        ] {
            if let Sampling::Prioritized {
                alpha,
                beta,
                beta_increment,
                eps,
                clip,
            } = sampling
            {
                if !(0.0..=1.0).contains(&alpha) {
                    return fail(
                        format!("{prefix}.alpha"),
                        format!("alpha is {alpha}, it must be in [0, 1]"),
                        "give e.g. alpha = 0.6",
                    );
                }
                if !(0.0..=1.0).contains(&beta) {
                    return fail(
                        format!("{prefix}.beta"),
                        format!("beta is {beta}, it must be in [0, 1]"),
                        "give e.g. beta = 0.4",
                    );
                }
                if !(positive(beta_increment) || beta_increment == 0.0) {
                    return fail(
                        format!("{prefix}.beta_increment"),
                        format!("beta_increment is {beta_increment}"),
                        "give a value >= 0",
                    );
                }
                if !positive(eps) {
                    return fail(
                        format!("{prefix}.eps"),
                        format!("eps is {eps}, it must be positive"),
                        "give e.g. eps = 0.01",
                    );
                }
                if let Some(c) = clip
                    && !positive(c)
                {
                    return fail(
                        format!("{prefix}.clip"),
                        format!("clip is {c}, it must be positive"),
                        "give e.g. clip = 1.0",
                    );
                }
            }
        }
        if matches!(self.presets.prioritized, Sampling::Uniform) {
            return fail(
                "presets.prioritized.kind",
                "the prioritized preset is uniform".into(),
                "give kind = \"prioritized\"",
            );
        }
        Ok(())
    }

    /// The target update and the exploration schedule, in the agent and in [presets].
    pub(super) fn check_schedules(&self) -> Checked {
        let a = &self.agent;
        for (key, update) in [
            ("agent.target_update", a.target_update),
            ("presets.hard", self.presets.hard),
            ("presets.soft", self.presets.soft),
        ] {
            match update {
                TargetUpdate::Soft { tau } if !(tau > 0.0 && tau <= 1.0) => {
                    return fail(
                        format!("{key}.tau"),
                        format!("tau is {tau}, it must be in (0, 1]"),
                        "give e.g. tau = 0.01",
                    );
                }
                TargetUpdate::Hard { period: 0 } => {
                    return fail(
                        format!("{key}.period"),
                        "the hard update period is 0".into(),
                        "give e.g. period = 100",
                    );
                }
                _ => {}
            }
        }
        if !matches!(self.presets.hard, TargetUpdate::Hard { .. })
            || !matches!(self.presets.soft, TargetUpdate::Soft { .. })
        {
            return fail(
                "presets.hard",
                "presets.hard must be kind = \"hard\" and presets.soft kind = \"soft\"".into(),
                "fix the kinds",
            );
        }
        for (key, s) in [
            ("agent.exploration", a.exploration),
            ("presets.conventional", self.presets.conventional),
            ("presets.dynamic", self.presets.dynamic),
        ] {
            let ok = match s {
                Schedule::Constant { epsilon } => (0.0..=1.0).contains(&epsilon),
                Schedule::Linear { start, end, decrement } => {
                    (0.0..=1.0).contains(&start) && (0.0..=1.0).contains(&end) && decrement >= 0.0
                }
                Schedule::Dynamic { a, b, delta, x } => a > 0.0 && b > 0.0 && delta >= 0.0 && x > 0.0,
            };
            if !ok {
                return fail(
                    key,
                    format!("the schedule {s:?} is out of range"),
                    "epsilons in [0, 1], decrement >= 0; dynamic: a, b, x > 0, delta >= 0",
                );
            }
        }
        Ok(())
    }

    /// The episode budget and the evaluations.
    pub(super) fn check_budget(&self) -> Checked {
        let t = &self.train;
        if t.episodes == 0 {
            return fail(
                "train.episodes",
                "the episode budget is 0".into(),
                "give at least 1 episode",
            );
        }
        if t.eval_every > 0 && t.eval_episodes == 0 {
            return fail(
                "train.eval_episodes",
                "evaluation is on but eval_episodes is 0".into(),
                "give eval_episodes >= 1, or eval_every = 0",
            );
        }
        if !(1..=256).contains(&t.envs) {
            return fail(
                "train.envs",
                format!("{} envs; lockstep training takes from 1 to 256", t.envs),
                "give e.g. train.envs = 8",
            );
        }
        if !(1..=256).contains(&t.threads) {
            return fail(
                "train.threads",
                format!("{} threads; a run takes from 1 to 256", t.threads),
                "give e.g. train.threads = 2 (with agent.batch_parts = 2, or train.envs of 2 or more)",
            );
        }
        if t.shield {
            let Some(usv) = self.env.usv() else {
                return fail(
                    "train.shield",
                    format!("the shield is the vessel's, and this plan's env is {}", self.env.name()),
                    "train with --env usv, or without train.shield",
                );
            };
            match usv.shield {
                None => {
                    return fail(
                        "train.shield",
                        "train.shield = true, but the plan has no env.shield to train with".into(),
                        "give the shield too, e.g. --set 'env.shield={horizon_s = 120.0}'",
                    );
                }
                Some(s) if s.oracle => {
                    return fail(
                        "train.shield",
                        "env.shield.oracle = true reads the episode's future, which no vessel knows".into(),
                        "train with the honest shield (env.shield.oracle = false)",
                    );
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Definition 1's window and threshold against the budget and the env's score range: a
    /// criterion that cannot fail or cannot be met is an error.
    pub(super) fn check_criterion(&self) -> Checked {
        let t = &self.train;
        let c = self.convergence();
        if c.window == 0 || c.window > t.episodes {
            return fail(
                "convergence.window",
                format!("the window N is {} but the budget is {} episodes", c.window, t.episodes),
                "N must be from 1 to train.episodes: raise the episodes or lower the window",
            );
        }
        if !c.threshold.is_finite() {
            return fail(
                "convergence.threshold",
                "the threshold is not finite".into(),
                "give a number",
            );
        }
        let (low, high) = self.env.score_range();
        let what = match self.env.name() {
            crate::env::EnvName::Maze => "return",
            n if n.as_str().starts_with("cartpole") => "steps balanced",
            _ => "steps to the goal",
        };
        let range = format!(
            "an episode's score ({what}) lies in [{low}, {high}] here (step limit {})",
            self.env.max_steps()
        );
        let (never, always) = match c.direction {
            Direction::AtLeast => (c.threshold > high, c.threshold <= low),
            Direction::AtMost => (c.threshold < low, c.threshold >= high),
        };
        let op = match c.direction {
            Direction::AtLeast => ">=",
            Direction::AtMost => "<=",
        };
        if always {
            return fail(
                "convergence.threshold",
                format!(
                    "the criterion (mean score {op} {}) cannot fail: {range}, so every run would converge at episode N",
                    c.threshold
                ),
                "give a threshold M inside that range (or raise env.max_steps)",
            );
        }
        if never {
            return fail(
                "convergence.threshold",
                format!("the criterion (mean score {op} {}) cannot be met: {range}", c.threshold),
                "give a threshold M inside that range",
            );
        }
        if self.env.max_steps_written() == Some(0) {
            return fail("env.max_steps", "the step limit is 0".into(), "give at least 1");
        }
        Ok(())
    }
}
