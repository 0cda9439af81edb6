//! Reading typed values (quantities in SI, counts, names, points) out of syntax values, with a
//! diagnostic for every mismatch.

use super::projection::{self, GeoProblem};
use crate::ast::{Arg, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::source::Span;
use crate::suggest;
use crate::units::{self, Dim};
use safegpt_engine::geometry::{Point, point};
use safegpt_engine::scenario::GeoOrigin;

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
    /// The world's `origin = latlon(...)`, once read: `latlon` points are projected around it.
    pub origin: Option<safegpt_engine::scenario::GeoOrigin>,
    /// Whether the world writes an `origin` (valid or not).
    pub origin_written: bool,
    /// The GeoJSON files the scenario's `geojson` definitions name, by the span of their
    /// path string (read with the scenario files, see `imports`).
    pub geo_files: std::collections::BTreeMap<crate::source::Span, crate::imports::GeoSource>,
    /// The path strings of GeoJSON files that could not be read (reported when read).
    pub geo_read_failed: std::collections::BTreeSet<crate::source::Span>,
    /// Charging pads and customers imported from GeoJSON in `world`, with the definition
    /// that imported them; the `chargers` and `customers` blocks take them in.
    pub imported: super::geojson::Carried,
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
            origin: None,
            origin_written: false,
            geo_files: Default::default(),
            geo_read_failed: Default::default(),
            imported: Default::default(),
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

    /// A point `(x, y)` of two lengths, or `latlon(lat, lon)` in degrees, projected around
    /// the world's origin.
    pub(crate) fn point(&mut self, v: &Value, what: &str) -> Option<Point> {
        match &v.kind {
            ValueKind::Tuple(items) if items.len() == 2 => {
                let x = self.quantity(&items[0], units::LENGTH, &format!("{what}.x"));
                let y = self.quantity(&items[1], units::LENGTH, &format!("{what}.y"));
                Some(point(x?, y?))
            }
            ValueKind::Call { name, .. } if name.name == "latlon" => self.latlon(v, what),
            _ => {
                self.mismatch(
                    v,
                    what,
                    "a point `(x, y)` such as `(100 m, -50 m)`, or `latlon(lat, lon)` in degrees",
                );
                None
            }
        }
    }

    /// `latlon(lat, lon)`: degrees, as plain numbers, in range.
    pub(crate) fn degrees(&mut self, v: &Value, what: &str) -> Option<GeoOrigin> {
        let ValueKind::Call { name, args } = &v.kind else {
            self.mismatch(
                v,
                what,
                "`latlon(lat, lon)` in degrees, e.g. `latlon(52.5163, 13.3777)`",
            );
            return None;
        };
        let (pos, _) = split_args(self, &name.name, args, &[]);
        let [lat, lon] = pos.as_slice() else {
            self.push(
                Diag::error(
                    "scn::call::arity",
                    v.span,
                    format!("`latlon` takes 2 arguments, found {}", pos.len()),
                )
                .label("wrong number of arguments")
                .help("write `latlon(latitude, longitude)` in degrees, e.g. `latlon(52.5163, 13.3777)`"),
            );
            return None;
        };
        let lat_deg = self.real(lat, &format!("{what} latitude"));
        let lon_deg = self.real(lon, &format!("{what} longitude"));
        let (lat_deg, lon_deg) = (lat_deg?, lon_deg?);
        match projection::check_range(lat_deg, lon_deg) {
            Ok(g) => Some(g),
            Err(p) => {
                let span = match p {
                    GeoProblem::Latitude(_) => lat.span,
                    _ => lon.span,
                };
                self.push(geo_problem(span, p, &format!("`{what}`")));
                None
            }
        }
    }

    /// `latlon(lat, lon)` as a point of the plane.
    fn latlon(&mut self, v: &Value, what: &str) -> Option<Point> {
        let g = self.degrees(v, what)?;
        let Some(origin) = self.origin else {
            if self.origin_written {
                // An origin was written but is wrong: that is the error to fix.
                return None;
            }
            self.push(
                Diag::error(
                    "scn::geo::no_origin",
                    v.span,
                    format!("`{what}` is a latitude and longitude, but the world has no origin"),
                )
                .label("needs a geographic origin")
                .help("add `origin = latlon(LAT, LON)` to `world`: the point (0 m, 0 m), with x east and y north"),
            );
            return None;
        };
        match projection::project(&origin, g.lat_deg, g.lon_deg) {
            Ok(p) => Some(p),
            Err(p) => {
                self.push(geo_problem(v.span, p, &format!("`{what}`")));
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

/// The diagnostic for a latitude or longitude that cannot be placed; `subject` opens the
/// message as it is (`` `warehouse` ``).
pub(crate) fn geo_problem(span: Span, p: GeoProblem, subject: &str) -> Diag {
    match p {
        GeoProblem::Latitude(v) => Diag::error(
            "scn::geo::range",
            span,
            format!("{subject}: latitude {v} is not in [-90, 90] degrees"),
        )
        .label("not a latitude")
        .help("write `latlon(latitude, longitude)`: latitude first, in degrees north (south negative)"),
        GeoProblem::Longitude(v) => Diag::error(
            "scn::geo::range",
            span,
            format!("{subject}: longitude {v} is not in [-180, 180] degrees"),
        )
        .label("not a longitude")
        .help("write `latlon(latitude, longitude)`: longitude second, in degrees east (west negative)"),
        GeoProblem::TooFar(d) => Diag::error(
            "scn::geo::too_far",
            span,
            format!(
                "{subject} lies {:.1} km from the origin, beyond the {} km within which the projection keeps distances to {:.1e} of their length",
                d / 1000.0,
                projection::MAX_RADIUS_M / 1000.0,
                projection::relative_error_bound(projection::MAX_RADIUS_M)
            ),
        )
        .label("too far from the origin")
        .help("move the origin nearer (the middle of the area is best), or check the latitude and longitude (not swapped?)"),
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
