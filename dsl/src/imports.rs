//! Reading a file and everything it imports, with cycle detection.
//!
//! `import "x.scn"` is resolved relative to the directory of the file that contains it. A file
//! imported twice along different routes is read once. Imports are read before the rest of a
//! file, wherever they are written. Only top-level `import` statements are followed.

use crate::ast::{File, StmtKind, ValueKind};
use crate::diagnostics::Diag;
use crate::grammar;
use crate::source::{FileId, SourceMap, Span};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

/// Texts that replace files on disk, by canonical path (see [`crate::load_text_checked`]).
pub type Overlay = std::collections::BTreeMap<PathBuf, String>;

/// A file read by a load.
pub(crate) struct Unit {
    /// Its id in the source map.
    pub id: FileId,
    /// The syntax tree, if it parsed.
    pub ast: Option<File>,
    /// Files it imports directly, in order.
    pub imports: Vec<FileId>,
}

/// A GeoJSON file named by a `geojson NAME = file("...")` definition in a `world` block, read
/// with the scenario files (relative to the file that names it, as imports are).
#[derive(Clone, Debug)]
pub(crate) struct GeoSource {
    /// Its id in the source map (diagnostics point into it).
    pub id: FileId,
    /// Its text.
    pub text: Arc<String>,
}

/// Every file of one load.
pub(crate) struct Workspace {
    pub map: SourceMap,
    pub units: Vec<Unit>,
    pub diags: Vec<Diag>,
    /// The GeoJSON files read, by the span of the path string that names them.
    pub geo_files: BTreeMap<Span, GeoSource>,
    /// The path strings of GeoJSON files that could not be read (already reported).
    pub geo_read_failed: BTreeSet<Span>,
    /// GeoJSON texts given in memory, by path as written (see [`Workspace::load`]).
    memory: BTreeMap<String, String>,
    /// Order in which files were read (the main file first): the `source_hash` order.
    pub read_order: Vec<FileId>,
    /// Canonical disk path of each unit, when it has one.
    canon: Vec<Option<PathBuf>>,
}

impl Workspace {
    /// Reads the main file from text. `disk` is where it lives (for resolving imports).
    /// An imported file whose canonical path is in `overlay` is read from there instead of
    /// from disk (an editor's unsaved text). GeoJSON files named in `memory`, by their path as
    /// written in `file("...")`, are taken from there instead of the disk.
    pub(crate) fn load(
        display: &str,
        text: String,
        disk: &Path,
        overlay: &Overlay,
        memory: BTreeMap<String, String>,
    ) -> Workspace {
        let mut ws = Workspace {
            memory,
            map: SourceMap::default(),
            units: Vec::new(),
            diags: Vec::new(),
            geo_files: BTreeMap::new(),
            geo_read_failed: BTreeSet::new(),
            read_order: Vec::new(),
            canon: Vec::new(),
        };
        let canon = std::fs::canonicalize(disk).ok();
        let mut stack = Vec::new();
        ws.visit(
            display.to_string(),
            text,
            disk.to_path_buf(),
            canon,
            &mut stack,
            overlay,
        );
        ws
    }

    /// The unit of a file id.
    pub(crate) fn unit(&self, id: FileId) -> Option<&Unit> {
        self.units.iter().find(|u| u.id == id)
    }

    fn visit(
        &mut self,
        display: String,
        text: String,
        disk: PathBuf,
        canon: Option<PathBuf>,
        stack: &mut Vec<(PathBuf, String)>,
        overlay: &Overlay,
    ) -> FileId {
        let id = self.map.add(display.clone(), text);
        self.read_order.push(id);
        let text = self.map.get(id).text.clone();
        let ast = match grammar::parse(id, &text) {
            Ok(f) => Some(f),
            Err(d) => {
                self.diags.push(*d);
                None
            }
        };
        let unit_index = self.units.len();
        self.units.push(Unit {
            id,
            ast: None,
            imports: Vec::new(),
        });
        self.canon.push(canon.clone());
        if let Some(c) = &canon {
            stack.push((c.clone(), display.clone()));
        }
        let mut imports = Vec::new();
        let targets: Vec<(String, Span)> = ast
            .iter()
            .flat_map(|f| f.stmts.iter())
            .filter_map(|s| match &s.kind {
                StmtKind::Import { path } => Some((path.value.clone(), s.span)),
                _ => None,
            })
            .collect();
        let dir = disk.parent().map(Path::to_path_buf).unwrap_or_default();
        let display_dir = Path::new(&display)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        for (target, span) in targets {
            let target_disk = dir.join(&target);
            let target_display = normalize(&display_dir.join(&target));
            let Ok(target_canon) = std::fs::canonicalize(&target_disk) else {
                self.diags.push(
                    Diag::error(
                        "scn::import::not_found",
                        span,
                        format!("cannot find `{target}` to import"),
                    )
                    .label(format!("looked for `{target_display}`"))
                    .help("import paths are relative to the file that imports them"),
                );
                continue;
            };
            if let Some(pos) = stack.iter().position(|(c, _)| *c == target_canon) {
                let mut chain: Vec<String> =
                    stack[pos..].iter().map(|(_, d)| format!("`{d}`")).collect();
                chain.push(format!("`{}`", stack[pos].1));
                self.diags.push(
                    Diag::error(
                        "scn::import::cycle",
                        span,
                        format!("import cycle: {}", chain.join(" -> ")),
                    )
                    .label("this import closes the cycle")
                    .help("move the shared part into a third file that both import"),
                );
                continue;
            }
            if let Some(i) = self
                .canon
                .iter()
                .position(|c| c.as_ref() == Some(&target_canon))
            {
                let existing = self.units[i].id;
                if !imports.contains(&existing) {
                    imports.push(existing);
                }
                continue;
            }
            let read = match overlay.get(&target_canon) {
                Some(text) => Ok(text.clone().into_bytes()),
                None => std::fs::read(&target_disk),
            };
            let text = match read {
                Ok(bytes) => match String::from_utf8(bytes) {
                    Ok(t) => t,
                    Err(_) => {
                        self.diags.push(
                            Diag::error(
                                "scn::import::encoding",
                                span,
                                format!("`{target}` is not UTF-8 text"),
                            )
                            .label("cannot be read as text")
                            .help("save the file as UTF-8"),
                        );
                        continue;
                    }
                },
                Err(e) => {
                    self.diags.push(
                        Diag::error(
                            "scn::import::read",
                            span,
                            format!("cannot read `{target}`: {e}"),
                        )
                        .label("unreadable")
                        .help("check the file's permissions"),
                    );
                    continue;
                }
            };
            let child = self.visit(
                target_display,
                text,
                target_disk,
                Some(target_canon),
                stack,
                overlay,
            );
            imports.push(child);
        }
        if canon.is_some() {
            stack.pop();
        }
        for (target, span) in ast.iter().flat_map(geojson_paths) {
            self.read_geojson(&dir, &display_dir, &target, span);
        }
        self.units[unit_index].ast = ast;
        self.units[unit_index].imports = imports;
        id
    }

    /// Reads the GeoJSON file `target` (relative to `dir` on disk, shown relative to
    /// `display_dir`), named by the string at `span`.
    fn read_geojson(&mut self, dir: &Path, display_dir: &Path, target: &str, span: Span) {
        let shown = normalize(&display_dir.join(target));
        let read = match self.memory.get(target) {
            Some(text) => Ok(text.clone().into_bytes()),
            None => std::fs::read(dir.join(target)),
        };
        let problem = match read {
            Ok(bytes) => match String::from_utf8(bytes) {
                Ok(text) => {
                    let id = self.map.add(shown, text);
                    self.read_order.push(id);
                    let text = self.map.get(id).text.clone();
                    self.geo_files.insert(span, GeoSource { id, text });
                    return;
                }
                Err(_) => Diag::error(
                    "scn::geojson::read",
                    span,
                    format!("`{target}` is not UTF-8 text"),
                )
                .label("cannot be read as text")
                .help("GeoJSON is UTF-8 (RFC 7946); save the file as UTF-8"),
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Diag::error(
                "scn::geojson::read",
                span,
                format!("cannot find `{target}` to import"),
            )
            .label(format!("looked for `{shown}`"))
            .help("GeoJSON paths are relative to the file that names them"),
            Err(e) => Diag::error(
                "scn::geojson::read",
                span,
                format!("cannot read `{target}`: {e}"),
            )
            .label("unreadable")
            .help("check the path and the file's permissions"),
        };
        self.geo_read_failed.insert(span);
        self.diags.push(problem);
    }

    /// Every file `id` imports, directly or not.
    pub(crate) fn imported_by(&self, id: FileId) -> BTreeSet<FileId> {
        let mut seen = BTreeSet::new();
        let mut todo = vec![id];
        while let Some(f) = todo.pop() {
            if let Some(u) = self.unit(f) {
                for &i in &u.imports {
                    if seen.insert(i) {
                        todo.push(i);
                    }
                }
            }
        }
        seen
    }

    /// Files in dependency order: every file after the files it imports (main file last).
    pub(crate) fn post_order(&self) -> Vec<FileId> {
        let mut out = Vec::new();
        let mut seen = BTreeSet::new();
        if let Some(first) = self.units.first() {
            self.post(first.id, &mut seen, &mut out);
        }
        out
    }

    fn post(&self, id: FileId, seen: &mut BTreeSet<FileId>, out: &mut Vec<FileId>) {
        if !seen.insert(id) {
            return;
        }
        if let Some(u) = self.unit(id) {
            for &i in &u.imports {
                self.post(i, seen, out);
            }
        }
        out.push(id);
    }
}

/// The paths of the `geojson NAME = file("path", ...)` definitions of a file's `world`
/// blocks, with the span of each path string. Other forms are left to lowering to report.
fn geojson_paths(file: &File) -> Vec<(String, Span)> {
    let mut out = Vec::new();
    for s in &file.stmts {
        let StmtKind::Block { kind, body, .. } = &s.kind else {
            continue;
        };
        if kind.name != "world" {
            continue;
        }
        for d in body {
            if let StmtKind::Definition { kind, value, .. } = &d.kind {
                if kind.name != "geojson" {
                    continue;
                }
                if let ValueKind::Call { name, args } = &value.kind {
                    let first = args.iter().find(|a| a.name.is_none());
                    if let (true, Some(ValueKind::Str(path))) =
                        (name.name == "file", first.map(|a| &a.value.kind))
                    {
                        out.push((path.value.clone(), path.span));
                    }
                }
            }
        }
    }
    out
}

/// Removes `.` and folds `dir/..` lexically, for display.
pub(crate) fn normalize(p: &Path) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if parts.last().is_some_and(|l| l != "..") {
                    parts.pop();
                } else {
                    parts.push("..".into());
                }
            }
            Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
            Component::RootDir => parts.push(String::new()),
            Component::Prefix(p) => parts.push(p.as_os_str().to_string_lossy().into_owned()),
        }
    }
    if parts.len() == 1 && parts[0].is_empty() {
        return "/".into();
    }
    parts.join("/")
}
