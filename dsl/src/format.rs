//! `safegpt fmt`: one canonical layout.
//!
//! - one statement per line, four spaces per level, `;` dropped, `{` on the header line;
//! - numbers, strings and units exactly as written, one space between a number and its unit;
//! - at most one blank line between statements (kept where the source had one or more);
//! - comments kept: on their own line before the next statement, or at the end of the line
//!   they ended in the source. Comments between the elements of a list make that list
//!   multi-line with the comments beside their elements; any other comment inside a
//!   statement is moved to a line of its own above it;
//! - a list longer than fits in 100 columns is written one element per line.
//!
//! The formatter prints the syntax tree (with comments re-attached by position), so
//! `parse(fmt(x)) == parse(x)` up to spans, and `fmt(fmt(x)) == fmt(x)`.

use crate::ast::*;
use crate::diagnostics::Diagnostics;
use crate::grammar;
use crate::source::{FileId, SourceMap};

const INDENT: &str = "    ";
const WIDTH: usize = 100;

/// Formats `.scn` source text; the text must parse.
pub fn format_source(source: &str) -> Result<String, Diagnostics> {
    format_named("<input>", source)
}

/// Formats source text whose diagnostics should name `name`.
pub fn format_named(name: &str, source: &str) -> Result<String, Diagnostics> {
    let mut map = SourceMap::default();
    let id = map.add(name, source);
    let file = grammar::parse(id, source).map_err(|d| Diagnostics::new(&map, vec![*d]))?;
    Ok(print(&file, source))
}

/// Prints a tree (with the comments of `source`, which the tree's spans index into; pass `""`
/// for a tree built in code).
pub fn print(file: &File, source: &str) -> String {
    let mut p = Printer {
        src: source,
        comments: scan_comments(source),
        next: 0,
        out: String::new(),
    };
    let items: Vec<Item> = file.stmts.iter().map(Item::Stmt).collect();
    p.items(&items, 0, source.len());
    if !p.out.is_empty() && !p.out.ends_with('\n') {
        p.out.push('\n');
    }
    p.out
}

/// Byte ranges of `#` comments (to the end of their line), skipping `#` inside strings.
fn scan_comments(src: &str) -> Vec<(usize, usize)> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut in_str = false;
    while i < b.len() {
        match b[i] {
            b'\\' if in_str => i += 1,
            b'"' => in_str = !in_str,
            b'\n' => in_str = false,
            b'#' if !in_str => {
                let end = src[i..].find('\n').map(|e| i + e).unwrap_or(src.len());
                out.push((i, end));
                i = end;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

#[derive(Clone, Copy)]
enum Item<'a> {
    Stmt(&'a Stmt),
    Axis(&'a Axis),
}

impl Item<'_> {
    fn span(&self) -> (usize, usize) {
        let s = match self {
            Item::Stmt(s) => s.span,
            Item::Axis(a) => a.span,
        };
        (s.start as usize, s.end as usize)
    }
}

struct Printer<'s> {
    src: &'s str,
    comments: Vec<(usize, usize)>,
    next: usize,
    out: String,
}

impl Printer<'_> {
    fn slice(&self, a: usize, b: usize) -> &str {
        self.src.get(a..b).unwrap_or("")
    }

    fn gap_has_blank(&self, prev: Option<usize>, pos: usize) -> bool {
        prev.is_some_and(|p| p <= pos && self.slice(p, pos).matches('\n').count() >= 2)
    }

    fn line(&mut self, indent: usize, text: &str) {
        for _ in 0..indent {
            self.out.push_str(INDENT);
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn comment_text(&self, c: (usize, usize)) -> String {
        self.slice(c.0, c.1).trim_end().to_string()
    }

    /// Prints items, with the comments before `end` that precede or follow them.
    fn items(&mut self, items: &[Item], indent: usize, end: usize) {
        let mut prev: Option<usize> = None;
        for (k, item) in items.iter().enumerate() {
            let (start, stop) = item.span();
            let limit = items.get(k + 1).map(|n| n.span().0).unwrap_or(end);
            while self.next < self.comments.len() && self.comments[self.next].0 < start {
                let c = self.comments[self.next];
                if self.gap_has_blank(prev, c.0) {
                    self.out.push('\n');
                }
                let t = self.comment_text(c);
                self.line(indent, &t);
                prev = Some(c.1);
                self.next += 1;
            }
            if self.gap_has_blank(prev, start) {
                self.out.push('\n');
            }
            match item {
                Item::Stmt(s) => self.stmt(s, indent),
                Item::Axis(a) => {
                    let prefix = format!("{} = ", a.path.dotted());
                    self.valued(indent, &prefix, &a.values, (start, stop));
                }
            }
            prev = Some(self.trailing(stop, limit));
        }
        while self.next < self.comments.len() && self.comments[self.next].0 < end {
            let c = self.comments[self.next];
            if self.gap_has_blank(prev, c.0) {
                self.out.push('\n');
            }
            let t = self.comment_text(c);
            self.line(indent, &t);
            prev = Some(c.1);
            self.next += 1;
        }
    }

    /// Appends a comment that starts on the line where the source position `stop` is; returns
    /// where the item (with that comment) ends.
    fn trailing(&mut self, stop: usize, limit: usize) -> usize {
        if let Some(&c) = self.comments.get(self.next) {
            if c.0 >= stop && c.0 < limit && !self.slice(stop, c.0).contains('\n') {
                let t = self.comment_text(c);
                if self.out.ends_with('\n') {
                    self.out.pop();
                }
                self.out.push_str("  ");
                self.out.push_str(&t);
                self.out.push('\n');
                self.next += 1;
                return c.1;
            }
        }
        stop
    }

    /// Comments strictly inside `[a, b)`, taken out of the queue, printed on their own lines.
    fn hoist(&mut self, indent: usize, a: usize, b: usize) {
        while let Some(&c) = self.comments.get(self.next) {
            if c.0 >= a && c.0 < b {
                let t = self.comment_text(c);
                self.line(indent, &t);
                self.next += 1;
            } else {
                break;
            }
        }
    }

    fn stmt(&mut self, s: &Stmt, indent: usize) {
        let span = (s.span.start as usize, s.span.end as usize);
        match &s.kind {
            StmtKind::Block { kind, label, body } => {
                let header = match label {
                    Some(l) => format!("{} {}", kind.name, l.name),
                    None => kind.name.clone(),
                };
                let close = span.1.saturating_sub(1);
                let has_comments = self
                    .comments
                    .get(self.next)
                    .is_some_and(|c| c.0 < close && c.0 >= span.0);
                if body.is_empty() && !has_comments {
                    self.line(indent, &format!("{header} {{}}"));
                    return;
                }
                self.line(indent, &format!("{header} {{"));
                let items: Vec<Item> = body.iter().map(Item::Stmt).collect();
                self.items(&items, indent + 1, close);
                self.line(indent, "}");
            }
            StmtKind::Sweep { axes } => {
                let close = span.1.saturating_sub(1);
                let has_comments = self
                    .comments
                    .get(self.next)
                    .is_some_and(|c| c.0 < close && c.0 >= span.0);
                if axes.is_empty() && !has_comments {
                    self.line(indent, "sweep {}");
                    return;
                }
                self.line(indent, "sweep {");
                let items: Vec<Item> = axes.iter().map(Item::Axis).collect();
                self.items(&items, indent + 1, close);
                self.line(indent, "}");
            }
            StmtKind::Import { path } => {
                self.hoist(indent, span.0, span.1);
                self.line(indent, &format!("import {}", path.raw));
            }
            StmtKind::Require { condition, message } => {
                self.hoist(indent, span.0, span.1);
                let mut t = format!("require {}", condition_text(condition));
                if let Some(m) = message {
                    t.push(' ');
                    t.push_str(&m.raw);
                }
                self.line(indent, &t);
            }
            StmtKind::Param { name, value } => {
                self.valued(indent, &format!("param {} = ", name.name), value, span)
            }
            StmtKind::Definition { kind, label, value } => self.valued(
                indent,
                &format!("{} {} = ", kind.name, label.name),
                value,
                span,
            ),
            StmtKind::Assignment { key, value } => {
                self.valued(indent, &format!("{} = ", key.name), value, span)
            }
        }
    }

    /// `prefix value`, with a list value laid out one element per line when it has comments
    /// between its elements or does not fit.
    fn valued(&mut self, indent: usize, prefix: &str, value: &Value, span: (usize, usize)) {
        let inline = format!("{prefix}{}", value_text(value));
        let ValueKind::List(items) = &value.kind else {
            self.hoist(indent, span.0, span.1);
            self.line(indent, &inline);
            return;
        };
        let (vs, ve) = (value.span.start as usize, value.span.end as usize);
        let inside: Vec<(usize, usize)> = self.comments[self.next..]
            .iter()
            .copied()
            .take_while(|c| c.0 < ve)
            .filter(|c| c.0 >= vs)
            .collect();
        let in_element = |c: &(usize, usize)| {
            items
                .iter()
                .any(|i| c.0 >= i.span.start as usize && c.0 < i.span.end as usize)
        };
        let between = inside.iter().any(|c| !in_element(c));
        let fits = indent * INDENT.len() + inline.len() <= WIDTH;
        if !between && (fits || items.is_empty()) {
            self.hoist(indent, span.0, span.1);
            self.line(indent, &inline);
            return;
        }
        // Comments inside elements (and before the list) go above the statement.
        let mut attached: Vec<(usize, usize)> = Vec::new();
        while let Some(&c) = self.comments.get(self.next) {
            if c.0 >= ve || c.0 >= span.1 {
                break;
            }
            if c.0 < vs || in_element(&c) {
                let t = self.comment_text(c);
                self.line(indent, &t);
            } else {
                attached.push(c);
            }
            self.next += 1;
        }
        self.line(indent, &format!("{prefix}["));
        let mut queue = attached.into_iter().peekable();
        for (k, item) in items.iter().enumerate() {
            let (is, ie) = (item.span.start as usize, item.span.end as usize);
            while let Some(&c) = queue.peek() {
                if c.0 < is {
                    let t = self.comment_text(c);
                    self.line(indent + 1, &t);
                    queue.next();
                } else {
                    break;
                }
            }
            let mut text = format!("{},", value_text(item));
            let limit = items
                .get(k + 1)
                .map(|n| n.span.start as usize)
                .unwrap_or(ve);
            if let Some(&c) = queue.peek() {
                if c.0 >= ie && c.0 < limit && !self.slice(ie, c.0).contains('\n') {
                    text.push_str("  ");
                    text.push_str(&self.comment_text(c));
                    queue.next();
                }
            }
            self.line(indent + 1, &text);
        }
        for c in queue {
            let t = self.comment_text(c);
            self.line(indent + 1, &t);
        }
        self.line(indent, "]");
    }
}

fn condition_text(c: &Condition) -> String {
    match c {
        Condition::Check(p) => p.dotted(),
        Condition::Compare { lhs, op, rhs } => format!(
            "{} {} {}",
            operand_text(lhs),
            op.symbol(),
            operand_text(rhs)
        ),
    }
}

fn operand_text(o: &Operand) -> String {
    match o {
        Operand::Value(v) => value_text(v),
        Operand::Path(p) => p.dotted(),
    }
}

/// A value on one line, in canonical form.
pub fn value_text(v: &Value) -> String {
    match &v.kind {
        ValueKind::Number(n) => n.text.clone(),
        ValueKind::Quantity { number, unit, .. } => format!("{} {unit}", number.text),
        ValueKind::Str(s) => s.raw.clone(),
        ValueKind::Ident(s) => s.clone(),
        ValueKind::Tuple(items) => format!("({})", join(items)),
        ValueKind::List(items) => format!("[{}]", join(items)),
        ValueKind::Range(a, b) => format!("{}..{}", value_text(a), value_text(b)),
        ValueKind::Call { name, args } => {
            let parts: Vec<String> = args
                .iter()
                .map(|a| match &a.name {
                    Some(n) => format!("{} = {}", n.name, value_text(&a.value)),
                    None => value_text(&a.value),
                })
                .collect();
            format!("{}({})", name.name, parts.join(", "))
        }
        ValueKind::StepsOf { steps, unit, step } if unit.is_empty() => {
            format!("{} of {}", steps.text, value_text(step))
        }
        ValueKind::StepsOf { steps, unit, step } => {
            format!("{} {unit} of {}", steps.text, value_text(step))
        }
        ValueKind::DurationInSteps { duration, step } => {
            format!("{} in steps of {}", value_text(duration), value_text(step))
        }
    }
}

fn join(items: &[Value]) -> String {
    items.iter().map(value_text).collect::<Vec<_>>().join(", ")
}

/// Parses source text into a tree (for tests: `parse(fmt(x)) == parse(x)`).
pub fn parse_tree(source: &str) -> Result<File, Diagnostics> {
    let mut map = SourceMap::default();
    let id: FileId = map.add("<input>", source);
    grammar::parse(id, source).map_err(|d| Diagnostics::new(&map, vec![*d]))
}
