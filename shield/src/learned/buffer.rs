//! The RL replay buffer B_RL: transitions `(s, a, r, c, s')` sampled in minibatches.
//!
//! A state is stored as the feature rows of its candidates (f32 to halve the memory), so the
//! update can take expectations over every candidate of `s` and `s'`.

use super::features::{COST_CHANNELS, Candidate, FEATURES};
use safegpt_engine::rng::{StreamRng, unit_f64};

/// One decision of one drone and what followed until its next decision.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// Feature rows of the candidates at `s`, row-major.
    pub features: Vec<f32>,
    /// Index of the executed candidate.
    pub chosen: usize,
    /// Index of the GPT's admissible proposal among the candidates, if any.
    pub proposal: Option<usize>,
    /// Immediate reward.
    pub reward: f64,
    /// Immediate soft costs.
    pub costs: [f64; COST_CHANNELS],
    /// Soft costs that arrived after the decision and before the drone's next one (the
    /// `lateness` channel's share); the cost critic's target starts from them.
    pub later_costs: [f64; COST_CHANNELS],
    /// Simulated time of the decision, seconds.
    pub decided_at_s: f64,
    /// Simulated time from the decision to the drone's next one, seconds (0 until closed):
    /// the `lateness` channel is discounted per minute of it, not per decision, so that many
    /// short actions (hovering) do not look cheaper than one long flight.
    pub elapsed_s: f64,
    /// The drone whose decision it was.
    pub drone: u32,
    /// The discounted `lateness` still to come from this decision to the episode's end along
    /// the drone's own trajectory (Monte Carlo, filled in when the episode ends); the cost
    /// critic learns `G_lateness` from it instead of bootstrapping (see
    /// [`super::agent::Agent::update`]).
    pub lateness_to_go: Option<f64>,
    /// Feature rows of the candidates at the drone's next decision (empty when `done`).
    pub next_features: Vec<f32>,
    /// The episode ended before the drone's next decision.
    pub done: bool,
}

impl Transition {
    /// A transition whose successor is not known yet.
    pub fn open(cands: &[Candidate], chosen: usize) -> Transition {
        Transition {
            features: rows(cands),
            chosen,
            proposal: cands.iter().position(|c| c.is_proposal),
            reward: cands.get(chosen).map_or(0.0, |c| c.reward),
            costs: cands.get(chosen).map_or([0.0; COST_CHANNELS], |c| c.costs),
            later_costs: [0.0; COST_CHANNELS],
            decided_at_s: 0.0,
            elapsed_s: 0.0,
            drone: 0,
            lateness_to_go: None,
            next_features: Vec::new(),
            done: false,
        }
    }

    /// Number of candidates at `s`.
    pub fn len(&self) -> usize {
        self.features.len() / FEATURES
    }

    /// Whether `s` had no candidate (never for stored transitions).
    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }

    /// Feature row `i` of `s`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.features[i * FEATURES..(i + 1) * FEATURES]
    }
}

/// Feature rows of `cands`, row-major, as f32.
pub fn rows(cands: &[Candidate]) -> Vec<f32> {
    cands
        .iter()
        .flat_map(|c| c.features.iter().map(|&v| v as f32))
        .collect()
}

/// A ring buffer of transitions.
#[derive(Clone, Debug, Default)]
pub struct ReplayBuffer {
    items: Vec<Transition>,
    capacity: usize,
    next: usize,
}

impl ReplayBuffer {
    /// An empty buffer holding at most `capacity` transitions.
    pub fn new(capacity: usize) -> ReplayBuffer {
        ReplayBuffer {
            items: Vec::with_capacity(capacity.min(1 << 20)),
            capacity: capacity.max(1),
            next: 0,
        }
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Adds a transition, evicting the oldest when full.
    pub fn push(&mut self, t: Transition) {
        if self.items.len() < self.capacity {
            self.items.push(t);
        } else {
            self.items[self.next] = t;
        }
        self.next = (self.next + 1) % self.capacity;
    }

    /// `n` transitions drawn uniformly with replacement.
    pub fn sample(&self, n: usize, rng: &mut StreamRng) -> Vec<&Transition> {
        if self.items.is_empty() {
            return Vec::new();
        }
        let len = self.items.len();
        (0..n)
            .map(|_| &self.items[((unit_f64(rng) * len as f64) as usize).min(len - 1)])
            .collect()
    }
}
