//! The runs of a sweep, their ids, and the deterministic slices `--shard K/N` takes.

use super::manifest::{AxisEntry, FORMAT, Manifest};
use super::record::RunRecord;
use super::store::RecordFormat;
use safegpt_engine::scenario::Scenario;
use safegpt_policies::PolicyContext;
use sha2::{Digest, Sha256};
use std::path::Path;

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// Position in the sweep's expansion, from 0.
    pub index: usize,
    /// `run-00012`: the file stem of its record, trace and cassette.
    pub id: String,
    /// Values of the point axes (every axis but `seed` and `policy`), in axis order.
    pub point: Vec<(String, String)>,
    /// The policy it runs.
    pub policy: String,
    /// Its scenario seed.
    pub seed: u64,
    /// Its scenario, with every axis applied.
    pub scenario: Scenario,
}

impl PlannedRun {
    /// `fleet.size=20 policy=safegpt seed=3`, for messages.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self.point.iter().map(|(k, v)| format!("{k}={v}")).collect();
        parts.push(format!("policy={}", self.policy));
        parts.push(format!("seed={}", self.seed));
        parts.join(" ")
    }
}

/// The K-th of N slices of a sweep (`--shard K/N`, K from 1): the runs whose index is
/// K − 1 modulo N, so every slice mixes cheap and expensive points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// K, from 1.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("`{s}` is not a shard; write K/N with 1 <= K <= N, e.g. 2/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Whether run `index` belongs to this slice.
    pub fn holds(&self, index: usize) -> bool {
        index % self.count == self.index - 1
    }
}

/// Every run of a sweep, with what the manifest records about it.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    /// Scenario name.
    pub scenario: String,
    /// SHA-256 of the scenario's files.
    pub scenario_hash: String,
    /// SHA-256 of every run's scenario as JSON, in run order: it changes with any `--set`
    /// or axis value, which the files' hash does not see.
    pub runs_hash: String,
    /// Every axis with its values, in the order written (first varies slowest).
    pub axes: Vec<AxisEntry>,
    /// The runs, by index.
    pub runs: Vec<PlannedRun>,
    /// `git rev-parse HEAD` of the scenario's folder, when it is in a git work tree.
    pub git_revision: Option<String>,
}

/// Axes that are not part of a point: every point is run for each seed and policy.
const NOT_POINT: [&str; 2] = ["seed", "policy"];

impl SweepPlan {
    /// The plan of a loaded scenario (a single run when it has no sweep). `scenario_file` is
    /// where it was read from (for the git revision).
    pub fn new(
        loaded: &safegpt_dsl::Loaded,
        scenario_file: &Path,
    ) -> Result<SweepPlan, safegpt_dsl::Diagnostics> {
        let axes: Vec<AxisEntry> = loaded
            .sweep
            .as_ref()
            .map(|s| {
                s.axes
                    .iter()
                    .map(|a| AxisEntry {
                        path: a.path.clone(),
                        values: a.values.clone(),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let runs = loaded
            .expand_sweep()?
            .into_iter()
            .map(|r| PlannedRun {
                index: r.index,
                id: format!("run-{:05}", r.index),
                point: axes
                    .iter()
                    .filter(|a| !NOT_POINT.contains(&a.path.as_str()))
                    .map(|a| {
                        let v = r.labels.get(&a.path).cloned().unwrap_or_default();
                        (a.path.clone(), v)
                    })
                    .collect(),
                policy: r.scenario.policy.name.clone(),
                seed: r.scenario.seed,
                scenario: r.scenario,
            })
            .collect::<Vec<PlannedRun>>();
        // Hashed as it is serialized, one scenario at a time: the whole text of 100,000
        // runs would hold hundreds of MB.
        let mut hasher = Sha256::new();
        for r in &runs {
            hasher.update(serde_json::to_vec(&r.scenario).unwrap_or_default());
            hasher.update(b"\n");
        }
        let runs_hash: String = hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        Ok(SweepPlan {
            scenario: loaded.scenario.name.clone(),
            scenario_hash: loaded.source_hash.clone(),
            runs_hash,
            axes,
            runs,
            git_revision: git_revision(scenario_file),
        })
    }

    /// The point axes (every axis but `seed` and `policy`), in order.
    pub fn point_axes(&self) -> Vec<String> {
        self.axes
            .iter()
            .filter(|a| !NOT_POINT.contains(&a.path.as_str()))
            .map(|a| a.path.clone())
            .collect()
    }

    /// The runs of `shard` (all without one), by index.
    pub fn slice(&self, shard: Option<Shard>) -> impl Iterator<Item = &PlannedRun> {
        self.runs
            .iter()
            .filter(move |r| shard.is_none_or(|s| s.holds(r.index)))
    }

    /// Whether `record` is a run of this plan.
    pub fn contains(&self, record: &RunRecord) -> bool {
        self.runs.get(record.index).is_some_and(|r| {
            r.id == record.id && r.policy == record.policy && r.seed == record.seed
        })
    }

    /// The manifest of this plan run with `ctx` (its slice `shard`), its records stored in
    /// `records`.
    pub fn manifest(
        &self,
        shard: Option<Shard>,
        ctx: &PolicyContext,
        cassettes: Option<&Path>,
        records: RecordFormat,
    ) -> Manifest {
        // In order of first appearance; the sets keep this linear in the number of runs.
        let mut policies: Vec<String> = Vec::new();
        let mut seeds: Vec<u64> = Vec::new();
        let mut seen_policies = std::collections::BTreeSet::new();
        let mut seen_seeds = std::collections::BTreeSet::new();
        for r in &self.runs {
            if seen_policies.insert(r.policy.as_str()) {
                policies.push(r.policy.clone());
            }
            if seen_seeds.insert(r.seed) {
                seeds.push(r.seed);
            }
        }
        let uses_llm = policies
            .iter()
            .any(|p| safegpt_policies::registry::uses_llm(p));
        Manifest {
            format: FORMAT.to_string(),
            scenario: self.scenario.clone(),
            scenario_hash: self.scenario_hash.clone(),
            runs_hash: self.runs_hash.clone(),
            safegpt_version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: self.git_revision.clone(),
            axes: self.axes.clone(),
            point_axes: self.point_axes(),
            policies,
            seeds,
            runs_total: self.runs.len(),
            shard: shard.map(|s| s.to_string()),
            backend: if uses_llm {
                format!("{:?}", ctx.llm.backend).to_lowercase()
            } else {
                "none".into()
            },
            record_mode: (uses_llm && cassettes.is_some())
                .then(|| format!("{:?}", ctx.llm.mode).to_lowercase()),
            cassettes: cassettes.map(|p| p.display().to_string()),
            records,
        }
    }
}

fn git_revision(scenario_file: &Path) -> Option<String> {
    let dir = scenario_file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let out = std::process::Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(["rev-parse", "HEAD"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    let rev = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (out.status.success() && !rev.is_empty()).then_some(rev)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_the_runs() {
        let s: Shard = "2/3".parse().unwrap();
        assert_eq!(s, Shard { index: 2, count: 3 });
        assert_eq!(s.to_string(), "2/3");
        for bad in ["0/3", "4/3", "1", "a/b", "1/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        for i in 0..20 {
            let owners = (1..=3)
                .filter(|k| {
                    Shard {
                        index: *k,
                        count: 3,
                    }
                    .holds(i)
                })
                .count();
            assert_eq!(owners, 1, "run {i}");
        }
    }
}
