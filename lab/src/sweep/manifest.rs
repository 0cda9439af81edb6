//! `manifest.json`: what produced a sweep folder.

use super::store::RecordFormat;
use serde::{Deserialize, Serialize};

/// The manifest format tag.
pub const FORMAT: &str = "safegpt-sweep/1";

/// One sweep axis.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct AxisEntry {
    /// Dotted path (`fleet.size`, `seed`, `policy`).
    pub path: String,
    /// Values as written.
    pub values: Vec<String>,
}

/// What produced a sweep folder. Nothing in it depends on the wall clock, the thread count or
/// the output path, so equal sweeps have equal manifests. The one definition of the format:
/// `sweep` writes it, `merge`, `--resume`, `plot` and `report` read it (absent fields take
/// their defaults, so older folders still read).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// Scenario name.
    pub scenario: String,
    /// SHA-256 over the scenario's files.
    pub scenario_hash: String,
    /// SHA-256 over every run's scenario (so `--set` values count too).
    pub runs_hash: String,
    /// Version of the tool.
    pub safegpt_version: String,
    /// Git revision of the scenario's work tree, when there is one.
    pub git_revision: Option<String>,
    /// Every axis, in the order written.
    pub axes: Vec<AxisEntry>,
    /// The axes that make a point (all but `seed` and `policy`).
    pub point_axes: Vec<String>,
    /// Policies, in order of first appearance.
    pub policies: Vec<String>,
    /// Seeds, in order of first appearance.
    pub seeds: Vec<u64>,
    /// Runs in the whole sweep.
    pub runs_total: usize,
    /// `K/N` when the folder holds one slice; `null` for the whole sweep.
    pub shard: Option<String>,
    /// LLM backend of the GPT policies (`none` when no run uses one).
    pub backend: String,
    /// Cassette mode, when cassettes are used.
    pub record_mode: Option<String>,
    /// Folder of the per-run cassettes, as given.
    pub cassettes: Option<String>,
    /// How the run records are stored (left out for the default, one file per run).
    #[serde(skip_serializing_if = "RecordFormat::is_files")]
    pub records: RecordFormat,
}

impl Manifest {
    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Why `other` is not the same sweep, if it is not (the shard aside).
    pub fn differs_from(&self, other: &Manifest) -> Option<String> {
        let checks = [
            (self.format != other.format, "format"),
            (self.scenario_hash != other.scenario_hash, "scenario files"),
            (self.runs_hash != other.runs_hash, "run scenarios"),
            (self.axes != other.axes, "sweep axes"),
            (self.runs_total != other.runs_total, "number of runs"),
            (self.backend != other.backend, "LLM backend"),
            (self.record_mode != other.record_mode, "cassette mode"),
            (self.records != other.records, "record formats"),
            (
                self.safegpt_version != other.safegpt_version,
                "safegpt version",
            ),
        ];
        checks
            .iter()
            .find(|(differs, _)| *differs)
            .map(|(_, what)| format!("its {what} differ"))
    }
}
