//! `runs/<id>.json`: one finished run.

use super::merge::MergeError;
use crate::compare::EpisodeMetrics;
use safegpt_engine::report::EpisodeReport;
use serde::{Deserialize, Serialize};
use std::path::Path;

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

/// Every record in `dir` (`*.json`), sorted by index. A file that does not parse is an error
/// naming it.
pub fn read_dir(dir: &Path) -> Result<Vec<RunRecord>, MergeError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(MergeError::io(dir, e)),
    };
    let mut paths: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    let mut out = Vec::with_capacity(paths.len());
    for p in paths {
        let text = std::fs::read_to_string(&p).map_err(|e| MergeError::io(&p, e))?;
        let rec: RunRecord = serde_json::from_str(&text).map_err(|e| MergeError::Corrupt {
            path: p.display().to_string(),
            message: format!("{e}; delete it to run that run again"),
        })?;
        out.push(rec);
    }
    out.sort_by_key(|r| r.index);
    Ok(out)
}
