//! `require LHS OP RHS`: the fields a requirement can read, and the comparison of two sides
//! with their dimensions.

use super::Checker;
use super::text::trim;
use crate::ast::{CmpOp, Operand, Path, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::source::Span;
use crate::suggest;
use crate::units::{self, Dim};
use safegpt_engine::scenario::Scenario;

impl Checker<'_> {
    /// Evaluates one comparison and reports it if it does not hold (or cannot be evaluated);
    /// `msg` replaces the help line of a failure.
    pub(super) fn compare(
        &mut self,
        span: Span,
        lhs: &Operand,
        op: CmpOp,
        rhs: &Operand,
        msg: Option<String>,
    ) {
        let (Some(a), Some(b)) = (self.operand(lhs), self.operand(rhs)) else {
            return;
        };
        let holds = match (&a.1, &b.1) {
            (Q::Num(x, da), Q::Num(y, db)) => {
                if da != db {
                    let name = |d: &Option<Dim>| {
                        d.map(|d| units::dim_name(d).to_string())
                            .unwrap_or_else(|| "plain number".into())
                    };
                    self.diags.push(
                        Diag::error(
                            "scn::require::dimension",
                            span,
                            format!("cannot compare a {} with a {}", name(da), name(db)),
                        )
                        .label("mismatched sides")
                        .help(match da {
                            Some(d) => format!(
                                "write the right side as {}, e.g. `{}`",
                                crate::lower::values::an(units::dim_name(*d)),
                                crate::lower::values::example(*d)
                            ),
                            None => "write the right side as a plain number".into(),
                        }),
                    );
                    return;
                }
                let tol = 1e-9 * x.abs().max(y.abs()).max(1.0);
                match op {
                    CmpOp::Lt => x < y,
                    CmpOp::Le => *x <= y + tol,
                    CmpOp::Gt => x > y,
                    CmpOp::Ge => *x >= y - tol,
                    CmpOp::Eq => (x - y).abs() <= tol,
                    CmpOp::Ne => (x - y).abs() > tol,
                }
            }
            (Q::Text(x), Q::Text(y)) if matches!(op, CmpOp::Eq | CmpOp::Ne) => {
                (x == y) == (op == CmpOp::Eq)
            }
            _ => {
                self.diags.push(
                    Diag::error("scn::require::type", span, "these two sides cannot be compared")
                        .label("mismatched sides")
                        .help("compare numbers with numbers (`<`, `>=`, ...) and names with names (`==`, `!=`)"),
                );
                return;
            }
        };
        if !holds {
            let shown = |o: &(String, Q)| match &o.1 {
                Q::Num(x, d) => format!("{} = {}", o.0, fmt_q(*x, *d)),
                Q::Text(t) => format!("{} = {t}", o.0),
            };
            let facts: Vec<String> = [&a, &b]
                .into_iter()
                .filter(|o| !o.0.is_empty())
                .map(shown)
                .collect();
            self.diags.push(
                Diag::error(
                    "scn::require::failed",
                    span,
                    format!(
                        "requirement failed{}",
                        if facts.is_empty() {
                            String::new()
                        } else {
                            format!(" ({})", facts.join(", "))
                        }
                    ),
                )
                .label("does not hold")
                .help(msg.unwrap_or_else(|| {
                    "change the scenario so that the requirement holds, or relax it".into()
                })),
            );
        }
    }

    /// Evaluates an operand: `(name shown in messages, value)`.
    fn operand(&mut self, o: &Operand) -> Option<(String, Q)> {
        match o {
            Operand::Value(v) => literal(v, &mut self.diags).map(|q| (String::new(), q)),
            Operand::Path(p) => {
                let q = self.field(p);
                if q.is_none() {
                    let known = field_names(self.scenario);
                    let refs: Vec<&str> = known.iter().map(String::as_str).collect();
                    let name = p.dotted();
                    self.diags.push(
                        Diag::error(
                            "scn::require::field",
                            p.span,
                            format!("unknown field `{name}`"),
                        )
                        .label("not a field a requirement can read")
                        .help(suggest::did_you_mean(&name, &refs, "fields")),
                    );
                }
                q.map(|q| (p.dotted(), q))
            }
        }
    }

    fn field(&self, p: &Path) -> Option<Q> {
        let s = self.scenario;
        let seg: Vec<&str> = p.segments.iter().map(String::as_str).collect();
        let n = |x: f64| Some(Q::Num(x, None));
        let q = |x: f64, d: Dim| Some(Q::Num(x, Some(d)));
        match seg.as_slice() {
            ["seed"] => n(s.seed as f64),
            ["fleet", "size"] => n(s.fleet_size() as f64),
            ["fleet", "groups"] => n(s.fleet.len() as f64),
            ["chargers", "count"] => n(s.chargers.count as f64),
            ["chargers", "power"] => q(s.chargers.power_w, units::POWER),
            ["horizon", "duration"] => q(s.horizon.duration_s, units::TIME),
            ["horizon", "step"] => q(s.horizon.step_s, units::TIME),
            ["horizon", "steps"] => n((s.horizon.duration_s / s.horizon.step_s).round()),
            ["customers", "explicit"] => n(s.customers.explicit.len() as f64),
            ["customers", "count"] => n(s.customers.expected_count()),
            ["world", "width"] => q(s.world.bounds.width_m(), units::LENGTH),
            ["world", "height"] => q(s.world.bounds.height_m(), units::LENGTH),
            ["world", "sectors"] => n(s.world.sectors.len() as f64),
            ["world", "no_fly"] => n(s.world.no_fly_zones.len() as f64),
            ["policy", "name"] => Some(Q::Text(s.policy.name.clone())),
            ["aircraft", name, rest @ ..] => {
                let a = s.aircraft.iter().find(|a| a.name == *name)?;
                let usable = a.battery.capacity_j * (1.0 - a.battery.reserve_fraction);
                match rest {
                    ["cruise_speed"] => q(a.cruise_speed_m_s, units::SPEED),
                    ["capacity"] => n(a.capacity_packages as f64),
                    ["battery", "capacity"] => q(a.battery.capacity_j, units::ENERGY),
                    ["battery", "charge_cap"] => q(a.battery.charge_cap_per_visit_j, units::ENERGY),
                    ["battery", "reserve"] => q(a.battery.reserve_fraction, units::FRACTION),
                    ["battery", "initial"] => q(a.battery.initial_fraction, units::FRACTION),
                    ["phases", "takeoff"] => q(a.phases.takeoff_s, units::TIME),
                    ["phases", "landing"] => q(a.phases.landing_s, units::TIME),
                    ["phases", "drop"] => q(a.phases.drop_s, units::TIME),
                    ["hover_power"] => q(a.rotor.hover_power_w(), units::POWER),
                    ["cruise_power"] => q(a.rotor.power_w(a.cruise_speed_m_s), units::POWER),
                    ["range"] => q(
                        usable / a.rotor.energy_per_metre_j(a.cruise_speed_m_s),
                        units::LENGTH,
                    ),
                    ["endurance"] => q(usable / a.rotor.hover_power_w(), units::TIME),
                    _ => None,
                }
            }
            _ => None,
        }
    }
}

/// A value a requirement compares.
enum Q {
    /// A number in SI with its dimension (`None`: a count or plain number).
    Num(f64, Option<Dim>),
    /// A name or string.
    Text(String),
}

/// A literal side as a value, or `None` (reported) for an unknown unit or a value kind a
/// comparison cannot use.
fn literal(v: &Value, diags: &mut Vec<Diag>) -> Option<Q> {
    match &v.kind {
        ValueKind::Number(n) => Some(Q::Num(n.value, None)),
        ValueKind::Quantity {
            number,
            unit,
            unit_span,
        } => match units::lookup(unit) {
            Some(u) => Some(Q::Num(number.value * u.to_si, Some(u.dim))),
            None => {
                diags.push(
                    Diag::error(
                        "scn::unit::unknown",
                        *unit_span,
                        format!("unknown unit `{unit}`"),
                    )
                    .label("not a unit the language knows")
                    .help(match units::suggest(unit) {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => "see docs/scn.md for the unit table".into(),
                    }),
                );
                None
            }
        },
        ValueKind::Str(s) => Some(Q::Text(s.value.clone())),
        ValueKind::Ident(s) => Some(Q::Text(s.clone())),
        _ => None,
    }
}

/// The fields `require` can read, for suggestions.
fn field_names(s: &Scenario) -> Vec<String> {
    let mut v: Vec<String> = [
        "seed",
        "fleet.size",
        "fleet.groups",
        "chargers.count",
        "chargers.power",
        "horizon.duration",
        "horizon.step",
        "horizon.steps",
        "customers.explicit",
        "customers.count",
        "world.width",
        "world.height",
        "world.sectors",
        "world.no_fly",
        "policy.name",
    ]
    .iter()
    .map(|x| x.to_string())
    .collect();
    for a in &s.aircraft {
        for f in [
            "cruise_speed",
            "capacity",
            "battery.capacity",
            "battery.reserve",
            "range",
            "endurance",
        ] {
            v.push(format!("aircraft.{}.{f}", a.name));
        }
    }
    v
}

/// A compared value as a failure message shows it: plain, as a percentage, or with its unit.
fn fmt_q(x: f64, d: Option<Dim>) -> String {
    match d {
        None => trim(x),
        Some(units::FRACTION) => format!("{} %", trim(x * 100.0)),
        Some(d) => format!("{} {}", trim(x), units::canonical_symbol(d)),
    }
}
