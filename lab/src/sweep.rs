//! Sweeps: every run of a scenario's `sweep` block (fleet sizes × seeds × policies, ...), in
//! parallel, written as tables a paper can use.
//!
//! A sweep folder holds:
//! - `runs/<id>.json`: one [`RunRecord`] per finished run (labels, metrics, report), written
//!   atomically as each run ends, so an interrupted sweep keeps what it finished and
//!   `--resume` runs only the rest; or, with [`RecordFormat::Chunks`], the same records as
//!   lines of `runs/chunk-00000.jsonl` files of [`store::CHUNK_RUNS`] runs (see [`store`]);
//! - `runs.csv`: one row per run, every axis, the policy, the seed and every metric;
//! - `summary.csv`: mean, standard deviation and 95 % confidence half-width over seeds of
//!   each metric, per point (the axes other than `seed` and `policy`) and policy;
//! - `manifest.json`: the scenario hash, axes, seeds, policies, tool version, git revision,
//!   backend and cassette (see [`Manifest`]).
//!
//! The tables are made from the records alone, sorted by run index, so a sweep run with
//! `--jobs 1` or `--jobs 8`, or in `--shard K/N` slices joined by [`merge`], gives the same
//! bytes.

pub mod manifest;
pub mod merge;
pub mod plan;
pub mod record;
pub mod store;
pub mod tables;

pub use manifest::Manifest;
pub use merge::{MergeError, merge};
pub use plan::{PlannedRun, Shard, SweepPlan};
pub use record::RunRecord;
pub use store::RecordFormat;

use crate::compare::{for_policy, measure};
use rayon::prelude::*;
use safegpt_engine::sim::SimOptions;
use safegpt_policies::PolicyContext;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// How to run a sweep.
#[derive(Clone, Debug, Default)]
pub struct SweepOptions {
    /// Only this slice of the runs.
    pub shard: Option<Shard>,
    /// Also write each run's trace as `runs/<id>.trace.jsonl`.
    pub traces: bool,
    /// Keep the records already in the folder and run only the missing ones.
    pub resume: bool,
    /// Checkpoint files by policy name.
    pub checkpoints: BTreeMap<String, PathBuf>,
    /// Folder of per-run cassettes (`<id>.jsonl`); `None` runs without cassettes.
    pub cassettes: Option<PathBuf>,
    /// How the records are stored.
    pub records: RecordFormat,
}

/// What [`run_sweep`] did.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    /// Every record of the slice, sorted by run index.
    pub records: Vec<RunRecord>,
    /// How many of them were already in the folder (kept by `--resume`, not run again).
    pub kept: usize,
}

/// Why a sweep failed.
#[derive(Debug, Error)]
pub enum SweepError {
    /// A run failed.
    #[error("run {id} ({labels}) failed: {message}")]
    Run {
        /// Run id.
        id: String,
        /// Its axis values.
        labels: String,
        /// What went wrong.
        message: String,
    },
    /// The output folder could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// The folder holds another sweep, or results without `--resume`.
    #[error("{0}")]
    Folder(String),
    /// A record in the folder cannot be read.
    #[error(transparent)]
    Merge(#[from] MergeError),
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    crate::io::write_atomic(path, bytes).map_err(|e| SweepError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Runs the plan's runs (its shard's, under `opts.shard`) on the current rayon pool into
/// `out`, calling `progress` after each run with the number finished. Returns the records
/// of the slice, sorted by run index. The folder's tables are then written (and chunked
/// records sealed) by [`write_outputs`].
pub fn run_sweep(
    plan: &SweepPlan,
    ctx: &PolicyContext,
    opts: &SweepOptions,
    out: &Path,
    progress: impl Fn(usize) + Sync,
) -> Result<SweepOutcome, SweepError> {
    let runs_dir = out.join("runs");
    std::fs::create_dir_all(&runs_dir).map_err(|e| SweepError::Write {
        path: runs_dir.display().to_string(),
        message: e.to_string(),
    })?;
    let manifest = plan.manifest(opts.shard, ctx, opts.cassettes.as_deref(), opts.records);
    let manifest_path = out.join("manifest.json");
    let existing = store::read_records(&runs_dir)?;
    if !existing.is_empty() {
        if !opts.resume {
            return Err(SweepError::Folder(format!(
                "{} already holds {} finished run(s); pass --resume to continue that sweep, \
                 or choose another --out",
                out.display(),
                existing.len()
            )));
        }
        if let Ok(text) = std::fs::read_to_string(&manifest_path) {
            let old: Manifest = serde_json::from_str(&text)
                .map_err(|e| SweepError::Folder(format!("{}: {e}", manifest_path.display())))?;
            if let Some(why) = old.differs_from(&manifest) {
                return Err(SweepError::Folder(format!(
                    "{} holds a different sweep ({why}); --resume only continues the same one",
                    out.display()
                )));
            }
        }
    }
    write(&manifest_path, manifest.to_json().as_bytes())?;
    let done: BTreeMap<usize, RunRecord> = existing
        .into_iter()
        .filter(|r| plan.contains(r))
        .map(|r| (r.index, r))
        .collect();
    let todo: Vec<&PlannedRun> = plan
        .slice(opts.shard)
        .filter(|r| !done.contains_key(&r.index))
        .collect();
    let kept = done.len();
    let sink = store::RecordSink::open(&runs_dir, opts.records).map_err(|e| SweepError::Write {
        path: runs_dir.display().to_string(),
        message: e.to_string(),
    })?;
    let finished = std::sync::atomic::AtomicUsize::new(kept);
    let fresh: Vec<Result<RunRecord, SweepError>> = todo
        .par_iter()
        .map(|run| {
            let rec = run_one(run, ctx, opts, &runs_dir, &sink)?;
            let n = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n);
            Ok(rec)
        })
        .collect();
    let mut all = done;
    for r in fresh {
        let r = r?;
        all.insert(r.index, r);
    }
    Ok(SweepOutcome {
        records: all.into_values().collect(),
        kept,
    })
}

fn run_one(
    run: &PlannedRun,
    ctx: &PolicyContext,
    opts: &SweepOptions,
    runs_dir: &Path,
    sink: &store::RecordSink,
) -> Result<RunRecord, SweepError> {
    let scenario = for_policy(&run.scenario, &run.policy, &opts.checkpoints);
    let mut ctx = ctx.clone();
    if let Some(dir) = &opts.cassettes {
        ctx.llm.cassette = Some(dir.join(format!("{}.jsonl", run.id)));
    }
    // Runs are labelled by id in cassettes, so a merged cassette replays each of them.
    if ctx.llm.cassette.is_some() {
        ctx.llm.cassette_run = Some(run.id.clone());
    }
    let options = SimOptions { trace: opts.traces };
    let (metrics, outcome) =
        measure(&scenario, &ctx, options, run.seed, 0).map_err(|e| SweepError::Run {
            id: run.id.clone(),
            labels: run.describe(),
            message: e.to_string(),
        })?;
    if opts.traces {
        let trace = safegpt_engine::trace::to_json_lines(&outcome.trace);
        write(
            &runs_dir.join(format!("{}.trace.jsonl", run.id)),
            trace.as_bytes(),
        )?;
    }
    let rec = RunRecord {
        index: run.index,
        id: run.id.clone(),
        point: run.point.clone(),
        policy: run.policy.clone(),
        seed: run.seed,
        metrics,
        report: outcome.report,
    };
    sink.put(&rec).map_err(|e| SweepError::Write {
        path: runs_dir.join(&rec.id).display().to_string(),
        message: e.to_string(),
    })?;
    Ok(rec)
}

/// Wall time spent by [`write_outputs`] on each part, in seconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct OutputTimes {
    /// Rewriting chunked records as chunk files (0 for per-run files), in s.
    pub seal_s: f64,
    /// Building and writing `runs.csv`, in s.
    pub runs_csv_s: f64,
    /// Building and writing `summary.csv`, in s.
    pub summary_csv_s: f64,
}

/// Writes `runs.csv` and `summary.csv` of `records` (sorted by index) into `out`, and the
/// manifest with the number of runs it covers; in a chunked folder, first rewrites `records`
/// as its chunk files (see [`store::seal`]). Returns how long each part took.
pub fn write_outputs(
    out: &Path,
    manifest: &Manifest,
    records: &[RunRecord],
) -> Result<OutputTimes, SweepError> {
    let clock = std::time::Instant::now();
    let runs_dir = out.join("runs");
    store::seal(&runs_dir, manifest.records, records).map_err(|e| SweepError::Write {
        path: runs_dir.display().to_string(),
        message: e.to_string(),
    })?;
    let seal_s = clock.elapsed().as_secs_f64();
    write(&out.join("manifest.json"), manifest.to_json().as_bytes())?;
    let clock = std::time::Instant::now();
    write(
        &out.join("runs.csv"),
        tables::runs_csv(&manifest.point_axes, records).as_bytes(),
    )?;
    let runs_csv_s = clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();
    write(
        &out.join("summary.csv"),
        tables::summary_csv(&manifest.point_axes, &manifest.policies, records).as_bytes(),
    )?;
    Ok(OutputTimes {
        seal_s,
        runs_csv_s,
        summary_csv_s: clock.elapsed().as_secs_f64(),
    })
}

impl std::fmt::Display for OutputTimes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "chunks {:.2} s, runs.csv {:.2} s, summary.csv {:.2} s",
            self.seal_s, self.runs_csv_s, self.summary_csv_s
        )
    }
}
