//! Reading typed values (quantities in SI, counts, names, points) out of syntax values, with a
//! diagnostic for every mismatch.

use crate::ast::{Arg, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::suggest;
use crate::units::{self, Dim};
use safegpt_engine::geometry::{Point, point};

/// Collects diagnostics while lowering.
pub(crate) struct Cx {
    pub diags: Vec<Diag>,
    /// Policy parameters written with a unit other than `%`, by dotted path inside the
    /// policy block: the unit and what it measures. Their values reach the policy as plain SI
    /// numbers, so a range problem found there is explained with the unit as written.
    pub param_units: std::collections::BTreeMap<String, (String, &'static str)>,
    /// The policy names a `policy { name = ... }` may take, from the caller's
    /// [`safegpt_engine::scenario::PolicyCatalog`]; `None` takes any name.
    pub policy_names: Option<&'static [&'static str]>,
    /// The policy block as lowered, with the spans of its keys, kept when another block
    /// failed: its parameters are checked anyway, since they depend on nothing else.
    pub policy_alone: Option<(
        safegpt_engine::scenario::PolicySpec,
        std::collections::BTreeMap<String, crate::source::Span>,
    )>,
}

/// A paste-able example for each dimension.
pub(crate) fn example(d: Dim) -> &'static str {
    match d {
        units::LENGTH => "500 m",
        units::AREA => "6.61 m^2",
        units::SPEED => "15 m/s",
        units::TIME => "30 s",
        units::RATE => "2 /min",
        units::POWER => "360 kW",
        units::ENERGY => "150 kWh",
        units::MASS => "2 kg",
        units::FORCE => "17799 N",
        units::DENSITY => "1.225 kg/m^3",
        units::ANGULAR_VELOCITY => "78 rad/s",
        units::FRACTION => "20 %",
        _ => "1 m",
    }
}

/// The usual unit of a dimension (the one its [`example`] uses: `kWh` for energy, not `J`).
pub(crate) fn usual_unit(d: Dim) -> &'static str {
    example(d).split_once(' ').map_or("", |(_, u)| u)
}

impl Cx {
    pub(crate) fn new(policy_names: Option<&'static [&'static str]>) -> Cx {
        Cx {
            diags: Vec::new(),
            param_units: Default::default(),
            policy_names,
            policy_alone: None,
        }
    }

    pub(crate) fn push(&mut self, d: Diag) {
        self.diags.push(d);
    }

    /// A quantity of dimension `dim`, in SI. `what` names the field for messages.
    pub(crate) fn quantity(&mut self, v: &Value, dim: Dim, what: &str) -> Option<f64> {
        let dname = units::dim_name(dim);
        match &v.kind {
            ValueKind::Quantity {
                number,
                unit,
                unit_span,
            } => {
                let Some(u) = units::lookup(unit) else {
                    let help = match units::suggest(unit) {
                        Some(s) => format!(
                            "did you mean `{s}`? {dname} units: {}",
                            units::symbols_for(dim)
                        ),
                        None => format!("{dname} units: {}", units::symbols_for(dim)),
                    };
                    self.push(
                        Diag::error(
                            "scn::unit::unknown",
                            *unit_span,
                            format!("unknown unit `{unit}`"),
                        )
                        .label("not a unit the language knows")
                        .help(help),
                    );
                    return None;
                };
                if u.dim != dim {
                    self.push(
                        Diag::error(
                            "scn::unit::dimension",
                            *unit_span,
                            format!(
                                "`{what}` is {}, but `{unit}` measures {}",
                                an(dname),
                                an(units::dim_name(u.dim))
                            ),
                        )
                        .label(format!("this is {}", an(units::dim_name(u.dim))))
                        .help(format!(
                            "use {} unit ({}), e.g. `{}`",
                            an(dname),
                            units::symbols_for(dim),
                            example(dim)
                        )),
                    );
                    return None;
                }
                let si = number.value * u.to_si;
                if !si.is_finite() {
                    self.push(
                        Diag::error(
                            "scn::range::not_finite",
                            v.span,
                            format!("`{what}` is not a finite number"),
                        )
                        .label("too large")
                        .help("write a finite value"),
                    );
                    return None;
                }
                Some(si)
            }
            ValueKind::Number(n) => {
                let text = if dim == units::FRACTION {
                    crate::require::trim(n.value * 100.0)
                } else {
                    n.text.clone()
                };
                let hint = if dim == units::FRACTION {
                    " (a percentage)"
                } else {
                    ""
                };
                self.push(
                    Diag::error(
                        "scn::unit::missing",
                        v.span,
                        format!("`{what}` is {} and needs a unit", an(dname)),
                    )
                    .label("bare number")
                    .help(format!(
                        "add a unit, e.g. `{text} {}`{hint} ({dname} units: {})",
                        usual_unit(dim),
                        units::symbols_for(dim)
                    )),
                );
                None
            }
            _ => {
                self.mismatch(
                    v,
                    what,
                    &format!("{} such as `{}`", an(dname), example(dim)),
                );
                None
            }
        }
    }

    /// A quantity that must be `> 0`.
    pub(crate) fn positive(&mut self, v: &Value, dim: Dim, what: &str) -> Option<f64> {
        let x = self.quantity(v, dim, what)?;
        if x > 0.0 {
            Some(x)
        } else {
            self.out_of_range(v, what, "must be greater than zero");
            None
        }
    }

    /// A quantity that must be `>= 0`.
    pub(crate) fn non_negative(&mut self, v: &Value, dim: Dim, what: &str) -> Option<f64> {
        let x = self.quantity(v, dim, what)?;
        if x >= 0.0 {
            Some(x)
        } else {
            self.out_of_range(v, what, "must not be negative");
            None
        }
    }

    /// A fraction written in percent, returned as a fraction (20 % -> 0.2), checked against
    /// `[lo, hi]` or `[lo, hi)`.
    pub(crate) fn percent(
        &mut self,
        v: &Value,
        what: &str,
        lo: f64,
        hi: f64,
        hi_open: bool,
    ) -> Option<f64> {
        let x = self.quantity(v, units::FRACTION, what)?;
        let ok = x >= lo && if hi_open { x < hi } else { x <= hi };
        if ok {
            Some(x)
        } else {
            let close = if hi_open { ")" } else { "]" };
            self.out_of_range(
                v,
                what,
                &format!("must be in [{} %, {} %{close}", lo * 100.0, hi * 100.0),
            );
            None
        }
    }

    /// A whole number `>= min` written without a unit.
    pub(crate) fn count(&mut self, v: &Value, what: &str, min: u64) -> Option<u64> {
        match &v.kind {
            ValueKind::Number(n) => {
                if n.is_integer_literal() && n.value < min as f64 {
                    self.out_of_range(v, what, &format!("must be ≥ {min}"));
                    return None;
                }
                if !n.is_integer_literal() || n.value > 9.0e15 {
                    self.push(
                        Diag::error(
                            "scn::type::integer",
                            v.span,
                            format!("`{what}` is a count: a whole number"),
                        )
                        .label("not a whole number")
                        .help(format!("write a whole number such as `{}`", min.max(1))),
                    );
                    return None;
                }
                let x = n.value as u64;
                if x < min {
                    self.out_of_range(v, what, &format!("must be ≥ {min}"));
                    return None;
                }
                Some(x)
            }
            ValueKind::Quantity {
                unit,
                unit_span,
                number,
            } => {
                self.push(
                    Diag::error(
                        "scn::unit::unexpected",
                        *unit_span,
                        format!("`{what}` is a count and takes no unit"),
                    )
                    .label(format!("`{unit}` is not needed"))
                    .help(format!("write `{}`", number.text)),
                );
                None
            }
            _ => {
                self.mismatch(v, what, "a whole number");
                None
            }
        }
    }

    /// A dimensionless number written without a unit.
    pub(crate) fn real(&mut self, v: &Value, what: &str) -> Option<f64> {
        match &v.kind {
            ValueKind::Number(n) if n.value.is_finite() => Some(n.value),
            ValueKind::Quantity {
                unit,
                unit_span,
                number,
            } => {
                self.push(
                    Diag::error(
                        "scn::unit::unexpected",
                        *unit_span,
                        format!("`{what}` is dimensionless and takes no unit"),
                    )
                    .label(format!("`{unit}` is not needed"))
                    .help(format!("write `{}`", number.text)),
                );
                None
            }
            _ => {
                self.mismatch(v, what, "a plain number");
                None
            }
        }
    }

    /// A string literal.
    pub(crate) fn string(&mut self, v: &Value, what: &str) -> Option<String> {
        match &v.kind {
            ValueKind::Str(s) => Some(s.value.clone()),
            _ => {
                self.mismatch(v, what, "a string in double quotes");
                None
            }
        }
    }

    /// `true` or `false`.
    pub(crate) fn boolean(&mut self, v: &Value, what: &str) -> Option<bool> {
        match &v.kind {
            ValueKind::Ident(s) if s == "true" => Some(true),
            ValueKind::Ident(s) if s == "false" => Some(false),
            _ => {
                self.mismatch(v, what, "`true` or `false`");
                None
            }
        }
    }

    /// A bare name (an identifier, not a string).
    pub(crate) fn ident(&mut self, v: &Value, what: &str) -> Option<String> {
        match &v.kind {
            ValueKind::Ident(s) => Some(s.clone()),
            _ => {
                self.mismatch(v, what, "a name, e.g. `greedy`");
                None
            }
        }
    }

    /// One of the names in `allowed`.
    pub(crate) fn symbol(
        &mut self,
        v: &Value,
        what: &str,
        allowed: &[&str],
        kind: &str,
    ) -> Option<String> {
        match &v.kind {
            ValueKind::Ident(s) if allowed.contains(&s.as_str()) => Some(s.clone()),
            ValueKind::Ident(s) => {
                self.unknown_name(v, s, allowed, kind);
                None
            }
            _ => {
                self.mismatch(v, what, &format!("one of {}", suggest::list(allowed)));
                None
            }
        }
    }

    /// A name not in `allowed`.
    pub(crate) fn unknown_name(&mut self, v: &Value, name: &str, allowed: &[&str], kind: &str) {
        self.push(
            Diag::error(
                "scn::name::unknown",
                v.span,
                format!("unknown {kind} `{name}`"),
            )
            .label(format!("no {kind} has this name"))
            .help(suggest::did_you_mean(name, allowed, &suggest::plural(kind))),
        );
    }

    /// A point `(x, y)` of two lengths.
    pub(crate) fn point(&mut self, v: &Value, what: &str) -> Option<Point> {
        match &v.kind {
            ValueKind::Tuple(items) if items.len() == 2 => {
                let x = self.quantity(&items[0], units::LENGTH, &format!("{what}.x"));
                let y = self.quantity(&items[1], units::LENGTH, &format!("{what}.y"));
                Some(point(x?, y?))
            }
            _ => {
                self.mismatch(v, what, "a point `(x, y)` such as `(100 m, -50 m)`");
                None
            }
        }
    }

    /// A list, or `None` with a diagnostic.
    pub(crate) fn list<'v>(&mut self, v: &'v Value, what: &str) -> Option<&'v [Value]> {
        match &v.kind {
            ValueKind::List(items) => Some(items),
            _ => {
                self.mismatch(v, what, "a list `[...]`");
                None
            }
        }
    }

    /// The value has the wrong form.
    pub(crate) fn mismatch(&mut self, v: &Value, what: &str, expected: &str) {
        self.push(
            Diag::error(
                "scn::type::mismatch",
                v.span,
                format!("`{what}` expects {expected}, found {}", v.describe()),
            )
            .label("wrong kind of value")
            .help(format!("write {expected}")),
        );
    }

    /// The value is outside its valid range.
    pub(crate) fn out_of_range(&mut self, v: &Value, what: &str, rule: &str) {
        self.push(
            Diag::error("scn::range::invalid", v.span, format!("`{what}` {rule}"))
                .label("out of range")
                .help(format!("change `{what}`: it {rule}")),
        );
    }
}

/// "a"/"an" + noun.
pub(crate) fn an(noun: &str) -> String {
    match noun.chars().next() {
        Some('a' | 'e' | 'i' | 'o' | 'u') => format!("an {noun}"),
        _ => format!("a {noun}"),
    }
}

/// Splits call arguments into positional values and named ones, reporting unknown names and
/// repeated ones. Returns `(positional, named)`.
pub(crate) fn split_args<'a>(
    cx: &mut Cx,
    func: &str,
    args: &'a [Arg],
    names: &[&str],
) -> (Vec<&'a Value>, Vec<(&'a str, &'a Value)>) {
    let mut pos = Vec::new();
    let mut named: Vec<(&str, &Value)> = Vec::new();
    for a in args {
        match &a.name {
            None => pos.push(&a.value),
            Some(n) => {
                if !names.contains(&n.name.as_str()) {
                    cx.push(
                        Diag::error(
                            "scn::name::argument",
                            n.span,
                            format!("`{func}` has no argument `{}`", n.name),
                        )
                        .label("unknown argument")
                        .help(suggest::did_you_mean(
                            &n.name,
                            names,
                            "arguments",
                        )),
                    );
                } else if named.iter().any(|(k, _)| *k == n.name) {
                    cx.push(
                        Diag::error(
                            "scn::duplicate",
                            n.span,
                            format!("argument `{}` is given twice", n.name),
                        )
                        .label("repeated")
                        .help("give each argument once"),
                    );
                } else {
                    named.push((n.name.as_str(), &a.value));
                }
            }
        }
    }
    (pos, named)
}
