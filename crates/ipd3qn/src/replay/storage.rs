/// The ring storage of transitions, as flat preallocated arrays (struct of arrays): the
/// oldest transition is overwritten when full.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Storage {
    capacity: usize,
    observation_dim: usize,
    len: usize,
    next: usize,
    pub(crate) observations: Vec<f32>,
    pub(crate) next_observations: Vec<f32>,
    pub(crate) actions: Vec<u32>,
    pub(crate) rewards: Vec<f32>,
    pub(crate) terminated: Vec<bool>,
    /// The steps each transition spans (n-step returns, `agent.n_step`): its bootstrap is
    /// discounted by `gamma^steps`. Empty while every transition spans one step, as with
    /// one-step targets, so their checkpoints are as before.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) steps: Vec<u16>,
}

impl Storage {
    pub fn new(capacity: usize, observation_dim: usize) -> Self {
        Storage {
            capacity,
            observation_dim,
            len: 0,
            next: 0,
            observations: vec![0.0; capacity * observation_dim],
            next_observations: vec![0.0; capacity * observation_dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            terminated: vec![false; capacity],
            steps: Vec::new(),
        }
    }

    /// The steps the transition in `slot` spans.
    pub fn steps_of(&self, slot: usize) -> u16 {
        self.steps.get(slot).copied().unwrap_or(1)
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn observation_dim(&self) -> usize {
        self.observation_dim
    }

    /// Stores a transition spanning `steps` env steps (1 for a one-step transition; its
    /// `reward` is then the discounted sum over them) and returns its slot.
    pub fn push(
        &mut self,
        observation: &[f32],
        action: usize,
        reward: f64,
        next_observation: &[f32],
        terminated: bool,
        steps: u16,
    ) -> usize {
        let i = self.next;
        let d = self.observation_dim;
        self.observations[i * d..(i + 1) * d].copy_from_slice(observation);
        self.next_observations[i * d..(i + 1) * d].copy_from_slice(next_observation);
        self.actions[i] = action as u32;
        self.rewards[i] = reward as f32;
        self.terminated[i] = terminated;
        if steps != 1 && self.steps.is_empty() {
            // Allocated once, at the first transition of more than one step.
            self.steps = vec![1; self.capacity];
        }
        if !self.steps.is_empty() {
            self.steps[i] = steps;
        }
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        i
    }
}
