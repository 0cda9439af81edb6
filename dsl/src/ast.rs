//! The syntax tree of one `.scn` file: plain data, a span on every node, units kept as written.
//!
//! Produced by [`crate::grammar::parse`]; consumed by the resolver, the lowering and the
//! formatter. Nothing here knows about pest.

use crate::source::Span;

/// One parsed file: its statements in source order.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    /// Top-level statements.
    pub stmts: Vec<Stmt>,
}

/// A statement with the span it covers.
#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    /// What the statement says.
    pub kind: StmtKind,
    /// From its first to its last character (not including a `;`).
    pub span: Span,
}

/// The statement forms of the language.
#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `import "path.scn"`.
    Import {
        /// The path as written, unescaped.
        path: Str,
    },
    /// `param name = value`.
    Param {
        /// The parameter name.
        name: Ident,
        /// Its default value.
        value: Value,
    },
    /// `require condition "message"`.
    Require {
        /// What must hold.
        condition: Condition,
        /// Optional text shown when it fails.
        message: Option<Str>,
    },
    /// `sweep { path = values ... }`.
    Sweep {
        /// The axes, in order (the first varies slowest).
        axes: Vec<Axis>,
    },
    /// `kind label { ... }` or `kind { ... }`.
    Block {
        /// The block kind, e.g. `world`.
        kind: Ident,
        /// The optional label, e.g. the aircraft name.
        label: Option<Ident>,
        /// The statements inside.
        body: Vec<Stmt>,
    },
    /// `kind label = value`, e.g. `no_fly tower = circle((0 m, 0 m), 50 m)`.
    Definition {
        /// The kind, e.g. `sector`.
        kind: Ident,
        /// The name being defined.
        label: Ident,
        /// The value.
        value: Value,
    },
    /// `key = value`.
    Assignment {
        /// The key.
        key: Ident,
        /// The value.
        value: Value,
    },
}

/// A name with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The text.
    pub name: String,
    /// Where it is.
    pub span: Span,
}

/// A dotted path such as `fleet.size`.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// The segments.
    pub segments: Vec<String>,
    /// Where it is.
    pub span: Span,
}

impl Path {
    /// The path joined with dots.
    pub fn dotted(&self) -> String {
        self.segments.join(".")
    }
}

/// A string literal.
#[derive(Clone, Debug, PartialEq)]
pub struct Str {
    /// The unescaped contents.
    pub value: String,
    /// The literal as written, quotes included (the formatter prints it back).
    pub raw: String,
    /// Where it is.
    pub span: Span,
}

/// One sweep axis: `fleet.size = [5, 10, 20]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// What varies.
    pub path: Path,
    /// A list or an integer range.
    pub values: Value,
    /// The whole axis.
    pub span: Span,
}

/// The condition of a `require`.
#[derive(Clone, Debug, PartialEq)]
pub enum Condition {
    /// `lhs op rhs`.
    Compare {
        /// Left side.
        lhs: Operand,
        /// The comparison.
        op: CmpOp,
        /// Right side.
        rhs: Operand,
    },
    /// A named built-in check such as `warehouse_in_bounds`.
    Check(Path),
}

/// One side of a comparison.
#[derive(Clone, Debug, PartialEq)]
pub enum Operand {
    /// A literal (number, quantity or string).
    Value(Value),
    /// A scenario field or a parameter.
    Path(Path),
}

/// A comparison operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CmpOp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl CmpOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            CmpOp::Lt => "<",
            CmpOp::Le => "<=",
            CmpOp::Gt => ">",
            CmpOp::Ge => ">=",
            CmpOp::Eq => "==",
            CmpOp::Ne => "!=",
        }
    }
}

/// A numeric literal: the text as written and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Num {
    /// As written (`1_000`, `73.762`, `1e3`).
    pub text: String,
    /// Its value (the text with `_` removed, as `f64`).
    pub value: f64,
}

impl Num {
    /// Whether the literal is written as a whole number (no `.` and no exponent).
    pub fn is_integer_literal(&self) -> bool {
        !self.text.contains(['.', 'e', 'E'])
    }
}

/// A value with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    /// The value.
    pub kind: ValueKind,
    /// Where it is.
    pub span: Span,
}

/// The value forms.
#[derive(Clone, Debug, PartialEq)]
pub enum ValueKind {
    /// A bare number such as `10`.
    Number(Num),
    /// A number with a unit such as `150 kWh`.
    Quantity {
        /// The number.
        number: Num,
        /// The unit as written (`kWh`, `m/s`, `%`, `/min`).
        unit: String,
        /// Where the unit is.
        unit_span: Span,
    },
    /// A string literal.
    Str(Str),
    /// A name: a symbol such as `greedy`, `true`, or a parameter reference.
    Ident(String),
    /// `(a, b, ...)` with at least two elements.
    Tuple(Vec<Value>),
    /// `[a, b, ...]`.
    List(Vec<Value>),
    /// `lo..hi`, both ends included.
    Range(Box<Value>, Box<Value>),
    /// `name(arg, key = arg)`.
    Call {
        /// The function name.
        name: Ident,
        /// The arguments in order.
        args: Vec<Arg>,
    },
    /// `300 steps of 10 s`.
    StepsOf {
        /// How many steps.
        steps: Num,
        /// The word between the count and `of`: `steps` when well formed (anything else is
        /// kept so that the formatter can print it back, and rejected by the lowering).
        unit: String,
        /// The length of one step.
        step: Box<Value>,
    },
    /// `50 min in steps of 10 s`.
    DurationInSteps {
        /// The episode length.
        duration: Box<Value>,
        /// The length of one step.
        step: Box<Value>,
    },
}

/// A call argument, positional or named.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The name of a named argument.
    pub name: Option<Ident>,
    /// The value.
    pub value: Value,
}

impl Value {
    /// A short description of the value's form, for messages ("a number", "a list", ...).
    pub fn describe(&self) -> String {
        match &self.kind {
            ValueKind::Number(n) => format!("the bare number `{}`", n.text),
            ValueKind::Quantity { number, unit, .. } => {
                format!("the quantity `{} {unit}`", number.text)
            }
            ValueKind::Str(s) => format!("the string {}", s.raw),
            ValueKind::Ident(name) => format!("the name `{name}`"),
            ValueKind::Tuple(_) => "a tuple".into(),
            ValueKind::List(_) => "a list".into(),
            ValueKind::Range(..) => "a range".into(),
            ValueKind::Call { name, .. } => format!("a call of `{}`", name.name),
            ValueKind::StepsOf { .. } | ValueKind::DurationInSteps { .. } => "a horizon".into(),
        }
    }
}

/// Spans are positions, not meaning: this resets every span so that two trees that say the
/// same thing compare equal (used by the `parse(fmt(x)) == parse(x)` tests).
pub fn strip_spans(file: &File) -> File {
    let mut f = file.clone();
    for s in &mut f.stmts {
        strip_stmt(s);
    }
    f
}

fn strip_stmt(s: &mut Stmt) {
    s.span = Span::default();
    match &mut s.kind {
        StmtKind::Import { path } => path.span = Span::default(),
        StmtKind::Param { name, value } => {
            name.span = Span::default();
            strip_value(value);
        }
        StmtKind::Require { condition, message } => {
            match condition {
                Condition::Compare { lhs, rhs, .. } => {
                    strip_operand(lhs);
                    strip_operand(rhs);
                }
                Condition::Check(p) => p.span = Span::default(),
            }
            if let Some(m) = message {
                m.span = Span::default();
            }
        }
        StmtKind::Sweep { axes } => {
            for a in axes {
                a.span = Span::default();
                a.path.span = Span::default();
                strip_value(&mut a.values);
            }
        }
        StmtKind::Block { kind, label, body } => {
            kind.span = Span::default();
            if let Some(l) = label {
                l.span = Span::default();
            }
            for s in body {
                strip_stmt(s);
            }
        }
        StmtKind::Definition { kind, label, value } => {
            kind.span = Span::default();
            label.span = Span::default();
            strip_value(value);
        }
        StmtKind::Assignment { key, value } => {
            key.span = Span::default();
            strip_value(value);
        }
    }
}

fn strip_operand(o: &mut Operand) {
    match o {
        Operand::Value(v) => strip_value(v),
        Operand::Path(p) => p.span = Span::default(),
    }
}

fn strip_value(v: &mut Value) {
    v.span = Span::default();
    match &mut v.kind {
        ValueKind::Number(_) | ValueKind::Ident(_) => {}
        ValueKind::Quantity { unit_span, .. } => *unit_span = Span::default(),
        ValueKind::Str(s) => s.span = Span::default(),
        ValueKind::Tuple(items) | ValueKind::List(items) => items.iter_mut().for_each(strip_value),
        ValueKind::Range(a, b) => {
            strip_value(a);
            strip_value(b);
        }
        ValueKind::Call { name, args } => {
            name.span = Span::default();
            for a in args {
                if let Some(n) = &mut a.name {
                    n.span = Span::default();
                }
                strip_value(&mut a.value);
            }
        }
        ValueKind::StepsOf { step, .. } => strip_value(step),
        ValueKind::DurationInSteps { duration, step } => {
            strip_value(duration);
            strip_value(step);
        }
    }
}
