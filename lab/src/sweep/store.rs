//! Where a sweep folder keeps its run records: one file per run, or chunks of many.
//!
//! - [`RecordFormat::Files`] (the default): `runs/run-00012.json`, one pretty record per run,
//!   written atomically (and flushed to disk) as the run ends.
//! - [`RecordFormat::Chunks`], for sweeps of many thousand runs: while the sweep runs, each
//!   finished record is appended as one JSON line to a journal of the process,
//!   `runs/journal-<pid>-<ns>.jsonl`; when the sweep ends the records are rewritten, sorted,
//!   into `runs/chunk-00003.jsonl` files (chunk *c* holds the runs with index
//!   `c * CHUNK_RUNS ..= (c + 1) * CHUNK_RUNS - 1` that the folder has) and the journals are
//!   removed. The chunks depend only on the records, so `--jobs`, `--shard` + `merge` and
//!   `--resume` give the same bytes as one uninterrupted run.
//!
//! A killed process keeps every line it wrote (the kernel holds it); a torn last line of a
//! journal is ignored on reading, so that run is run again. The reader takes records from
//! all three kinds of file, so a folder can be resumed in either format.

use super::merge::MergeError;
use super::record::RunRecord;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Runs per chunk file.
pub const CHUNK_RUNS: usize = 1000;

/// How run records are stored under `runs/`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RecordFormat {
    /// `run-00012.json`, one file per run.
    #[default]
    Files,
    /// `chunk-00000.jsonl`, [`CHUNK_RUNS`] runs per file.
    Chunks,
}

impl RecordFormat {
    /// Whether this is the default (so manifests of per-run folders leave the field out).
    pub fn is_files(&self) -> bool {
        *self == RecordFormat::Files
    }
}

impl std::str::FromStr for RecordFormat {
    type Err = String;

    fn from_str(s: &str) -> Result<RecordFormat, String> {
        match s {
            "files" => Ok(RecordFormat::Files),
            "chunks" => Ok(RecordFormat::Chunks),
            _ => Err(format!(
                "`{s}` is not a record format; write files or chunks"
            )),
        }
    }
}

impl std::fmt::Display for RecordFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RecordFormat::Files => "files",
            RecordFormat::Chunks => "chunks",
        })
    }
}

/// File name of chunk `c`.
fn chunk_name(c: usize) -> String {
    format!("chunk-{c:05}.jsonl")
}

fn is_chunk(name: &str) -> bool {
    name.starts_with("chunk-") && name.ends_with(".jsonl")
}

fn is_journal(name: &str) -> bool {
    name.starts_with("journal-") && name.ends_with(".jsonl")
}

fn is_run_file(name: &str) -> bool {
    name.starts_with("run-") && name.ends_with(".json")
}

fn corrupt(path: &Path, message: String) -> MergeError {
    MergeError::Corrupt {
        path: path.display().to_string(),
        message,
    }
}

/// Every record in `dir`, from per-run files, chunks and journals, sorted by index. A record
/// found twice must be the same both times. A file that does not parse is an error naming
/// it, except a journal's last line without its newline (a write cut short), which is left
/// out.
pub fn read_records(dir: &Path) -> Result<Vec<RunRecord>, MergeError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(MergeError::io(dir, e)),
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    let mut out: BTreeMap<usize, RunRecord> = BTreeMap::new();
    let mut add = |rec: RunRecord, path: &Path| -> Result<(), MergeError> {
        match out.get(&rec.index) {
            Some(old) if *old != rec => Err(corrupt(
                path,
                format!("it holds another record of {}; delete one of them", rec.id),
            )),
            Some(_) => Ok(()),
            None => {
                out.insert(rec.index, rec);
                Ok(())
            }
        }
    };
    for p in &paths {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if is_run_file(&name) {
            let text = std::fs::read_to_string(p).map_err(|e| MergeError::io(p, e))?;
            let rec: RunRecord = serde_json::from_str(&text)
                .map_err(|e| corrupt(p, format!("{e}; delete it to run that run again")))?;
            add(rec, p)?;
        } else if is_chunk(&name) || is_journal(&name) {
            let text = std::fs::read_to_string(p).map_err(|e| MergeError::io(p, e))?;
            let complete = text.rfind('\n').map_or(0, |i| i + 1);
            if is_chunk(&name) && complete != text.len() {
                return Err(corrupt(p, "its last line is cut short".into()));
            }
            for (n, line) in text[..complete].lines().enumerate() {
                let rec: RunRecord = serde_json::from_str(line).map_err(|e| {
                    corrupt(
                        p,
                        format!("line {}: {e}; delete that line to run it again", n + 1),
                    )
                })?;
                add(rec, p)?;
            }
        }
    }
    Ok(out.into_values().collect())
}

/// Where a running sweep puts each record as its run ends. Shared by the worker threads.
pub struct RecordSink {
    format: RecordFormat,
    dir: PathBuf,
    journal: Option<Mutex<(PathBuf, std::fs::File)>>,
}

impl RecordSink {
    /// A sink writing into `dir` (the folder's `runs/`, which must exist) in `format`.
    pub fn open(dir: &Path, format: RecordFormat) -> std::io::Result<RecordSink> {
        let journal = match format {
            RecordFormat::Files => None,
            RecordFormat::Chunks => {
                let nanos = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos());
                let path = dir.join(format!("journal-{}-{nanos}.jsonl", std::process::id()));
                let file = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(&path)?;
                Some(Mutex::new((path, file)))
            }
        };
        Ok(RecordSink {
            format,
            dir: dir.to_path_buf(),
            journal,
        })
    }

    /// Stores one finished record: its own file, or one line appended to the journal in a
    /// single write.
    pub fn put(&self, rec: &RunRecord) -> std::io::Result<()> {
        match (&self.journal, self.format) {
            (Some(j), RecordFormat::Chunks) => {
                let mut line = serde_json::to_string(rec).map_err(std::io::Error::other)?;
                line.push('\n');
                let mut guard = j.lock().unwrap_or_else(|e| e.into_inner());
                guard.1.write_all(line.as_bytes())
            }
            _ => crate::io::write_atomic(
                &self.dir.join(format!("{}.json", rec.id)),
                rec.to_json().as_bytes(),
            ),
        }
    }
}

/// Rewrites the records of a chunked folder's `dir` (all of them, sorted by index) as its
/// chunk files, each written atomically, then removes the journals and any chunk or per-run
/// file the records no longer need. Does nothing for [`RecordFormat::Files`].
pub fn seal(dir: &Path, format: RecordFormat, records: &[RunRecord]) -> std::io::Result<()> {
    if format == RecordFormat::Files {
        return Ok(());
    }
    // `records` is sorted by index, so each chunk is one run of consecutive records: write
    // it and let it go before building the next.
    let mut written: Vec<String> = Vec::new();
    for group in records.chunk_by(|a, b| a.index / CHUNK_RUNS == b.index / CHUNK_RUNS) {
        let mut text = String::new();
        for r in group {
            text.push_str(&serde_json::to_string(r).map_err(std::io::Error::other)?);
            text.push('\n');
        }
        let name = chunk_name(group[0].index / CHUNK_RUNS);
        crate::io::write_atomic(&dir.join(&name), text.as_bytes())?;
        written.push(name);
    }
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        let stale_chunk = is_chunk(&name) && !written.contains(&name);
        if is_journal(&name) || is_run_file(&name) || stale_chunk {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}

/// The record files of `from` (its `runs/`) that a merged folder copies as they are: the
/// per-run record and trace of `id`, when they exist.
pub fn per_run_files(from: &Path, id: &str) -> Vec<PathBuf> {
    [format!("{id}.json"), format!("{id}.trace.jsonl")]
        .into_iter()
        .map(|n| from.join("runs").join(n))
        .filter(|p| p.exists())
        .collect()
}
