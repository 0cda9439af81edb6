//! Checkpoint files: reading and writing the learned layer's JSON on disk. The shield only
//! parses and prints checkpoints; the file system is touched here.

use safegpt_shield::learned::checkpoint::{Checkpoint, CheckpointError};
use std::path::Path;

/// Reads and checks a checkpoint file.
pub fn load(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let text = std::fs::read_to_string(path).map_err(|source| CheckpointError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Checkpoint::from_json(&text, &path.display().to_string())
}

/// Writes a checkpoint atomically (see [`safegpt_llm::io::write_atomic`]).
pub fn save(checkpoint: &Checkpoint, path: &Path) -> Result<(), CheckpointError> {
    safegpt_llm::io::write_atomic(path, checkpoint.to_json().as_bytes()).map_err(|e| {
        CheckpointError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    })
}
