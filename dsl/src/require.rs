//! `require` statements and the static checks that always run, evaluated on the lowered
//! scenario before any episode; plus the mapping of the engine's own validation errors.
//!
//! Always checked: `warehouse_in_bounds`, `warehouse_clear`, `sectors_cover_bounds`,
//! `customers_in_bounds`, `customers_clear`, `customers_reachable`. On request (`require NAME`): those, plus
//! `reachable` (every aircraft in the fleet can fly from the warehouse to the farthest corner
//! of the bounds and back on its usable battery) and `sectors_disjoint`.

use crate::ast::{CmpOp, Condition, Operand, Path, Stmt, StmtKind, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::source::Span;
use crate::suggest;
use crate::units::{self, Dim};
use safegpt_engine::geometry::{Point, distance, point};
use safegpt_engine::scenario::{Arrivals, Scenario, ScenarioError};
use std::collections::BTreeMap;

/// The checks a `require NAME` may name.
pub const CHECKS: &[&str] = &[
    "warehouse_in_bounds",
    "warehouse_clear",
    "sectors_cover_bounds",
    "customers_in_bounds",
    "customers_clear",
    "customers_reachable",
    "reachable",
    "sectors_disjoint",
];

/// Checks that run whether or not a file asks for them.
const ALWAYS: &[&str] = &[
    "warehouse_in_bounds",
    "warehouse_clear",
    "sectors_cover_bounds",
    "customers_in_bounds",
    "customers_clear",
    "customers_reachable",
];

/// Most diagnostics one check reports before summarising.
const MAX_PER_CHECK: usize = 10;

pub(crate) struct Checker<'a> {
    pub scenario: &'a Scenario,
    pub spans: &'a BTreeMap<String, Span>,
    pub customer_spans: &'a [Span],
    pub anchor: Span,
    pub diags: Vec<Diag>,
}

impl Checker<'_> {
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
        for c in ALWAYS {
            self.check(c, None);
        }
        for s in tree {
            if let StmtKind::Require { condition, message } = &s.kind {
                let msg = message.as_ref().map(|m| m.value.clone());
                match condition {
                    Condition::Check(p) => {
                        let name = p.dotted();
                        if CHECKS.contains(&name.as_str()) {
                            if !ALWAYS.contains(&name.as_str()) {
                                self.check(&name, Some((s.span, msg)));
                            }
                        } else {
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
                    Condition::Compare { lhs, op, rhs } => self.compare(s.span, lhs, *op, rhs, msg),
                }
            }
        }
    }

    fn fail(
        &mut self,
        code: &'static str,
        span: Span,
        message: String,
        label: &str,
        help: String,
        user: &Option<(Span, Option<String>)>,
    ) {
        let (span, help) = match user {
            Some((s, Some(m))) => (*s, m.clone()),
            Some((s, None)) => (*s, help),
            None => (span, help),
        };
        self.diags
            .push(Diag::error(code, span, message).label(label).help(help));
    }

    fn check(&mut self, name: &str, user: Option<(Span, Option<String>)>) {
        let s = self.scenario;
        let w = &s.world;
        let user = &user;
        match name {
            "warehouse_in_bounds" if !w.bounds.contains(&w.warehouse) => {
                let sp = self.span("world.warehouse");
                self.fail(
                    "scn::geometry::warehouse_outside",
                    sp,
                    format!(
                        "the warehouse at {} lies outside the bounds {}",
                        pt(&w.warehouse),
                        rect(&w.bounds.min, &w.bounds.max)
                    ),
                    "outside the bounds",
                    "move the warehouse inside the bounds, or widen the bounds".into(),
                    user,
                );
            }
            "warehouse_clear" => {
                for (i, z) in w.no_fly_zones.iter().enumerate() {
                    if z.zone.contains(&w.warehouse) {
                        let sp = self.span("world.warehouse");
                        let zs = self.span(&format!("world.no_fly_zones[{i}]"));
                        let mut d = Diag::error(
                            "scn::geometry::warehouse_in_no_fly",
                            sp,
                            format!("the warehouse lies inside no-fly zone `{}`", z.name),
                        )
                        .label("inside a no-fly zone")
                        .note(zs, "the zone")
                        .help("move the warehouse or the zone; drones could never take off");
                        if let Some((rs, m)) = user {
                            d.span = Some(*rs);
                            if let Some(m) = m {
                                d.help = Some(m.clone());
                            }
                        }
                        self.diags.push(d);
                    }
                }
            }
            "sectors_cover_bounds" | "sectors_disjoint" => {
                let n = 37;
                let b = &w.bounds;
                let mut reported = false;
                for i in 0..n {
                    for j in 0..n {
                        if reported {
                            break;
                        }
                        let p = point(
                            b.min.x + (i as f64 + 0.5) / n as f64 * b.width_m(),
                            b.min.y + (j as f64 + 0.5) / n as f64 * b.height_m(),
                        );
                        let inside: Vec<&str> = w
                            .sectors
                            .iter()
                            .filter(|s| s.shape.contains(&w.warehouse, &p))
                            .map(|s| s.name.as_str())
                            .collect();
                        if name == "sectors_cover_bounds" && inside.is_empty() {
                            let sp = self.span("world.sectors[0]");
                            self.fail(
                                "scn::geometry::sectors_gap",
                                sp,
                                format!("the sectors do not cover the world: {} is in no sector", pt(&p)),
                                "sectors leave a gap",
                                "extend the sector polygons so that every point of the bounds is in one".into(),
                                user,
                            );
                            reported = true;
                        }
                        if name == "sectors_disjoint" && inside.len() > 1 {
                            let sp = self.span("world.sectors[0]");
                            self.fail(
                                "scn::geometry::sectors_overlap",
                                sp,
                                format!(
                                    "sectors `{}` and `{}` overlap at {}",
                                    inside[0],
                                    inside[1],
                                    pt(&p)
                                ),
                                "overlapping sectors",
                                "make the sector polygons disjoint".into(),
                                user,
                            );
                            reported = true;
                        }
                    }
                }
            }
            "customers_in_bounds" | "customers_clear" => {
                let mut count = 0;
                for (i, c) in s.customers.explicit.iter().enumerate() {
                    let problem = if name == "customers_in_bounds" {
                        (!w.bounds.contains(&c.position)).then(|| {
                            format!("customer at {} lies outside the bounds", pt(&c.position))
                        })
                    } else {
                        w.no_fly_zones
                            .iter()
                            .find(|z| z.zone.contains(&c.position))
                            .map(|z| {
                                format!(
                                    "customer at {} lies inside no-fly zone `{}`",
                                    pt(&c.position),
                                    z.name
                                )
                            })
                    };
                    if let Some(msg) = problem {
                        count += 1;
                        if count <= MAX_PER_CHECK {
                            let sp = self.span(&format!("customers.explicit[{i}]"));
                            let code = if name == "customers_in_bounds" {
                                "scn::geometry::customer_outside"
                            } else {
                                "scn::geometry::customer_in_no_fly"
                            };
                            self.fail(
                                code,
                                sp,
                                msg,
                                "cannot be served",
                                "move the customer, or change the bounds or zones".into(),
                                user,
                            );
                        }
                    }
                }
                if count > MAX_PER_CHECK {
                    let sp = self.span("customers.explicit[0]");
                    self.diags.push(
                        Diag::error(
                            "scn::geometry::more",
                            sp,
                            format!("{} more customers fail `{name}`", count - MAX_PER_CHECK),
                        )
                        .label("and others")
                        .help("only the first ten are shown"),
                    );
                }
            }
            "customers_reachable" if !w.no_fly_zones.is_empty() => {
                let zones: Vec<_> = w.no_fly_zones.iter().map(|z| z.zone.clone()).collect();
                let paths = safegpt_engine::routing::ObstaclePaths::new(&zones);
                let mut count = 0;
                for (i, c) in s.customers.explicit.iter().enumerate() {
                    let inside = w.no_fly_zones.iter().any(|z| z.zone.contains(&c.position));
                    if inside || paths.length_m(&w.warehouse, &c.position).is_ok() {
                        continue;
                    }
                    count += 1;
                    if count > MAX_PER_CHECK {
                        continue;
                    }
                    let walls: Vec<String> = w
                        .no_fly_zones
                        .iter()
                        .filter(|z| z.zone.blocks_segment(&w.warehouse, &c.position))
                        .map(|z| format!("`{}`", z.name))
                        .collect();
                    let sp = self.span(&format!("customers.explicit[{i}]"));
                    self.fail(
                        "scn::geometry::customer_walled_in",
                        sp,
                        format!(
                            "customer at {} is walled in: no path around the no-fly zones reaches it from the warehouse (the straight line crosses {})",
                            pt(&c.position),
                            walls.join(", ")
                        ),
                        "no flight path leads here",
                        "open a gap between the zones, or move the customer".into(),
                        user,
                    );
                }
            }
            "reachable" => {
                let far = [
                    w.bounds.min,
                    w.bounds.max,
                    point(w.bounds.min.x, w.bounds.max.y),
                    point(w.bounds.max.x, w.bounds.min.y),
                ]
                .iter()
                .map(|c| distance(&w.warehouse, c))
                .fold(0.0, f64::max);
                for g in &s.fleet {
                    let Some(a) = s.aircraft.get(g.aircraft) else {
                        continue;
                    };
                    let cruise = a.rotor.energy_per_metre_j(a.cruise_speed_m_s) * 2.0 * far;
                    let hover = a.rotor.hover_power_w()
                        * (a.phases.takeoff_s + a.phases.landing_s + a.phases.drop_s);
                    let usable = a.battery.capacity_j * (1.0 - a.battery.reserve_fraction);
                    if cruise + hover > usable {
                        let sp = self.span(&format!("aircraft[{}]", g.aircraft));
                        self.fail(
                            "scn::require::unreachable",
                            sp,
                            format!(
                                "aircraft `{}` cannot reach the farthest corner ({:.0} m away) and return: it needs {:.3} kWh, its usable battery holds {:.3} kWh",
                                a.name,
                                far,
                                (cruise + hover) / 3.6e6,
                                usable / 3.6e6
                            ),
                            "out of range",
                            "enlarge the battery, lower the reserve, or shrink the world".into(),
                            user,
                        );
                    }
                }
            }
            _ => {}
        }
    }

    fn compare(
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
            ["customers", "count"] => n(expected_customers(s)),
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

    /// The field that contributes most to a [`ScenarioError::TooLarge`] quantity, for its
    /// position: the largest fleet group, the horizon, or the largest customer group.
    fn too_large_field(&self, what: &str) -> String {
        let s = self.scenario;
        let largest = |sizes: Vec<f64>| {
            sizes
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, _)| i)
        };
        match what {
            "fleet size" => largest(s.fleet.iter().map(|g| g.count as f64).collect())
                .map_or_else(|| "fleet".into(), |i| format!("fleet[{i}].count")),
            "decision steps in the horizon" => "horizon".into(),
            "customers" => {
                let sizes = s
                    .customers
                    .generated
                    .iter()
                    .map(|g| match (g.count, &g.arrivals) {
                        (Some(n), _) => n as f64,
                        (
                            None,
                            Arrivals::Poisson {
                                rate_per_s,
                                start_s,
                                end_s,
                            },
                        ) => rate_per_s * (end_s - start_s),
                        (None, Arrivals::AtStart) => 0.0,
                    })
                    .collect();
                match largest(sizes) {
                    Some(i) => format!("customers.generated[{i}]"),
                    None => "customers.explicit[0]".into(),
                }
            }
            _ => String::new(),
        }
    }

    /// Maps the engine's own validation errors (a backstop) to diagnostics.
    pub(crate) fn engine_errors(&mut self, errors: Vec<ScenarioError>) {
        for e in errors {
            let (code, field) = match &e {
                ScenarioError::OutOfRange { field, .. } => {
                    ("scn::engine::out_of_range", field.clone())
                }
                ScenarioError::BadReference { field, .. } => {
                    ("scn::engine::reference", field.clone())
                }
                ScenarioError::Geometry(_) => ("scn::engine::geometry", "world".to_string()),
                ScenarioError::TooLarge { what, limit, .. } => {
                    let sp = self.span(&self.too_large_field(what));
                    self.diags.push(
                        Diag::error(
                            "scn::engine::too_large",
                            sp,
                            format!("the engine refuses this scenario: {e}"),
                        )
                        .label("too large")
                        .help(format!(
                            "one episode runs on one machine, so the engine caps {what} at {limit} \
                             (see docs/reliability.md); split the study into smaller scenarios"
                        )),
                    );
                    continue;
                }
            };
            let sp = self.span(&field);
            self.diags.push(
                Diag::error(code, sp, format!("the engine refuses this scenario: {e}"))
                    .label("set here")
                    .help("change the value so that the engine's constraint holds"),
            );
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

/// Explicit customers plus generated counts (Poisson groups without a count: the expected
/// number of arrivals).
fn expected_customers(s: &Scenario) -> f64 {
    let mut n = s.customers.explicit.len() as f64;
    for g in &s.customers.generated {
        n += match (g.count, &g.arrivals) {
            (Some(c), _) => c as f64,
            (
                None,
                Arrivals::Poisson {
                    rate_per_s,
                    start_s,
                    end_s,
                },
            ) => rate_per_s * (end_s - start_s),
            (None, Arrivals::AtStart) => 0.0,
        };
    }
    n
}

fn fmt_q(x: f64, d: Option<Dim>) -> String {
    match d {
        None => trim(x),
        Some(units::FRACTION) => format!("{} %", trim(x * 100.0)),
        Some(d) => format!("{} {}", trim(x), units::canonical_symbol(d)),
    }
}

/// A number with at most three decimals and no trailing zeros.
pub(crate) fn trim(x: f64) -> String {
    let s = format!("{x:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

fn pt(p: &Point) -> String {
    format!("({} m, {} m)", trim(p.x), trim(p.y))
}

fn rect(a: &Point, b: &Point) -> String {
    format!("{}..{}", pt(a), pt(b))
}
