//! `require` statements and the static checks that always run, evaluated on the lowered
//! scenario before any episode; plus the mapping of the engine's own validation errors.
//!
//! A `require` either names a built-in check or compares two sides. The built-in checks are
//! the variants of [`Check`], whose [`Check::ALL`] is the one list of their names and whose
//! [`Check::always`] says which run unasked; each check is one function in `checks`. The
//! comparisons and the fields they read are `compare`'s; the engine's errors are `engine`'s.

mod check;
mod checks;
mod compare;
mod engine;
mod text;

use crate::ast::{Condition, Stmt, StmtKind};
use crate::diagnostics::Diag;
use crate::source::Span;
use crate::suggest;
pub use check::CHECKS;
use check::Check;
use safegpt_engine::scenario::Scenario;
use std::collections::BTreeMap;
pub(crate) use text::trim;

/// The `require` that asked for a check: its span and its message, if it wrote one. `None`
/// when the check runs unasked.
type Request = Option<(Span, Option<String>)>;

/// Runs the checks on one lowered scenario and collects their diagnostics.
pub(crate) struct Checker<'a> {
    pub scenario: &'a Scenario,
    pub spans: &'a BTreeMap<String, Span>,
    pub customer_spans: &'a [Span],
    pub anchor: Span,
    pub diags: Vec<Diag>,
}

impl Checker<'_> {
    /// Where a diagnostic about `field` (a dotted path such as `world.warehouse`) points.
    fn span(&self, field: &str) -> Span {
        if let Some(rest) = field.strip_prefix("customers.explicit[") {
            let index = rest.split(']').next().and_then(|i| i.parse::<usize>().ok());
            if let Some(s) = index.and_then(|i| self.customer_spans.get(i)) {
                return *s;
            }
        }
        if let Some(s) = self.spans.get(field) {
            return *s;
        }
        // The longest recorded path that is a prefix of `field`, e.g. `aircraft[0]`.
        self.spans
            .iter()
            .filter(|(k, _)| field.starts_with(k.as_str()))
            .max_by_key(|(k, _)| k.len())
            .map(|(_, s)| *s)
            .unwrap_or(self.anchor)
    }

    /// Runs the always-on checks and every `require` in `tree`.
    pub(crate) fn run(&mut self, tree: &[Stmt]) {
        for c in Check::ALL.into_iter().filter(|c| c.always()) {
            self.check(c, None);
        }
        for s in tree {
            if let StmtKind::Require { condition, message } = &s.kind {
                let msg = message.as_ref().map(|m| m.value.clone());
                match condition {
                    Condition::Check(p) => {
                        let name = p.dotted();
                        match Check::from_name(&name) {
                            Some(c) => {
                                if !c.always() {
                                    self.check(c, Some((s.span, msg)));
                                }
                            }
                            None => {
                                self.diags.push(
                                    Diag::error(
                                        "scn::require::unknown",
                                        p.span,
                                        format!("unknown check `{name}`"),
                                    )
                                    .label("not a built-in check")
                                    .help(format!(
                                        "{}; or compare a field, e.g. `require fleet.size >= 5`",
                                        suggest::did_you_mean(&name, CHECKS, "checks")
                                    )),
                                );
                            }
                        }
                    }
                    Condition::Compare { lhs, op, rhs } => self.compare(s.span, lhs, *op, rhs, msg),
                }
            }
        }
    }

    /// Reports a failed check: at the asking `require` with its message when there is one,
    /// otherwise at `span` with `help`.
    fn fail(
        &mut self,
        code: &'static str,
        span: Span,
        message: String,
        label: &str,
        help: String,
        user: &Request,
    ) {
        let (span, help) = match user {
            Some((s, Some(m))) => (*s, m.clone()),
            Some((s, None)) => (*s, help),
            None => (span, help),
        };
        self.diags
            .push(Diag::error(code, span, message).label(label).help(help));
    }
}
