//! The GPT replay buffer: recent proposals, whether they were overridden, and why.
//!
//! Rendered into the prompts' memory section so the model can learn from its overrides in
//! context (the paper's B_GPT).

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// One remembered proposal.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MemoryEntry {
    /// Simulated time, seconds.
    pub time_s: u64,
    /// The drone it was for.
    pub drone: u32,
    /// `global` or `on_device`.
    pub tier: String,
    /// The proposal as parsed (`go_to_sector_east`, `move_to_customer(4)`, `malformed`).
    pub proposal: String,
    /// Whether it was replaced before execution.
    pub overridden: bool,
    /// Why it was replaced (constraint name), if it was.
    pub reason: Option<String>,
}

/// A bounded FIFO of [`MemoryEntry`].
#[derive(Clone, Debug, Default)]
pub struct GptBuffer {
    entries: VecDeque<MemoryEntry>,
    capacity: usize,
}

impl GptBuffer {
    /// A buffer keeping the last `capacity` entries.
    pub fn new(capacity: usize) -> GptBuffer {
        GptBuffer {
            entries: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// Adds an entry, dropping the oldest beyond capacity.
    pub fn push(&mut self, entry: MemoryEntry) {
        if self.capacity == 0 {
            return;
        }
        if self.entries.len() == self.capacity {
            self.entries.pop_front();
        }
        self.entries.push_back(entry);
    }

    /// The last `n` entries for `drone` (oldest first), or for every drone if `drone` is None.
    pub fn recent(&self, n: usize, drone: Option<u32>) -> Vec<MemoryEntry> {
        let mut v: Vec<MemoryEntry> = self
            .entries
            .iter()
            .rev()
            .filter(|e| drone.is_none_or(|d| e.drone == d))
            .take(n)
            .cloned()
            .collect();
        v.reverse();
        v
    }

    /// Number of entries held.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
