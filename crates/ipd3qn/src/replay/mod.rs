//! Experience replay = one ring [`Storage`] + a sampling distribution: uniform, or
//! proportional prioritized (Schaul et al.; the paper's Eq. 11-13) over a [`SumTree`].

mod storage;
mod sum_tree;

pub use storage::Storage;
pub use sum_tree::SumTree;

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

/// How transitions are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Sampling {
    /// Uniformly, with replacement.
    Uniform,
    /// In proportion to priority `p = (|delta| + eps)^alpha` (Eq. 11-12), with importance
    /// weights `w = (p / p_min)^-beta` (Eq. 13); beta grows by `beta_increment` per sampled
    /// batch up to 1. Eq. 11 has no clip; `clip`, when given, clips `|delta|` before the
    /// priority is made (the tutorial code's, written for rewards of +-1).
    Prioritized {
        alpha: f64,
        beta: f64,
        beta_increment: f64,
        eps: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        clip: Option<f64>,
    },
}

/// One sampled minibatch, preallocated for `batch_size` transitions.
#[derive(Debug, Clone)]
pub struct Batch {
    pub indices: Vec<usize>,
    pub observations: Vec<f32>,
    pub next_observations: Vec<f32>,
    pub actions: Vec<usize>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    /// The env steps each transition spans (1 unless `agent.n_step` > 1).
    pub steps: Vec<u16>,
    /// Importance-sampling weights (all 1 for uniform sampling).
    pub weights: Vec<f32>,
    /// Scratch for the stratified draws.
    masses: Vec<f32>,
}

impl Batch {
    pub fn new(batch_size: usize, observation_dim: usize) -> Self {
        Batch {
            indices: vec![0; batch_size],
            observations: vec![0.0; batch_size * observation_dim],
            next_observations: vec![0.0; batch_size * observation_dim],
            actions: vec![0; batch_size],
            rewards: vec![0.0; batch_size],
            terminated: vec![false; batch_size],
            steps: vec![1; batch_size],
            weights: vec![1.0; batch_size],
            masses: vec![0.0; batch_size],
        }
    }

    pub fn len(&self) -> usize {
        self.indices.len()
    }

    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Priorities {
    tree: SumTree,
    alpha: f64,
    beta: f64,
    beta_increment: f64,
    eps: f64,
    clip: Option<f64>,
    /// The largest priority given so far (already raised to alpha): new transitions get it,
    /// so that each is replayed at least once with high probability.
    max_priority: f64,
    /// Scratch for a batch of new priorities.
    #[serde(skip)]
    scratch: Vec<f32>,
}

/// The replay buffer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    storage: Storage,
    priorities: Option<Priorities>,
}

impl Replay {
    pub fn new(capacity: usize, observation_dim: usize, sampling: Sampling) -> Self {
        let priorities = match sampling {
            Sampling::Uniform => None,
            Sampling::Prioritized {
                alpha,
                beta,
                beta_increment,
                eps,
                clip,
            } => Some(Priorities {
                tree: SumTree::new(capacity),
                alpha,
                beta,
                beta_increment,
                eps,
                clip,
                max_priority: 1.0,
                scratch: Vec::new(),
            }),
        };
        Replay {
            storage: Storage::new(capacity, observation_dim),
            priorities,
        }
    }

    pub fn len(&self) -> usize {
        self.storage.len()
    }

    pub fn is_empty(&self) -> bool {
        self.storage.is_empty()
    }

    pub fn storage(&self) -> &Storage {
        &self.storage
    }

    pub fn is_prioritized(&self) -> bool {
        self.priorities.is_some()
    }

    /// The current beta of prioritized sampling.
    pub fn beta(&self) -> Option<f64> {
        self.priorities.as_ref().map(|p| p.beta)
    }

    /// The sum tree of prioritized sampling.
    pub fn tree(&self) -> Option<&SumTree> {
        self.priorities.as_ref().map(|p| &p.tree)
    }

    /// Stores a transition spanning `steps` env steps (see [`Storage::push`]); prioritized
    /// sampling gives it the highest priority so far.
    pub fn push(
        &mut self,
        observation: &[f32],
        action: usize,
        reward: f64,
        next_observation: &[f32],
        terminated: bool,
        steps: u16,
    ) {
        let slot = self
            .storage
            .push(observation, action, reward, next_observation, terminated, steps);
        if let Some(p) = &mut self.priorities {
            p.tree.set(slot, p.max_priority);
        }
    }

    /// Fills `batch` with `batch.len()` transitions. Prioritized sampling is stratified: one
    /// draw in each of `batch.len()` equal segments of the total priority.
    pub fn sample(&mut self, rng: &mut dyn RngCore, batch: &mut Batch) {
        let n = batch.len();
        let len = self.storage.len();
        assert!(len > 0, "sampling from an empty replay buffer");
        match &mut self.priorities {
            None => {
                for i in 0..n {
                    batch.indices[i] = rng.random_range(0..len);
                    batch.weights[i] = 1.0;
                }
            }
            Some(p) => {
                let total = p.tree.total();
                let segment = total / n as f64;
                let min = p.tree.min();
                for (i, mass) in batch.masses.iter_mut().enumerate() {
                    *mass = (segment * (i as f64 + rng.random::<f64>())).min(total) as f32;
                }
                p.tree.find_many(&batch.masses, &mut batch.indices);
                // Eq. (13): w_i = (P_i / P_min)^-beta = (N P_i)^-beta / max_j (N P_j)^-beta,
                // in f32: the weight scales an f32 loss, and f32 `powf` is several times
                // cheaper than f64 `pow` on this hot path. Once beta has annealed to 1 (after
                // 600 batches at the configs' 0.4 + 0.001 per batch, so for nearly all of
                // training) the power is a reciprocal: one division, exactly rounded and much
                // cheaper than `powf`, which is within an ulp of it but not always equal.
                let exponent = -p.beta as f32;
                for (w, &index) in batch.weights.iter_mut().zip(&batch.indices) {
                    let ratio = (p.tree.get(index) / min) as f32;
                    *w = if exponent == -1.0 {
                        1.0 / ratio
                    } else {
                        ratio.powf(exponent)
                    };
                }
                p.beta = (p.beta + p.beta_increment).min(1.0);
            }
        }
        let d = self.storage.observation_dim();
        for (i, &index) in batch.indices.iter().enumerate() {
            batch.observations[i * d..(i + 1) * d]
                .copy_from_slice(&self.storage.observations[index * d..(index + 1) * d]);
            batch.next_observations[i * d..(i + 1) * d]
                .copy_from_slice(&self.storage.next_observations[index * d..(index + 1) * d]);
            batch.actions[i] = self.storage.actions[index] as usize;
            batch.rewards[i] = self.storage.rewards[index];
            batch.terminated[i] = self.storage.terminated[index];
            batch.steps[i] = self.storage.steps_of(index);
        }
    }

    /// After a learn step: new priorities from the batch's TD errors (Eq. 11). A no-op for
    /// uniform sampling.
    pub fn update_priorities(&mut self, indices: &[usize], td_errors: &[f32]) {
        if let Some(p) = &mut self.priorities {
            let (clip, eps, alpha) = (p.clip.map_or(f32::INFINITY, |c| c as f32), p.eps as f32, p.alpha as f32);
            p.scratch.clear();
            p.scratch
                .extend(td_errors.iter().map(|delta| (delta.abs().min(clip) + eps).powf(alpha)));
            let mut max = f32::NEG_INFINITY;
            for (priority, &index) in p.scratch.iter_mut().zip(indices) {
                // A non-finite TD error keeps the leaf's old priority (the run stops on it).
                if !priority.is_finite() {
                    *priority = p.tree.get(index) as f32;
                }
                max = max.max(*priority);
            }
            p.max_priority = p.max_priority.max(f64::from(max));
            p.tree.set_many(indices, &p.scratch);
        }
    }
}

#[cfg(test)]
mod tests;
