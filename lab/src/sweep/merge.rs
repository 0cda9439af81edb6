//! `safegpt merge`: joins the folders of `--shard K/N` slices into the folder one run of the
//! whole sweep would have written.

use super::manifest::Manifest;
use super::record::RunRecord;
use super::store::read_records;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why folders could not be merged.
#[derive(Debug, Error)]
pub enum MergeError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// A record or manifest does not parse.
    #[error("{path} is not a sweep file: {message}")]
    Corrupt {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// The folders hold different sweeps.
    #[error("{a} and {b} hold different sweeps: {why}")]
    Mismatch {
        /// First folder.
        a: String,
        /// The other.
        b: String,
        /// What differs.
        why: String,
    },
    /// Some runs are in no folder.
    #[error(
        "{missing} of {total} runs are missing (first: {first}); merge every shard's folder, or finish the missing shards with `--resume`"
    )]
    Incomplete {
        /// How many.
        missing: usize,
        /// Runs in the sweep.
        total: usize,
        /// The first missing run id.
        first: String,
    },
    /// The same run differs between two folders.
    #[error("run {id} differs between {a} and {b}")]
    Conflict {
        /// Run id.
        id: String,
        /// First folder.
        a: String,
        /// The other.
        b: String,
    },
}

impl MergeError {
    pub(crate) fn io(path: &Path, e: std::io::Error) -> MergeError {
        MergeError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }
}

fn read_manifest(dir: &Path) -> Result<Manifest, MergeError> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| MergeError::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| MergeError::Corrupt {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Reads the shard folders `dirs`, checks that they are slices of one sweep and together
/// hold every run, and returns the whole sweep's manifest, its records by index, and for
/// each record the folder it came from.
pub fn merge(dirs: &[PathBuf]) -> Result<(Manifest, Vec<(RunRecord, PathBuf)>), MergeError> {
    let mut manifest: Option<(Manifest, &PathBuf)> = None;
    let mut records: BTreeMap<usize, (RunRecord, PathBuf)> = BTreeMap::new();
    for dir in dirs {
        let m = read_manifest(dir)?;
        match &manifest {
            Some((first, first_dir)) => {
                if let Some(why) = first.differs_from(&m) {
                    return Err(MergeError::Mismatch {
                        a: first_dir.display().to_string(),
                        b: dir.display().to_string(),
                        why,
                    });
                }
            }
            None => manifest = Some((m, dir)),
        }
        for r in read_records(&dir.join("runs"))? {
            if let Some((old, from)) = records.get(&r.index) {
                if *old != r {
                    return Err(MergeError::Conflict {
                        id: r.id.clone(),
                        a: from.display().to_string(),
                        b: dir.display().to_string(),
                    });
                }
                continue;
            }
            records.insert(r.index, (r, dir.clone()));
        }
    }
    let Some((mut manifest, _)) = manifest else {
        return Err(MergeError::Io {
            path: String::new(),
            message: "no folder to merge".into(),
        });
    };
    let total = manifest.runs_total;
    let missing: Vec<usize> = (0..total).filter(|i| !records.contains_key(i)).collect();
    if let Some(first) = missing.first() {
        return Err(MergeError::Incomplete {
            missing: missing.len(),
            total,
            first: format!("run-{first:05}"),
        });
    }
    manifest.shard = None;
    Ok((manifest, records.into_values().collect()))
}
