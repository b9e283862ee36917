//! The training loop, top to bottom in [`Trainer::run_episode`]: act, step, store, learn
//! (which syncs the target), record.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::config::Plan;
use crate::env::{self, Env};
use crate::error::{Error, Result};
use crate::metrics::{ConvergenceReport, convergence};
use crate::planners::shield::ShieldedEnv;
use crate::schedule::Clock;

mod lockstep;

/// One row of `episodes.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// 1-based.
    pub episode: usize,
    /// What the convergence criterion reads (CartPole: steps balanced; MountainCar: steps
    /// taken; maze: the return).
    pub score: f64,
    /// The sum of the training (shaped) rewards.
    pub shaped_return: f64,
    pub steps: u64,
    /// Epsilon at the episode's last step.
    pub epsilon: f64,
    /// Mean TD loss of the episode's learn steps (empty when it had none).
    pub td_loss: Option<f64>,
    /// Mean |TD error| of the episode's learn steps.
    pub td_error: Option<f64>,
    pub learn_steps: u64,
    /// Environment steps since the start of the run.
    pub env_steps: u64,
    /// Wall time since the start of the run (the one column that differs between reruns).
    pub wall_seconds: f64,
}

/// One row of `evals.csv`: greedy episodes after a training episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRecord {
    pub episode: usize,
    pub eval_mean_score: f64,
    pub eval_min_score: f64,
    pub eval_max_score: f64,
    pub eval_episodes: usize,
}

/// What a whole run says of itself (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub run: String,
    pub env: String,
    pub algo: Option<String>,
    pub seed: u64,
    pub episodes: usize,
    pub env_steps: u64,
    pub learn_steps: u64,
    pub wall_seconds: f64,
    pub convergence_window: usize,
    pub convergence_threshold: f64,
    #[serde(flatten)]
    pub report: ConvergenceReport,
    /// Mean score of the last `convergence_window` episodes.
    pub final_mean_score: f64,
    /// Best rolling mean over `convergence_window` episodes.
    pub best_mean_score: Option<f64>,
    /// Definition 1 on the greedy evaluations, when the run evaluated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub greedy: Option<crate::metrics::GreedyReport>,
    /// With `train.validation_seed`: the episode whose weights `best.safetensors` holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_episode: Option<usize>,
    /// ... and their mean validation score.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_validation_score: Option<f64>,
}

/// The best evaluation so far of a run with `train.validation_seed`, and its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Best {
    /// The training episode after which it was evaluated.
    pub episode: usize,
    /// Its mean score over the validation episodes.
    pub score: f64,
    pub params: Vec<f32>,
}

/// Everything a run needs to continue exactly where it stopped, at an episode boundary:
/// the model, optimizer state, replay buffer, schedule clocks and RNG states. (The env needs
/// nothing: every episode starts with a reset drawn from `env_rng`.)
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub plan: Plan,
    pub run: String,
    pub agent: crate::agent::AgentState,
    pub replay: crate::replay::Replay,
    env_rng: ChaCha8Rng,
    agent_rng: ChaCha8Rng,
    eval_rng: ChaCha8Rng,
    clock: Clock,
    env_steps: u64,
    wall_seconds: f64,
    pub episodes: Vec<EpisodeRecord>,
    pub evals: Vec<EvalRecord>,
    /// What the training and evaluation envs carry between episodes ([`Env::carry`]).
    #[serde(default)]
    env_carry: Vec<u64>,
    #[serde(default)]
    eval_env_carry: Vec<u64>,
    /// A lockstep run's envs, mid-episode (`train.envs` > 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lanes: Option<lockstep::LanesState>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    best: Option<Best>,
}

/// A training run in progress. The loop is re-entrant at episode boundaries, which is where
/// checkpoints are taken.
pub struct Trainer {
    plan: Plan,
    run: String,
    env: Box<dyn Env>,
    eval_env: Option<Box<dyn Env>>,
    agent: Agent,
    env_rng: ChaCha8Rng,
    agent_rng: ChaCha8Rng,
    eval_rng: ChaCha8Rng,
    observation: Vec<f32>,
    clock: Clock,
    env_steps: u64,
    wall_offset: f64,
    started: Instant,
    pub episodes: Vec<EpisodeRecord>,
    pub evals: Vec<EvalRecord>,
    /// The envs of a lockstep run (`train.envs` > 1); `env` is then only the first's shape.
    lanes: Option<lockstep::Lanes>,
    /// The `train.threads` that step the lockstep envs and run the learn step's batch parts;
    /// none for one thread. Episodes run inside it (see [`Trainer::run_episode`]).
    pool: Option<rayon::ThreadPool>,
    /// The evaluation env's carry before its first episode: a validation starts from it.
    eval_carry0: Vec<u64>,
    best: Option<Best>,
}

/// The pool of `threads` threads, none for one.
fn thread_pool(threads: usize) -> Result<Option<rayon::ThreadPool>> {
    if threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| {
            Error::invalid(
                format!("train.threads: cannot start {threads} threads ({e})"),
                "give fewer train.threads",
            )
        })
}

/// `train` on a plan with `env.shield` but not `train.shield`: an error, since the shield
/// then only vetoes the planners' commands when planning (`plan`, `usv-bench`) and the run
/// would not use it. (The benches that train and then plan keep it for their planning.)
pub fn refuse_shield(plan: &Plan) -> Result<()> {
    if plan.env.usv().is_some_and(|u| u.shield.is_some()) && !plan.train.shield {
        return Err(Error::invalid(
            "env.shield: the shield vetoes the planners' commands when planning (plan, usv-bench); training does not use it unless train.shield = true",
            "train with it (--set train.shield=true), or without env.shield and give the shield to `plan --model` or `usv-bench --model` (e.g. --set 'env.shield={horizon_s = 120.0}')",
        ));
    }
    Ok(())
}

/// The env a run trains in: the plan's, behind the shield with `train.shield`
/// ([`ShieldedEnv`]).
fn training_env(plan: &Plan) -> Result<Box<dyn Env>> {
    if plan.train.shield {
        env::check(&plan.env)?;
        let usv = plan.env.make_usv()?;
        let shielded = ShieldedEnv::new(usv).ok_or_else(|| {
            Error::invalid(
                "train.shield = true, but the plan has no env.shield",
                "give e.g. --set 'env.shield={horizon_s = 120.0}'",
            )
        })?;
        return Ok(Box::new(shielded));
    }
    env::make(&plan.env)
}

/// The validation episodes' stream of `train.validation_seed`.
const VALIDATION_STREAM: u64 = 3;

/// Independent streams of one seed, so that e.g. evaluating more often does not change the
/// training episodes.
fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

impl Trainer {
    /// `run` names the run in error messages (e.g. `maze/ipd3qn/seed-3`).
    pub fn new(plan: &Plan, run: impl Into<String>) -> Result<Self> {
        let env = training_env(plan)?;
        let eval_env = if plan.train.eval_every > 0 {
            Some(env::make_validation(&plan.env, plan.train.validation_seed.is_some())?)
        } else {
            None
        };
        let n = plan.train.envs;
        if n <= 1 {
            return Self::with_env(plan, run, env, eval_env);
        }
        let envs = (0..n).map(|_| training_env(plan)).collect::<Result<Vec<_>>>()?;
        let mut single = plan.clone();
        single.train.envs = 1;
        let mut trainer = Self::with_env(&single, run, env, eval_env)?;
        trainer.plan = plan.clone();
        trainer.agent.set_lanes(n);
        trainer.lanes = Some(lockstep::Lanes::new(envs, plan.train.seed, plan.train.threads));
        Ok(trainer)
    }

    /// A run on an env of the caller's (the plan's `[env]` is then only a label); the second
    /// env, if any, is for the greedy evaluations. One env: a lockstep plan (`train.envs` >
    /// 1) needs [`Trainer::new`].
    pub fn with_env(
        plan: &Plan,
        run: impl Into<String>,
        env: Box<dyn Env>,
        eval_env: Option<Box<dyn Env>>,
    ) -> Result<Self> {
        assert_eq!(plan.train.envs, 1, "a lockstep plan makes its envs in Trainer::new");
        let seed = plan.train.seed;
        let mut init_rng = stream(seed, 0);
        let mut agent = Agent::new(
            plan.agent.clone(),
            env.observation_dim(),
            env.num_actions(),
            &mut init_rng,
        );
        agent.set_learn_threads(plan.train.threads);
        Ok(Trainer {
            observation: vec![0.0; env.observation_dim()],
            plan: plan.clone(),
            run: run.into(),
            env,
            agent,
            env_rng: stream(seed, 1),
            agent_rng: stream(seed, 2),
            eval_rng: stream(seed, 3),
            clock: Clock::default(),
            env_steps: 0,
            wall_offset: 0.0,
            started: Instant::now(),
            episodes: Vec::new(),
            evals: Vec::new(),
            lanes: None,
            pool: thread_pool(plan.train.threads)?,
            eval_carry0: eval_env.as_ref().map(|e| e.carry()).unwrap_or_default(),
            eval_env,
            best: None,
        })
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Runs inside a pool of the caller's with `threads` workers (a multi-seed run's:
    /// `experiments::run_all`, named, not linked, since experiments build on this module)
    /// instead of its own: the lockstep envs and the learn step's batch parts are then split
    /// over the threads the seeds leave idle, by work stealing. The results are the same bits as on its own pool (the parts are summed in
    /// a fixed order, whatever thread ran them).
    pub fn share_pool(&mut self, threads: usize) {
        self.pool = None;
        self.agent.set_learn_threads(threads);
        if let Some(lanes) = self.lanes.as_mut() {
            lanes.set_threads(threads);
        }
    }

    /// The run's state at this episode boundary.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            plan: self.plan.clone(),
            run: self.run.clone(),
            agent: self.agent.state(),
            replay: self.agent.replay().clone(),
            env_rng: self.env_rng.clone(),
            agent_rng: self.agent_rng.clone(),
            eval_rng: self.eval_rng.clone(),
            clock: self.clock,
            env_steps: self.env_steps,
            wall_seconds: self.wall_seconds(),
            episodes: self.episodes.clone(),
            evals: self.evals.clone(),
            env_carry: self.env.carry(),
            eval_env_carry: self.eval_env.as_ref().map(|e| e.carry()).unwrap_or_default(),
            lanes: self.lanes.as_ref().map(|l| l.state(self.agent.windows())),
            best: self.best.clone(),
        }
    }

    /// Continues a run from its checkpoint; it then goes on exactly as if never stopped.
    pub fn resume(checkpoint: Checkpoint) -> Result<Self> {
        let mut trainer = Trainer::new(&checkpoint.plan, checkpoint.run.clone())?;
        if checkpoint.agent.online.len() != trainer.agent.network().num_params() {
            return Err(Error::invalid(
                format!(
                    "the checkpoint of {} holds a network of another shape than its plan",
                    checkpoint.run
                ),
                "resume from the checkpoint's own directory; do not edit its plan",
            ));
        }
        trainer.agent.restore(checkpoint.agent, checkpoint.replay);
        trainer.env_rng = checkpoint.env_rng;
        trainer.agent_rng = checkpoint.agent_rng;
        trainer.eval_rng = checkpoint.eval_rng;
        trainer.clock = checkpoint.clock;
        trainer.env_steps = checkpoint.env_steps;
        trainer.wall_offset = checkpoint.wall_seconds;
        trainer.episodes = checkpoint.episodes;
        trainer.evals = checkpoint.evals;
        trainer.best = checkpoint.best;
        trainer.env.restore_carry(&checkpoint.env_carry)?;
        if let Some(e) = trainer.eval_env.as_mut() {
            e.restore_carry(&checkpoint.eval_env_carry)?;
        }
        match (trainer.lanes.as_mut(), checkpoint.lanes) {
            (None, None) => {}
            (Some(lanes), Some(state)) => {
                let windows = lanes.restore(state)?;
                trainer.agent.restore_windows(windows);
            }
            _ => {
                return Err(Error::invalid(
                    format!(
                        "the checkpoint of {} does not match its plan's train.envs",
                        checkpoint.run
                    ),
                    "resume from the checkpoint's own directory; do not edit its plan",
                ));
            }
        }
        Ok(trainer)
    }

    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    pub fn agent_mut(&mut self) -> &mut Agent {
        &mut self.agent
    }

    /// The run's name, as its summary and its messages give it.
    pub fn run_name(&self) -> &str {
        &self.run
    }

    /// The whole budget ran, and (in a lockstep run) every record went to the run loop.
    pub fn is_done(&self) -> bool {
        self.budget_spent() && self.lanes.as_ref().is_none_or(|l| l.returned >= self.episodes.len())
    }

    fn budget_spent(&self) -> bool {
        self.episodes.len() >= self.plan.train.episodes
            || self.plan.train.steps.is_some_and(|steps| self.env_steps >= steps)
    }

    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    fn wall_seconds(&self) -> f64 {
        self.wall_offset + self.started.elapsed().as_secs_f64()
    }

    /// Runs one training episode (and the greedy evaluation after it, when due).
    ///
    /// With threads, the episode runs inside the pool: the calling thread then is one of its
    /// workers, and a parallel phase (the lockstep envs' steps, a learn step's parts) costs a
    /// work-stealing join instead of waking sleeping threads through the kernel (measured on
    /// the vessel, 32 envs: that wake-up made T = 2 slower than T = 1).
    pub fn run_episode(&mut self) -> Result<&EpisodeRecord> {
        let pool = self.pool.take();
        let ran = match &pool {
            None => self.episode(),
            Some(p) => p.install(|| self.episode()),
        };
        self.pool = pool;
        Ok(&self.episodes[ran?])
    }

    /// The next episode's record's index in `episodes`.
    fn episode(&mut self) -> Result<usize> {
        if self.lanes.is_some() {
            return self.lockstep_episode();
        }
        let train_every = self.plan.agent.train_every;
        self.observation.copy_from_slice(self.env.reset(&mut self.env_rng));
        let (mut shaped_return, mut steps) = (0.0, 0u64);
        let mut epsilon;
        let (mut loss_sum, mut td_sum, mut learns) = (0.0, 0.0, 0u64);
        loop {
            epsilon = self.plan.agent.exploration.epsilon(self.clock);
            let action = self.agent.act(&self.observation, epsilon, &mut self.agent_rng);
            let step = self.env.step(action);
            let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
            // Only `terminated` stops the bootstrap; a time-limit cut is not a terminal state
            // (either ends the episode, which flushes an n-step window).
            self.agent.remember(
                &self.observation,
                action,
                reward,
                step.observation,
                terminated,
                truncated,
            );
            self.observation.copy_from_slice(step.observation);
            shaped_return += reward;
            steps += 1;
            self.env_steps += 1;
            if self.agent.can_learn() && self.env_steps.is_multiple_of(train_every) {
                let stats = self.learn_once()?;
                loss_sum += stats.loss;
                td_sum += stats.mean_abs_td_error;
                learns += 1;
            }
            if terminated || truncated {
                break;
            }
        }
        let record = EpisodeRecord {
            episode: self.episodes.len() + 1,
            score: self.env.score(),
            shaped_return,
            steps,
            epsilon,
            td_loss: (learns > 0).then(|| loss_sum / learns as f64),
            td_error: (learns > 0).then(|| td_sum / learns as f64),
            learn_steps: self.agent.learn_steps(),
            env_steps: self.env_steps,
            wall_seconds: self.wall_seconds(),
        };
        self.episodes.push(record);
        self.after_episode();
        Ok(self.episodes.len() - 1)
    }

    /// One learn step, its divergence check, and the clock the schedules read.
    fn learn_once(&mut self) -> Result<crate::agent::LearnStats> {
        let stats = self.agent.learn(&mut self.agent_rng);
        if !stats.loss.is_finite() || !stats.max_abs_q.is_finite() {
            return Err(Error::Divergence {
                run: self.run.clone(),
                episode: self.episodes.len() + 1,
                step: self.env_steps,
                value: if stats.loss.is_finite() {
                    stats.max_abs_q
                } else {
                    stats.loss
                },
            });
        }
        self.clock.learn_steps = self.agent.learn_steps();
        Ok(stats)
    }

    /// After an episode's record: the episode clock, and the greedy evaluation when due.
    fn after_episode(&mut self) {
        self.clock.episode += 1;
        let every = self.plan.train.eval_every;
        if every > 0 && self.episodes.len().is_multiple_of(every) {
            self.evaluate();
        }
    }

    /// The best validation so far (`train.validation_seed`).
    pub fn best(&self) -> Option<&Best> {
        self.best.as_ref()
    }

    /// Greedy episodes on a separate env instance. A validation (`train.validation_seed`)
    /// replays the same episodes every time: its rng and the env's carry start afresh.
    fn evaluate(&mut self) {
        let Some(env) = self.eval_env.as_mut() else { return };
        let validation = self.plan.train.validation_seed;
        if let Some(seed) = validation {
            self.eval_rng = stream(seed, VALIDATION_STREAM);
            // The carry was valid for this env when it was taken: restoring it cannot fail.
            env.restore_carry(&self.eval_carry0).expect("the eval env's own carry");
        }
        let k = self.plan.train.eval_episodes;
        let mut scores = Vec::with_capacity(k);
        let mut observation = vec![0.0; env.observation_dim()];
        for _ in 0..k {
            observation.copy_from_slice(env.reset(&mut self.eval_rng));
            loop {
                let action = self.agent.greedy_action(&observation);
                let step = env.step(action);
                observation.copy_from_slice(step.observation);
                if step.terminated || step.truncated {
                    break;
                }
            }
            scores.push(env.score());
        }
        let mean = scores.iter().sum::<f64>() / k as f64;
        if validation.is_some() {
            let better = match (&self.best, self.plan.convergence().direction) {
                (None, _) => true,
                (Some(b), crate::metrics::Direction::AtLeast) => mean > b.score,
                (Some(b), crate::metrics::Direction::AtMost) => mean < b.score,
            };
            if better {
                self.best = Some(Best {
                    episode: self.episodes.len(),
                    score: mean,
                    params: self.agent.online_params().to_vec(),
                });
            }
        }
        self.evals.push(EvalRecord {
            episode: self.episodes.len(),
            eval_mean_score: mean,
            eval_min_score: scores.iter().copied().fold(f64::INFINITY, f64::min),
            eval_max_score: scores.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            eval_episodes: k,
        });
    }

    /// Runs the remaining episodes, calling `on_episode` after each.
    pub fn run(&mut self, on_episode: &mut dyn FnMut(&EpisodeRecord)) -> Result<()> {
        while !self.is_done() {
            let record = self.run_episode()?;
            on_episode(record);
        }
        Ok(())
    }

    pub fn summary(&self) -> RunSummary {
        let scores: Vec<f64> = self.episodes.iter().map(|e| e.score).collect();
        let criterion = self.plan.convergence();
        let report = convergence(&scores, &criterion);
        let tail = &scores[scores.len().saturating_sub(criterion.window)..];
        let means = crate::metrics::rolling_mean(&scores, criterion.window);
        let best = match criterion.direction {
            crate::metrics::Direction::AtLeast => means.iter().copied().reduce(f64::max),
            crate::metrics::Direction::AtMost => means.iter().copied().reduce(f64::min),
        };
        RunSummary {
            run: self.run.clone(),
            env: self.plan.env.name().to_string(),
            algo: self.plan.algo.map(|a| a.to_string()),
            seed: self.plan.train.seed,
            episodes: self.episodes.len(),
            env_steps: self.env_steps,
            learn_steps: self.agent.learn_steps(),
            wall_seconds: self.wall_seconds(),
            convergence_window: criterion.window,
            convergence_threshold: criterion.threshold,
            report,
            final_mean_score: if tail.is_empty() {
                f64::NAN
            } else {
                tail.iter().sum::<f64>() / tail.len() as f64
            },
            best_mean_score: best,
            greedy: (!self.evals.is_empty()).then(|| {
                let evals: Vec<(usize, f64)> = self.evals.iter().map(|e| (e.episode, e.eval_mean_score)).collect();
                crate::metrics::greedy_convergence(&evals, &criterion, self.plan.train.eval_every)
            }),
            best_episode: self.best.as_ref().map(|b| b.episode),
            best_validation_score: self.best.as_ref().map(|b| b.score),
        }
    }
}
