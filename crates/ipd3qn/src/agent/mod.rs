//! The one agent. Its switches ([`AgentConfig`]) make DQN, D3QN, PDQN, PD2QN, PD3QN and
//! IPD3QN ([`Algo`]): no subclass per algorithm.

mod config;
mod presets;
mod td_target;

pub use config::{AgentConfig, Distributional, Loss, OptimizerKind, TargetUpdate};
pub use presets::{Algo, Keep, PresetParams, Switches};
pub use td_target::{quantile_huber_loss, quantile_td_targets, td_targets};

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

use crate::nn::{self, NetSpec, Optimizer, QNetwork, Workspace};
use crate::replay::{Batch, Replay};

/// What one learn step measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnStats {
    /// The batch loss (Eq. 14, averaged over the batch).
    pub loss: f64,
    /// Mean |TD error| over the batch.
    pub mean_abs_td_error: f64,
    /// Largest |Q| of the online net on the batch, to catch divergence early.
    pub max_abs_q: f64,
}

/// The learning state that a checkpoint must hold, apart from the replay buffer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    pub online: Vec<f32>,
    pub target: Vec<f32>,
    pub optimizer: Optimizer,
    pub learn_steps: u64,
}

pub struct Agent {
    config: AgentConfig,
    net: QNetwork,
    online: Vec<f32>,
    target: Vec<f32>,
    grads: Vec<f32>,
    optimizer: Optimizer,
    replay: Replay,
    batch: Batch,
    ws_online: Workspace,
    ws_next: Workspace,
    ws_act: Workspace,
    q_next_target: Vec<f32>,
    targets: Vec<f32>,
    td_errors: Vec<f32>,
    d_q: Vec<f32>,
    learn_steps: u64,
    /// One n-step window per env of a lockstep run (`train.envs`); one otherwise.
    windows: Vec<Window>,
    /// The batched forward pass of a lockstep run's acting, made on first use.
    ws_lanes: Option<Workspace>,
}

/// The last `n_step` (observation, action, reward) of the episode, not yet stored: a ring,
/// allocated once. A lockstep run's checkpoint holds each env's, mid-episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    observations: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f64>,
    head: usize,
    len: usize,
}

impl Window {
    fn new(n: usize, dim: usize) -> Self {
        Window {
            observations: vec![0.0; n * dim],
            actions: vec![0; n],
            rewards: vec![0.0; n],
            head: 0,
            len: 0,
        }
    }
}

impl Agent {
    /// A fresh agent; the network's initial weights come from `rng`.
    pub fn new(config: AgentConfig, observation_dim: usize, num_actions: usize, rng: &mut impl Rng) -> Self {
        let net = QNetwork::new(NetSpec {
            input: observation_dim,
            hidden: config.hidden.clone(),
            outputs: num_actions,
            dueling: config.dueling,
            quantiles: config.quantiles(),
        });
        let online = net.init_params(rng);
        let b = config.batch_size;
        let (width, k) = (net.head_width(), net.quantiles());
        Agent {
            target: online.clone(),
            grads: vec![0.0; net.num_params()],
            optimizer: Optimizer::new(config.optimizer_config(), config.lr as f32, net.num_params()),
            replay: Replay::new(config.buffer_capacity, observation_dim, config.sampling),
            batch: Batch::new(b, observation_dim),
            ws_online: net.workspace(b),
            ws_next: net.workspace(b),
            ws_act: net.workspace(1),
            q_next_target: vec![0.0; b * width],
            targets: vec![0.0; b * k],
            td_errors: vec![0.0; b],
            d_q: vec![0.0; b * width],
            learn_steps: 0,
            windows: vec![Window::new(config.n_step.max(1), observation_dim)],
            ws_lanes: None,
            online,
            net,
            config,
        }
    }

    pub fn config(&self) -> &AgentConfig {
        &self.config
    }

    pub fn network(&self) -> &QNetwork {
        &self.net
    }

    pub fn online_params(&self) -> &[f32] {
        &self.online
    }

    pub fn target_params(&self) -> &[f32] {
        &self.target
    }

    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    pub fn learn_steps(&self) -> u64 {
        self.learn_steps
    }

    /// The learning state, for checkpoints.
    pub fn state(&self) -> AgentState {
        AgentState {
            online: self.online.clone(),
            target: self.target.clone(),
            optimizer: self.optimizer.clone(),
            learn_steps: self.learn_steps,
        }
    }

    /// Restores a checkpoint taken with [`state`](Self::state) and [`replay`](Self::replay).
    pub fn restore(&mut self, state: AgentState, replay: Replay) {
        assert_eq!(
            state.online.len(),
            self.net.num_params(),
            "checkpoint of another network"
        );
        self.online = state.online;
        self.target = state.target;
        self.optimizer = state.optimizer;
        self.learn_steps = state.learn_steps;
        self.replay = replay;
    }

    /// Replaces the online weights (and the target's), e.g. with a loaded model.
    pub fn set_params(&mut self, params: Vec<f32>) {
        assert_eq!(params.len(), self.net.num_params());
        self.target.clone_from(&params);
        self.online = params;
    }

    /// Q-values of one observation under the online net (each action's quantile mean with a
    /// distributional head).
    pub fn q_values(&mut self, observation: &[f32]) -> &[f32] {
        self.net.q_values(&self.online, observation, 1, &mut self.ws_act)
    }

    pub fn greedy_action(&mut self, observation: &[f32]) -> usize {
        nn::argmax(self.q_values(observation))
    }

    /// Epsilon-greedy: a uniformly random action with probability `epsilon`.
    pub fn act(&mut self, observation: &[f32], epsilon: f64, rng: &mut dyn RngCore) -> usize {
        if rng.random::<f64>() < epsilon {
            rng.random_range(0..self.net.num_actions())
        } else {
            self.greedy_action(observation)
        }
    }

    /// Stores a transition. `terminated` (not `truncated`) stops the bootstrap; either ends
    /// the episode. With `n_step` = n > 1 the step waits in a window of the last n: once
    /// full, its oldest step is stored as the n-step transition to `next_observation`; when
    /// the episode ends, every step still waiting is stored with the rewards left to the end
    /// and that end's observation (terminated: no bootstrap; truncated: `gamma^m` for the
    /// `m` steps it spans).
    pub fn remember(
        &mut self,
        observation: &[f32],
        action: usize,
        reward: f64,
        next_observation: &[f32],
        terminated: bool,
        truncated: bool,
    ) {
        self.remember_in(0, observation, action, reward, next_observation, terminated, truncated);
    }

    /// [`remember`](Self::remember) for env `lane` of a lockstep run, with that env's own
    /// n-step window.
    #[allow(clippy::too_many_arguments)]
    pub fn remember_in(
        &mut self,
        lane: usize,
        observation: &[f32],
        action: usize,
        reward: f64,
        next_observation: &[f32],
        terminated: bool,
        truncated: bool,
    ) {
        let n = self.config.n_step;
        if n <= 1 {
            self.replay
                .push(observation, action, reward, next_observation, terminated, 1);
            return;
        }
        let d = observation.len();
        let w = &mut self.windows[lane];
        let slot = (w.head + w.len) % n;
        w.observations[slot * d..(slot + 1) * d].copy_from_slice(observation);
        w.actions[slot] = action;
        w.rewards[slot] = reward;
        w.len += 1;
        if w.len == n {
            self.store_oldest(lane, next_observation, terminated);
        }
        if terminated || truncated {
            while self.windows[lane].len > 0 {
                self.store_oldest(lane, next_observation, terminated);
            }
        }
    }

    /// One n-step window per env: `lanes` of them, all empty.
    pub fn set_lanes(&mut self, lanes: usize) {
        let dim = self.net.spec().input;
        self.windows = vec![Window::new(self.config.n_step.max(1), dim); lanes.max(1)];
    }

    /// Each env's n-step window, for a lockstep run's checkpoint.
    pub fn windows(&self) -> &[Window] {
        &self.windows
    }

    /// Restores the windows of [`windows`](Self::windows).
    pub fn restore_windows(&mut self, windows: Vec<Window>) {
        assert_eq!(windows.len(), self.windows.len(), "a checkpoint of another lane count");
        self.windows = windows;
    }

    /// The greedy action of each of `out.len()` observations (rows of `observations`), with
    /// one batched forward pass of the online net.
    pub fn greedy_actions(&mut self, observations: &[f32], out: &mut [usize]) {
        let batch = out.len();
        let ws = match &mut self.ws_lanes {
            Some(ws) => ws,
            none => none.insert(self.net.workspace(batch)),
        };
        let q = self.net.q_values(&self.online, observations, batch, ws);
        let a = self.net.num_actions();
        for (o, row) in out.iter_mut().zip(q.chunks_exact(a)) {
            *o = nn::argmax(row);
        }
    }

    /// Stores the window's oldest step as a transition over the whole window, to `next`.
    fn store_oldest(&mut self, lane: usize, next: &[f32], terminated: bool) {
        let n = self.config.n_step;
        let gamma = self.config.gamma;
        let w = &mut self.windows[lane];
        let d = next.len();
        let (mut ret, mut discount) = (0.0, 1.0);
        for k in 0..w.len {
            ret += discount * w.rewards[(w.head + k) % n];
            discount *= gamma;
        }
        let h = w.head;
        let steps = w.len as u16;
        self.replay.push(
            &w.observations[h * d..(h + 1) * d],
            w.actions[h],
            ret,
            next,
            terminated,
            steps,
        );
        w.head = (h + 1) % n;
        w.len -= 1;
    }

    /// Enough stored to learn: at least `learning_starts` transitions and one batch.
    pub fn can_learn(&self) -> bool {
        let len = self.replay.len() as u64;
        len >= self.config.learning_starts && len >= self.config.batch_size as u64
    }

    /// One learn step: sample, TD targets (Eq. 6 with Double-Q; target quantiles with a
    /// distributional head), importance-weighted loss
    /// (Eq. 14; the quantile Huber loss with a distributional head), one optimizer step, new
    /// priorities (Eq. 11), target update (Eq. 15 when soft).
    pub fn learn(&mut self, rng: &mut dyn RngCore) -> LearnStats {
        let b = self.config.batch_size;
        self.replay.sample(rng, &mut self.batch);
        let q_next = self
            .net
            .forward(&self.target, &self.batch.next_observations, b, &mut self.ws_next);
        self.q_next_target.copy_from_slice(q_next);
        let q_next_online = if self.config.double_q {
            Some(
                self.net
                    .forward(&self.online, &self.batch.next_observations, b, &mut self.ws_next),
            )
        } else {
            None
        };
        let (n, k) = (self.net.num_actions(), self.net.quantiles());
        let gamma = self.config.gamma as f32;
        let batch = &self.batch;
        if k > 1 {
            quantile_td_targets(
                &batch.rewards,
                &batch.terminated,
                &batch.steps,
                &self.q_next_target,
                q_next_online,
                gamma,
                n,
                k,
                &mut self.targets,
            );
        } else {
            td_targets(
                &batch.rewards,
                &batch.terminated,
                &batch.steps,
                &self.q_next_target,
                q_next_online,
                gamma,
                n,
                &mut self.targets,
            );
        }
        let (loss, abs_td, max_abs_q) = if k > 1 { self.quantile_loss() } else { self.td_loss() };
        self.grads.fill(0.0);
        self.net
            .backward(&self.online, b, &self.d_q, &mut self.ws_online, &mut self.grads);
        if let Some(max_norm) = self.config.grad_clip {
            nn::clip_grad_norm(&mut self.grads, max_norm as f32);
        }
        self.optimizer.step(&mut self.online, &self.grads);
        self.replay.update_priorities(&self.batch.indices, &self.td_errors);

        self.learn_steps += 1;
        match self.config.target_update {
            TargetUpdate::Hard { period } => {
                if self.learn_steps.is_multiple_of(period) {
                    self.target.copy_from_slice(&self.online);
                }
            }
            TargetUpdate::Soft { tau } => soft_update(&mut self.target, &self.online, tau as f32),
        }
        LearnStats {
            loss: loss / b as f64,
            mean_abs_td_error: abs_td / b as f64,
            max_abs_q,
        }
    }

    /// The loss's gradient on the taken Q-values against `targets`, into `d_q`; the TD
    /// errors into `td_errors`. Returns the summed loss, summed |TD error| and largest |Q|.
    fn td_loss(&mut self) -> (f64, f64, f64) {
        let b = self.config.batch_size;
        let n = self.net.num_actions();
        let q = self
            .net
            .forward(&self.online, &self.batch.observations, b, &mut self.ws_online);
        self.d_q.fill(0.0);
        let mut loss = 0.0f64;
        let mut abs_td = 0.0f64;
        let mut max_abs_q = 0.0f64;
        let scale = 1.0 / b as f32;
        for i in 0..b {
            let a = self.batch.actions[i];
            let qa = q[i * n + a];
            let delta = self.targets[i] - qa;
            let w = self.batch.weights[i];
            self.td_errors[i] = delta;
            abs_td += f64::from(delta.abs());
            max_abs_q = max_abs_q.max(f64::from(qa.abs()));
            let (l, grad) = match self.config.loss {
                // d/dQ of w * (y - Q)^2 / B
                Loss::Mse => (w * delta * delta, -2.0 * w * delta),
                Loss::Huber if delta.abs() <= 1.0 => (w * 0.5 * delta * delta, -w * delta),
                Loss::Huber => (w * (delta.abs() - 0.5), -w * delta.signum()),
            };
            loss += f64::from(l);
            self.d_q[i * n + a] = grad * scale;
        }
        (loss, abs_td, max_abs_q)
    }

    /// QR-DQN's step: the importance-weighted quantile Huber loss against the target
    /// quantiles in `targets`, and its gradient on the taken action's quantiles, into `d_q`.
    /// A transition's priority (`td_errors`) is its quantile loss; its "TD error" for the
    /// stats is the difference of the target's and the online quantile means.
    fn quantile_loss(&mut self) -> (f64, f64, f64) {
        let b = self.config.batch_size;
        let (n, k) = (self.net.num_actions(), self.net.quantiles());
        let width = n * k;
        let theta = self
            .net
            .forward(&self.online, &self.batch.observations, b, &mut self.ws_online);
        self.d_q.fill(0.0);
        let (mut loss, mut abs_td, mut max_abs_q) = (0.0f64, 0.0f64, 0.0f64);
        let scale = 1.0 / b as f32;
        for i in 0..b {
            let a = self.batch.actions[i];
            let taken = &theta[i * width + a * k..i * width + (a + 1) * k];
            let targets = &self.targets[i * k..(i + 1) * k];
            let d = &mut self.d_q[i * width + a * k..i * width + (a + 1) * k];
            let l = quantile_huber_loss(taken, targets, d);
            let w = self.batch.weights[i];
            for g in d.iter_mut() {
                *g *= w * scale;
            }
            self.td_errors[i] = l;
            loss += f64::from(w * l);
            let q = taken.iter().sum::<f32>() / k as f32;
            let y = targets.iter().sum::<f32>() / k as f32;
            abs_td += f64::from((y - q).abs());
            max_abs_q = max_abs_q.max(f64::from(q.abs()));
        }
        (loss, abs_td, max_abs_q)
    }
}

/// Eq. (15): `w' <- w' + tau (w - w')`, evaluated as the convex combination
/// `tau w + (1 - tau) w'`, which is the same in exact arithmetic but in floating point gives
/// exactly `w` at `tau = 1` (the incremental form can be an ulp off).
pub fn soft_update(target: &mut [f32], online: &[f32], tau: f32) {
    let keep = 1.0 - tau;
    for (t, &o) in target.iter_mut().zip(online) {
        *t = tau * o + keep * *t;
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn soft_update_with_tau_one_is_a_hard_copy() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let online: Vec<f32> = (0..50).map(|_| rng.random_range(-3.0..3.0)).collect();
        let mut target: Vec<f32> = (0..50).map(|_| rng.random_range(-3.0..3.0)).collect();
        soft_update(&mut target, &online, 1.0);
        assert_eq!(target, online);
        let mut half = vec![0.0f32; 2];
        soft_update(&mut half, &[1.0, -2.0], 0.25);
        assert_eq!(half, vec![0.25, -0.5]);
    }

    /// n = 3, gamma 0.5, an episode of five steps with rewards 1, 2, 4, 8, 16 that
    /// terminates (or is truncated) at the end: the first two steps are stored when the
    /// window fills, with three rewards each; the last three at the end, with the rewards
    /// left, all to the final observation.
    #[test]
    fn n_step_transitions_sum_the_discounted_rewards_and_flush_at_the_episode_end() {
        for truncated in [false, true] {
            let config = AgentConfig {
                n_step: 3,
                gamma: 0.5,
                sampling: crate::replay::Sampling::Uniform,
                ..AgentConfig::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            let mut agent = Agent::new(config, 1, 2, &mut rng);
            let rewards = [1.0, 2.0, 4.0, 8.0, 16.0];
            for (t, &r) in rewards.iter().enumerate() {
                let last = t == 4;
                agent.remember(
                    &[t as f32],
                    t % 2,
                    r,
                    &[t as f32 + 1.0],
                    last && !truncated,
                    last && truncated,
                );
                // Nothing is stored before the window is full.
                assert_eq!(
                    agent.replay().len(),
                    if last { 5 } else { t.saturating_sub(1) },
                    "after step {t}"
                );
            }
            let s = agent.replay().storage();
            let got: Vec<(f32, u32, f32, f32, bool, u16)> = (0..5)
                .map(|i| {
                    (
                        s.observations[i],
                        s.actions[i],
                        s.rewards[i],
                        s.next_observations[i],
                        s.terminated[i],
                        s.steps_of(i),
                    )
                })
                .collect();
            let end = !truncated;
            assert_eq!(
                got,
                vec![
                    (0.0, 0, 1.0 + 0.5 * 2.0 + 0.25 * 4.0, 3.0, false, 3),
                    (1.0, 1, 2.0 + 0.5 * 4.0 + 0.25 * 8.0, 4.0, false, 3),
                    (2.0, 0, 4.0 + 0.5 * 8.0 + 0.25 * 16.0, 5.0, end, 3),
                    (3.0, 1, 8.0 + 0.5 * 16.0, 5.0, end, 2),
                    (4.0, 0, 16.0, 5.0, end, 1),
                ]
            );
            // The next episode starts with an empty window.
            agent.remember(&[9.0], 1, 1.0, &[10.0], false, false);
            assert_eq!(agent.replay().len(), 5);
        }
    }

    /// One-step targets store no step counts: a checkpoint's replay is as before the switch.
    #[test]
    fn one_step_transitions_store_no_step_counts() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut agent = Agent::new(AgentConfig::default(), 1, 2, &mut rng);
        agent.remember(&[0.0], 0, 1.0, &[1.0], false, true);
        assert!(agent.replay().storage().steps.is_empty());
        assert_eq!(agent.replay().storage().steps_of(0), 1);
    }

    #[test]
    fn hard_update_copies_every_period_learn_steps() {
        let config = AgentConfig {
            batch_size: 4,
            learning_starts: 4,
            target_update: TargetUpdate::Hard { period: 3 },
            ..AgentConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut agent = Agent::new(config, 2, 2, &mut rng);
        for k in 0..8 {
            agent.remember(&[k as f32, 1.0], k % 2, 1.0, &[0.0, 0.0], false, false);
        }
        let before = agent.target_params().to_vec();
        for step in 1..=6 {
            let _ = agent.learn(&mut rng);
            if step % 3 == 0 {
                assert_eq!(agent.target_params(), agent.online_params(), "copied at step {step}");
            } else if step < 3 {
                assert_eq!(agent.target_params(), &before[..], "unchanged at step {step}");
            } else {
                assert_ne!(agent.target_params(), agent.online_params());
            }
        }
    }

    /// QR-DQN learns a return distribution, not only its mean: one state whose action 0 ends
    /// the episode with reward 0 or 2 (each half the time) and action 1 with 0.5. With 4
    /// quantiles at tau = 1/8, 3/8, 5/8, 7/8 and the Huber (kappa = 1) quantile loss, the
    /// minimiser for tau < 1/2 solves `(1 - tau) theta = tau` (the residual to 0 is under 1,
    /// to 2 over 1): theta = tau / (1 - tau), i.e. 1/7 and 3/5, and symmetrically 2 - 3/5 and
    /// 2 - 1/7 above. Action 0's Q-value is their mean, 1; action 1's quantiles are all 0.5.
    #[test]
    fn quantile_head_learns_a_bimodal_return() {
        let config = AgentConfig {
            hidden: vec![16],
            lr: 0.01,
            optimizer: OptimizerKind::Adam,
            batch_size: 32,
            buffer_capacity: 1000,
            learning_starts: 32,
            distributional: Some(Distributional::Quantile { quantiles: 4 }),
            ..AgentConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut agent = Agent::new(config, 1, 2, &mut rng);
        for k in 0..1000 {
            let (action, reward) = match k % 4 {
                0 => (0, 0.0),
                1 => (0, 2.0),
                _ => (1, 0.5),
            };
            agent.remember(&[1.0], action, reward, &[0.0], true, false);
        }
        for _ in 0..3000 {
            agent.learn(&mut rng);
        }
        let theta = agent.net.forward(&agent.online, &[1.0], 1, &mut agent.ws_act).to_vec();
        let want = [1.0 / 7.0, 0.6, 1.4, 13.0 / 7.0, 0.5, 0.5, 0.5, 0.5];
        for (j, (&got, &w)) in theta.iter().zip(&want).enumerate() {
            assert!((got - w).abs() < 0.1, "value {j}: {got} vs {w} (all: {theta:?})");
        }
        let q = agent.q_values(&[1.0]).to_vec();
        assert!((q[0] - 1.0).abs() < 0.2 && (q[1] - 0.5).abs() < 0.2, "{q:?}");
        assert_eq!(agent.greedy_action(&[1.0]), 0);
    }
}
