//! Diagnostics: every problem of a load, with a stable code, a position, a labelled span and a
//! help line; rendered by miette for people and as JSON lines for tools.
//!
//! Codes are stable strings of the form `scn::<area>::<what>` (for example
//! `scn::unit::missing`); `docs/scn.md` lists them.

use crate::source::{SourceMap, Span};
use miette::{
    Diagnostic, GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceCode,
};
use std::fmt;
use std::sync::Arc;

/// How bad a problem is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The scenario cannot be used.
    Error,
    /// The scenario can be used, but probably says something unintended.
    Warning,
}

impl Severity {
    fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}

/// A problem while it is being collected (spans not yet turned into lines and columns).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Diag {
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub span: Option<Span>,
    pub label: String,
    pub help: Option<String>,
    pub notes: Vec<(Span, String)>,
}

impl Diag {
    /// An error at `span`.
    pub(crate) fn error(code: &'static str, span: Span, message: impl Into<String>) -> Diag {
        Diag {
            code,
            severity: Severity::Error,
            message: message.into(),
            span: Some(span),
            label: String::new(),
            help: None,
            notes: Vec::new(),
        }
    }

    /// An error with no position (only for problems no span can be found for).
    pub(crate) fn unplaced(code: &'static str, message: impl Into<String>) -> Diag {
        Diag {
            span: None,
            ..Diag::error(code, Span::default(), message)
        }
    }

    /// Sets the label on the primary span.
    pub(crate) fn label(mut self, label: impl Into<String>) -> Diag {
        self.label = label.into();
        self
    }

    /// Sets the help line.
    pub(crate) fn help(mut self, help: impl Into<String>) -> Diag {
        self.help = Some(help.into());
        self
    }

    /// Adds a secondary label (shown when it is in the same file as the primary span).
    pub(crate) fn note(mut self, span: Span, text: impl Into<String>) -> Diag {
        self.notes.push((span, text.into()));
        self
    }
}

/// One problem, positioned in its file.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Stable code, e.g. `scn::unit::missing`.
    pub code: &'static str,
    /// Error or warning.
    pub severity: Severity,
    /// What is wrong.
    pub message: String,
    /// The file as shown to the user (a relative path), if the problem has a position.
    pub file: Option<String>,
    /// 1-based line of the start of the span (0 without a position).
    pub line: usize,
    /// 1-based column, in characters (0 without a position).
    pub column: usize,
    /// 1-based line and column one past the end of the span.
    pub end: (usize, usize),
    /// The label on the span.
    pub label: String,
    /// How to fix it.
    pub help: Option<String>,
    source: Option<NamedSource<Arc<String>>>,
    labels: Vec<LabeledSpan>,
    bytes: Option<(usize, usize)>,
}

impl Problem {
    /// The byte range `[start, end)` of the span in its file's text, if it has a position
    /// (editors convert it to their own columns with [`Problem::source_text`]).
    pub fn byte_range(&self) -> Option<std::ops::Range<usize>> {
        self.bytes.map(|(a, b)| a..b)
    }

    /// The text of the file the problem is in, as it was read, if it has a position.
    pub fn source_text(&self) -> Option<&str> {
        self.source.as_ref().map(|s| s.inner().as_str())
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Problem {}

impl Diagnostic for Problem {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.code))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn SourceCode> {
        self.source.as_ref().map(|s| s as &dyn SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        if self.labels.is_empty() {
            None
        } else {
            Some(Box::new(self.labels.iter().cloned()))
        }
    }
}

/// Every problem found by one load (or format), in a stable order: by file, then position.
#[derive(Clone, Debug)]
pub struct Diagnostics {
    problems: Vec<Problem>,
}

impl Diagnostics {
    /// Positions `diags` in `map`'s files. Exact duplicates are dropped.
    pub(crate) fn new(map: &SourceMap, mut diags: Vec<Diag>) -> Diagnostics {
        diags.sort_by_key(|d| {
            d.span
                .map(|s| (0, s.file, s.start))
                .unwrap_or((1, Default::default(), 0))
        });
        diags.dedup_by(|a, b| a.code == b.code && a.span == b.span && a.message == b.message);
        let problems = diags.into_iter().map(|d| position(map, d)).collect();
        Diagnostics { problems }
    }

    /// The problems.
    pub fn problems(&self) -> &[Problem] {
        &self.problems
    }

    /// How many errors (not warnings) there are.
    pub fn error_count(&self) -> usize {
        self.problems
            .iter()
            .filter(|p| p.severity == Severity::Error)
            .count()
    }

    /// Whether any problem is an error.
    pub fn has_errors(&self) -> bool {
        self.error_count() > 0
    }

    /// Whether the list contains the code.
    pub fn has_code(&self, code: &str) -> bool {
        self.problems.iter().any(|p| p.code == code)
    }

    /// The codes in order (handy in tests).
    pub fn codes(&self) -> Vec<&'static str> {
        self.problems.iter().map(|p| p.code).collect()
    }

    /// Renders every problem with miette's graphical handler: ASCII art, no colour, 80
    /// columns, so that the output is the same on every terminal and in snapshots.
    pub fn render_human(&self) -> String {
        let handler = GraphicalReportHandler::new_themed(GraphicalTheme::none())
            .with_width(80)
            .with_links(false);
        let mut out = String::new();
        for p in &self.problems {
            let mut one = String::new();
            if handler.render_report(&mut one, p).is_err() {
                one = format!("{}: {}\n", p.code, p.message);
            }
            out.push_str(one.trim_end());
            out.push_str("\n\n");
        }
        let errors = self.error_count();
        let warnings = self.problems.len() - errors;
        out.push_str(&format!(
            "{errors} error{}, {warnings} warning{}\n",
            if errors == 1 { "" } else { "s" },
            if warnings == 1 { "" } else { "s" }
        ));
        out
    }

    /// One JSON object per line and per problem, with the fields `code`, `severity`, `file`,
    /// `line`, `column`, `end` (`{line, column}`), `message`, `label` and `help`.
    pub fn to_json(&self) -> String {
        let mut out = String::new();
        for p in &self.problems {
            let obj = serde_json::json!({
                "code": p.code,
                "severity": p.severity.as_str(),
                "file": p.file,
                "line": p.line,
                "column": p.column,
                "end": { "line": p.end.0, "column": p.end.1 },
                "message": p.message,
                "label": p.label,
                "help": p.help,
            });
            out.push_str(&obj.to_string());
            out.push('\n');
        }
        out
    }
}

fn position(map: &SourceMap, d: Diag) -> Problem {
    let bytes = d
        .span
        .filter(|s| (s.file.0 as usize) < map.len())
        .map(|s| (s.start as usize, s.end as usize));
    let (file, line, column, end, source, labels) = match d.span {
        Some(span) if (span.file.0 as usize) < map.len() => {
            let f = map.get(span.file);
            let (line, column) = f.line_col(span.start as usize);
            let end = f.line_col(span.end as usize);
            let primary = LabeledSpan::new_primary_with_span(
                (!d.label.is_empty()).then(|| d.label.clone()),
                (span.start as usize, span.len()),
            );
            let mut labels = vec![primary];
            for (s, text) in &d.notes {
                if s.file == span.file {
                    labels.push(LabeledSpan::new_with_span(
                        Some(text.clone()),
                        (s.start as usize, s.len()),
                    ));
                }
            }
            let source = NamedSource::new(&f.name, f.text.clone());
            (
                Some(f.name.clone()),
                line,
                column,
                end,
                Some(source),
                labels,
            )
        }
        _ => (None, 0, 0, (0, 0), None, Vec::new()),
    };
    Problem {
        code: d.code,
        severity: d.severity,
        message: d.message,
        file,
        line,
        column,
        end,
        label: d.label,
        help: d.help,
        source,
        labels,
        bytes,
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.error_count();
        write!(
            f,
            "{n} error{} in the scenario",
            if n == 1 { "" } else { "s" }
        )
    }
}

impl std::error::Error for Diagnostics {}

impl Diagnostic for Diagnostics {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new("scn::failed"))
    }

    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn Diagnostic> + 'a>> {
        Some(Box::new(self.problems.iter().map(|p| p as &dyn Diagnostic)))
    }
}
