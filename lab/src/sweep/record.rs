//! One finished run, as `runs/<id>.json` or one line of a chunk (see [`super::store`]).

use crate::compare::EpisodeMetrics;
use safegpt_engine::report::EpisodeReport;
use serde::{Deserialize, Serialize};

/// One finished run: where it sits in the sweep and what it measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Position in the sweep's expansion.
    pub index: usize,
    /// `run-00012`.
    pub id: String,
    /// Point axis values, in axis order.
    pub point: Vec<(String, String)>,
    /// Policy.
    pub policy: String,
    /// Scenario seed.
    pub seed: u64,
    /// The comparison's metrics of the episode.
    pub metrics: EpisodeMetrics,
    /// The engine's report.
    pub report: EpisodeReport,
}

impl RunRecord {
    /// Pretty JSON with a final newline (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}
