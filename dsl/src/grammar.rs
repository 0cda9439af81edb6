//! The pest grammar (`scn.pest`) and the conversion of its parse tree into [`crate::ast`].
//!
//! This is the only module that names pest types. Syntax errors become one diagnostic
//! (`scn::syntax`) whose message lists what was expected in words, not rule names.

use crate::ast::*;
use crate::diagnostics::Diag;
use crate::source::{FileId, Span};
use pest::Parser as _;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "scn.pest"]
struct ScnParser;

/// Parses a whole file.
pub(crate) fn parse(file: FileId, text: &str) -> Result<File, Box<Diag>> {
    let mut pairs = ScnParser::parse(Rule::file, text)
        .map_err(|_| Box::new(detailed_error(file, text, Rule::file)))?;
    let mut stmts = Vec::new();
    if let Some(top) = pairs.next() {
        for p in top.into_inner() {
            if p.as_rule() != Rule::EOI {
                stmts.push(stmt(file, p));
            }
        }
    }
    Ok(File { stmts })
}

/// Parses `path=value` as given to `--set`.
pub(crate) fn parse_override(file: FileId, text: &str) -> Result<(Path, Value), Box<Diag>> {
    let mut pairs = ScnParser::parse(Rule::set_override, text)
        .map_err(|_| Box::new(detailed_error(file, text, Rule::set_override)))?;
    let mut inner = pairs.next().map(|p| p.into_inner());
    let path_pair = inner.as_mut().and_then(|i| i.next());
    let value_pair = inner.as_mut().and_then(|i| i.next());
    match (path_pair, value_pair) {
        (Some(p), Some(v)) => Ok((path(file, p), value(file, v))),
        _ => Err(Box::new(
            Diag::error(
                "scn::set::syntax",
                Span::new(file, 0, text.len()),
                "malformed `--set`",
            )
            .help("write `--set path=value`, e.g. `--set fleet.size=20`"),
        )),
    }
}

fn span(file: FileId, p: &Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(file, s.start(), s.end())
}

fn ident(file: FileId, p: Pair<Rule>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span(file, &p),
    }
}

fn path(file: FileId, p: Pair<Rule>) -> Path {
    Path {
        segments: p.as_str().split('.').map(str::to_string).collect(),
        span: span(file, &p),
    }
}

fn string(file: FileId, p: Pair<Rule>) -> Str {
    let raw = p.as_str();
    let body = &raw[1..raw.len() - 1];
    let mut value = String::with_capacity(body.len());
    let mut chars = body.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => value.push('\n'),
                Some('t') => value.push('\t'),
                Some(other) => value.push(other),
                None => {}
            }
        } else {
            value.push(c);
        }
    }
    Str {
        value,
        raw: raw.to_string(),
        span: span(file, &p),
    }
}

fn num_text(text: &str) -> Num {
    let text = text.to_string();
    let parsed = if text.contains('_') {
        text.replace('_', "").parse::<f64>()
    } else {
        text.parse::<f64>()
    };
    let value = parsed.unwrap_or(f64::NAN);
    Num { text, value }
}

fn stmt(file: FileId, p: Pair<Rule>) -> Stmt {
    let sp = span(file, &p);
    let rule = p.as_rule();
    let mut k = p.into_inner();
    let kind = match rule {
        Rule::import_stmt => {
            let _kw = k.next();
            StmtKind::Import {
                path: string(file, next(&mut k)),
            }
        }
        Rule::param_stmt => {
            let _kw = k.next();
            let name = ident(file, next(&mut k));
            StmtKind::Param {
                name,
                value: value(file, next(&mut k)),
            }
        }
        Rule::require_stmt => {
            let _kw = k.next();
            let condition = condition(file, next(&mut k));
            StmtKind::Require {
                condition,
                message: k.next().map(|m| string(file, m)),
            }
        }
        Rule::sweep_block => {
            let _kw = k.next();
            let axes = k
                .map(|a| {
                    let asp = span(file, &a);
                    let mut ak = a.into_inner();
                    let path = path(file, next(&mut ak));
                    Axis {
                        path,
                        values: value(file, next(&mut ak)),
                        span: asp,
                    }
                })
                .collect();
            StmtKind::Sweep { axes }
        }
        Rule::block => {
            let kind = ident(file, next(&mut k));
            let mut label = None;
            let mut body = Vec::new();
            for c in k {
                if c.as_rule() == Rule::ident {
                    label = Some(ident(file, c));
                } else {
                    body.push(stmt(file, c));
                }
            }
            StmtKind::Block { kind, label, body }
        }
        Rule::definition => {
            let kind = ident(file, next(&mut k));
            let label = ident(file, next(&mut k));
            StmtKind::Definition {
                kind,
                label,
                value: value(file, next(&mut k)),
            }
        }
        _ => {
            let key = ident(file, next(&mut k));
            StmtKind::Assignment {
                key,
                value: value(file, next(&mut k)),
            }
        }
    };
    Stmt { kind, span: sp }
}

/// The next child; the grammar guarantees it exists.
fn next<'i>(k: &mut impl Iterator<Item = Pair<'i, Rule>>) -> Pair<'i, Rule> {
    k.next().expect("the grammar guarantees this child")
}

fn condition(file: FileId, p: Pair<Rule>) -> Condition {
    let inner = next(&mut p.into_inner());
    match inner.as_rule() {
        Rule::comparison => {
            let mut k = inner.into_inner();
            let lhs = operand(file, next(&mut k));
            let op = match next(&mut k).as_str() {
                "<" => CmpOp::Lt,
                "<=" => CmpOp::Le,
                ">" => CmpOp::Gt,
                ">=" => CmpOp::Ge,
                "==" => CmpOp::Eq,
                _ => CmpOp::Ne,
            };
            let rhs = operand(file, next(&mut k));
            Condition::Compare { lhs, op, rhs }
        }
        _ => Condition::Check(path(file, next(&mut inner.into_inner()))),
    }
}

fn operand(file: FileId, p: Pair<Rule>) -> Operand {
    let inner = next(&mut p.into_inner());
    if inner.as_rule() == Rule::path {
        Operand::Path(path(file, inner))
    } else {
        Operand::Value(value_of(file, inner))
    }
}

fn value(file: FileId, p: Pair<Rule>) -> Value {
    value_of(file, p)
}

/// Converts one of the alternatives of `value` (or a `scalar`).
fn value_of(file: FileId, p: Pair<Rule>) -> Value {
    let sp = span(file, &p);
    let kind = match p.as_rule() {
        Rule::quantity => {
            let text = p.as_str();
            let start = p.as_span().start();
            let n_end = number_len(text);
            let number = num_text(&text[..n_end]);
            let rest = &text[n_end..];
            let unit = rest.trim_start_matches([' ', '\t']);
            if unit.is_empty() {
                ValueKind::Number(number)
            } else {
                let u_start = start + text.len() - unit.len();
                ValueKind::Quantity {
                    number,
                    unit: unit.to_string(),
                    unit_span: Span::new(file, u_start, start + text.len()),
                }
            }
        }
        Rule::scalar_value => {
            let mut k = p.into_inner();
            let first = value_of(file, next(&mut k));
            match k.next() {
                None => return first,
                Some(tail) if tail.as_rule() == Rule::range_tail => {
                    let hi = value_of(file, next(&mut tail.into_inner()));
                    ValueKind::Range(Box::new(first), Box::new(hi))
                }
                Some(tail) if tail.as_rule() == Rule::of_tail => {
                    let step = tail
                        .into_inner()
                        .find(|x| x.as_rule() == Rule::quantity)
                        .map(|q| value_of(file, q))
                        .expect("the grammar guarantees a step quantity");
                    match first.kind {
                        ValueKind::Quantity { number, unit, .. } => ValueKind::StepsOf {
                            steps: number,
                            unit,
                            step: Box::new(step),
                        },
                        ValueKind::Number(number) => ValueKind::StepsOf {
                            steps: number,
                            unit: String::new(),
                            step: Box::new(step),
                        },
                        _ => return first,
                    }
                }
                Some(tail) => {
                    let step = tail
                        .into_inner()
                        .find(|x| x.as_rule() == Rule::quantity)
                        .map(|q| value_of(file, q))
                        .expect("the grammar guarantees a step quantity");
                    ValueKind::DurationInSteps {
                        duration: Box::new(first),
                        step: Box::new(step),
                    }
                }
            }
        }
        Rule::string => ValueKind::Str(string(file, p)),
        Rule::ident => ValueKind::Ident(p.as_str().to_string()),
        Rule::tuple => ValueKind::Tuple(p.into_inner().map(|v| value(file, v)).collect()),
        Rule::point => ValueKind::Tuple(p.into_inner().map(|q| value_of(file, q)).collect()),
        Rule::list => ValueKind::List(p.into_inner().map(|v| value(file, v)).collect()),
        Rule::call => {
            let mut k = p.into_inner();
            let name = ident(file, next(&mut k));
            let args = k
                .map(|a| {
                    let mut ak: Vec<Pair<Rule>> = a.into_inner().collect();
                    let value_pair = ak.pop().expect("the grammar guarantees a value");
                    Arg {
                        name: ak.pop().map(|n| ident(file, n)),
                        value: value(file, value_pair),
                    }
                })
                .collect();
            ValueKind::Call { name, args }
        }
        _ => ValueKind::Ident(p.as_str().to_string()),
    };
    Value { kind, span: sp }
}

/// Length of the number at the start of a `quantity` token (mirrors the `number` rule).
fn number_len(t: &str) -> usize {
    let b = t.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len()
            && (b[i].is_ascii_digit()
                || (b[i] == b'_' && i + 1 < b.len() && b[i + 1].is_ascii_digit()))
        {
            i += 1;
        }
        i
    };
    let mut i = usize::from(b.first() == Some(&b'-'));
    i = digits(i);
    if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
        i = digits(i + 1);
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            i = j;
        }
    }
    i
}

/// Human names for the rules, exhaustively (adding a rule without a name fails to compile).
fn rule_name(r: Rule) -> &'static str {
    match r {
        Rule::EOI => "end of file",
        Rule::WHITESPACE | Rule::COMMENT | Rule::kw_steps | Rule::kw_of | Rule::kw_in => "",
        Rule::file | Rule::statement => "a statement",
        Rule::import_stmt | Rule::kw_import | Rule::param_stmt | Rule::kw_param => "a statement",
        Rule::require_stmt | Rule::kw_require => "a statement",
        Rule::condition | Rule::comparison | Rule::check => "a condition",
        Rule::operand => "a value or a field path",
        Rule::cmp_op => "a comparison (`<`, `<=`, `>`, `>=`, `==`, `!=`)",
        Rule::sweep_block | Rule::kw_sweep => "a statement",
        Rule::axis => "a sweep axis (`path = [values]`)",
        Rule::block => "a block",
        Rule::definition => "a definition",
        Rule::assignment => "an assignment",
        Rule::value | Rule::scalar => "a value",
        Rule::steps_tail | Rule::of_tail => "a horizon (`300 steps of 10 s`)",
        Rule::scalar_value => "a value",
        Rule::range_tail => "a range (`1..10`)",
        Rule::quantity => "a quantity (`10 m`)",
        Rule::unit | Rule::unit_term => "a unit",
        Rule::number | Rule::digits => "a number",
        Rule::string => "a string",
        Rule::call | Rule::call_name => "a call",
        Rule::argument => "an argument",
        Rule::tuple | Rule::point | Rule::inline => "a tuple `(x, y)`",
        Rule::list => "a list `[a, b]`",
        Rule::path => "a dotted path",
        Rule::ident | Rule::ident_char => "a name",
        Rule::set_override => "",
    }
}

/// Serialises the detailed re-parses: pest's error-detail switch is process-wide.
static DETAIL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Parses a failing input again with pest's error detail on (tracking the tokens tried costs
/// about a third of the parse time, so the first attempt runs without it).
fn detailed_error(file: FileId, text: &str, rule: Rule) -> Diag {
    let guard = DETAIL.lock().unwrap_or_else(|e| e.into_inner());
    pest::set_error_detail(true);
    let result = ScnParser::parse(rule, text);
    pest::set_error_detail(false);
    drop(guard);
    match result {
        Err(e) => syntax_error(file, text, e),
        Ok(_) => Diag::error("scn::syntax", Span::new(file, 0, 0), "syntax error")
            .label("here")
            .help("see docs/scn.md for the forms a statement can take"),
    }
}

fn syntax_error(file: FileId, text: &str, e: pest::error::Error<Rule>) -> Diag {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let pos = pos.min(text.len());
    let mut expected: Vec<String> = Vec::new();
    if let Some(attempts) = e.parse_attempts() {
        for t in attempts.expected_tokens() {
            let token = t.to_string();
            let shown = format!("`{token}`");
            if ["=", "{", "}", ",", ")", "]"].contains(&token.as_str())
                && !expected.contains(&shown)
            {
                expected.push(shown);
            }
        }
    }
    if let pest::error::ErrorVariant::ParsingError { positives, .. } = &e.variant {
        for r in positives {
            let name = rule_name(*r).to_string();
            if !expected.contains(&name) && !name.is_empty() {
                expected.push(name);
            }
        }
    }
    const VALUE_FORMS: [&str; 6] = [
        "a call",
        "a list `[a, b]`",
        "a name",
        "a quantity (`10 m`)",
        "a string",
        "a tuple `(x, y)`",
    ];
    if VALUE_FORMS
        .iter()
        .filter(|f| expected.iter().any(|e| e == *f))
        .count()
        >= 4
    {
        expected.retain(|e| !VALUE_FORMS.contains(&e.as_str()));
        expected.push("a value (`10 m`, `\"text\"`, `[a, b]`, `(x, y)`, `name`)".into());
    }
    expected.sort();
    let rest = &text[pos..];
    let found_len = match rest.chars().next() {
        None => 0,
        Some(c) if c.is_ascii_alphanumeric() || c == '_' => rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len()),
        Some(c) => c.len_utf8(),
    };
    let found = if found_len == 0 {
        "end of file".to_string()
    } else {
        format!("`{}`", &rest[..found_len])
    };
    let list = match expected.len() {
        0 => "something else".to_string(),
        1 => expected[0].clone(),
        n => format!("{} or {}", expected[..n - 1].join(", "), expected[n - 1]),
    };
    let before = text[..pos].trim_end();
    if rest.starts_with('"') {
        let line_end = rest.find('\n').unwrap_or(rest.len());
        return Diag::error(
            "scn::syntax",
            Span::new(file, pos, pos + line_end),
            "syntax error: this string is not closed",
        )
        .label("no closing `\"` on this line")
        .help("close the string on the same line: \"text\"");
    }
    let help = if rest.starts_with(':') {
        "`.scn` assigns with `=`, e.g. `count = 100`".to_string()
    } else if rest.starts_with('\'') {
        "strings use double quotes: \"text\"".to_string()
    } else if rest.starts_with('"') {
        "a string must close on the same line: \"text\"".to_string()
    } else if rest.starts_with('{') && before.ends_with('=') {
        "a block is written `name { ... }`, without `=`".to_string()
    } else if found_len == 0 && expected.iter().any(|x| x == "`}`") {
        "a block is not closed: add `}`".to_string()
    } else if rest.starts_with('/') {
        "write a unit without spaces inside it, e.g. `15 m/s`".to_string()
    } else {
        "see docs/scn.md for the forms a statement can take".to_string()
    };
    Diag::error(
        "scn::syntax",
        Span::new(file, pos, pos + found_len),
        format!("syntax error: expected {list}, found {found}"),
    )
    .label("unexpected here")
    .help(help)
}
