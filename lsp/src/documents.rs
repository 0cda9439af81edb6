//! The open documents (their unsaved text) and the files a document reaches through its
//! imports, read from the open documents first and from disk otherwise.

use crate::syntax;
use lsp_types::Url;
use safegpt_dsl::Overlay;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The most files one document's imports are followed to (a bound against huge trees; the
/// dsl's own load has no such limit and reports everything).
const MAX_FILES: usize = 256;

/// The documents the editor has open, by URI, with their current text.
#[derive(Debug, Default)]
pub(crate) struct Documents {
    open: BTreeMap<Url, String>,
}

/// One file reached from a document: where it is and its text.
#[derive(Clone, Debug)]
pub(crate) struct SourceFile {
    /// Its URI.
    pub(crate) uri: Url,
    /// Its path on disk, if it is a file.
    pub(crate) path: Option<PathBuf>,
    /// Its text (the editor's if open).
    pub(crate) text: String,
}

impl Documents {
    /// Opens or replaces a document.
    pub(crate) fn set(&mut self, uri: Url, text: String) {
        self.open.insert(uri, text);
    }

    /// Closes a document.
    pub(crate) fn close(&mut self, uri: &Url) {
        self.open.remove(uri);
    }

    /// The text of an open document.
    pub(crate) fn get(&self, uri: &Url) -> Option<&str> {
        self.open.get(uri).map(String::as_str)
    }

    /// The open documents' URIs, in order.
    pub(crate) fn uris(&self) -> Vec<Url> {
        self.open.keys().cloned().collect()
    }

    /// The open documents that are files, by canonical path: what the dsl reads instead of
    /// the disk.
    pub(crate) fn overlay(&self) -> Overlay {
        self.open
            .iter()
            .filter_map(|(uri, text)| {
                let path = uri.to_file_path().ok()?;
                Some((std::fs::canonicalize(path).ok()?, text.clone()))
            })
            .collect()
    }

    /// The text of the file at `path`: the open document's if there is one, else the disk's.
    pub(crate) fn read(&self, path: &Path) -> Option<String> {
        if let Ok(uri) = Url::from_file_path(path) {
            if let Some(t) = self.open.get(&uri) {
                return Some(t.clone());
            }
        }
        let canon = std::fs::canonicalize(path).ok();
        if let Some(c) = &canon {
            if let Some((_, t)) = self.open.iter().find(|(u, _)| {
                u.to_file_path()
                    .ok()
                    .and_then(|p| std::fs::canonicalize(p).ok())
                    .as_ref()
                    == Some(c)
            }) {
                return Some(t.clone());
            }
        }
        std::fs::read_to_string(path).ok()
    }

    /// The document at `uri` (with `text`) and every file it imports, directly or not, in
    /// depth-first statement order (the document first); each file once; unreadable imports
    /// are skipped.
    pub(crate) fn closure(&self, uri: &Url, text: &str) -> Vec<SourceFile> {
        let mut out = vec![SourceFile {
            uri: uri.clone(),
            path: uri.to_file_path().ok(),
            text: text.to_string(),
        }];
        let mut seen: BTreeSet<PathBuf> = out[0]
            .path
            .iter()
            .filter_map(|p| std::fs::canonicalize(p).ok())
            .collect();
        let mut i = 0;
        while i < out.len() && out.len() < MAX_FILES {
            let Some(dir) = out[i]
                .path
                .as_ref()
                .and_then(|p| p.parent())
                .map(Path::to_path_buf)
            else {
                i += 1;
                continue;
            };
            let mut found = Vec::new();
            for imp in syntax::imports(&out[i].text) {
                let path = dir.join(&imp.path);
                let Ok(canon) = std::fs::canonicalize(&path) else {
                    continue;
                };
                if !seen.insert(canon) {
                    continue;
                }
                let (Some(text), Ok(uri)) = (self.read(&path), Url::from_file_path(&path)) else {
                    continue;
                };
                found.push(SourceFile {
                    uri,
                    path: Some(path),
                    text,
                });
            }
            i += 1;
            for (k, f) in found.into_iter().enumerate() {
                out.insert(i + k, f);
            }
        }
        out
    }
}

/// Where `import "target"` in the file at `from` points, if `from` is a file.
pub(crate) fn import_target(from: &Url, target: &str) -> Option<PathBuf> {
    let path = from.to_file_path().ok()?;
    Some(path.parent()?.join(target))
}
