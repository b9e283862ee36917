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
        }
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

    /// Stores a transition and returns its slot.
    pub fn push(
        &mut self,
        observation: &[f32],
        action: usize,
        reward: f64,
        next_observation: &[f32],
        terminated: bool,
    ) -> usize {
        let i = self.next;
        let d = self.observation_dim;
        self.observations[i * d..(i + 1) * d].copy_from_slice(observation);
        self.next_observations[i * d..(i + 1) * d].copy_from_slice(next_observation);
        self.actions[i] = action as u32;
        self.rewards[i] = reward as f32;
        self.terminated[i] = terminated;
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        i
    }
}
