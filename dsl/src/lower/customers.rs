//! `customers { list = [...]; customer NAME = (x, y[, t]); generate { ... } }`.

use super::values::{Cx, split_args};
use super::{Fields, missing_key};
use crate::ast::{Stmt, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::schema;
use crate::source::Span;
use crate::units;
use safegpt_engine::scenario::{
    Arrivals, CustomerGroup, CustomerPlan, ExplicitCustomer, Placement,
};
use std::collections::BTreeMap;

pub(super) fn lower(
    cx: &mut Cx,
    body: &[Stmt],
    sectors: &[String],
    spans: &mut BTreeMap<String, Span>,
    customer_spans: &mut Vec<Span>,
) -> Option<CustomerPlan> {
    let f = Fields::new(cx, "customers", body, &schema::CUSTOMERS);
    let mut plan = CustomerPlan::default();
    let mut ok = true;
    if let Some(v) = f.value("deadline") {
        spans.insert("customers.deadline".into(), v.span);
        match cx.positive(v, units::TIME, "customers.deadline") {
            Some(d) => plan.deadline_s = Some(d),
            None => ok = false,
        }
    }
    // Listed customers first (in list order), then the labelled ones, in source order.
    if let Some(v) = f.value("list") {
        if let Some(items) = cx.list(v, "customers.list") {
            plan.explicit.reserve(items.len());
            for item in items {
                match explicit(cx, item, None) {
                    Some(c) => {
                        customer_spans.push(item.span);
                        plan.explicit.push(c);
                    }
                    None => ok = false,
                }
            }
        } else {
            ok = false;
        }
    }
    for (label, v) in f.defs("customer") {
        match explicit(cx, v, Some(label.name.clone())) {
            Some(c) => {
                customer_spans.push(v.span);
                plan.explicit.push(c);
            }
            None => ok = false,
        }
    }
    // Then the customers imported from GeoJSON in `world`, in feature order.
    for (c, span) in std::mem::take(&mut cx.imported.customers) {
        customer_spans.push(span);
        plan.explicit.push(c);
    }
    for (label, gbody, gspan) in f.blocks("generate") {
        let place = match label {
            Some(l) => format!("generate {}", l.name),
            None => "generate".to_string(),
        };
        match generate(cx, &place, gbody, sectors) {
            Some(groups) => {
                for g in groups {
                    spans.insert(
                        format!("customers.generated[{}]", plan.generated.len()),
                        gspan,
                    );
                    plan.generated.push(g);
                }
            }
            None => ok = false,
        }
    }
    ok.then_some(plan)
}

/// `(x, y)`, `(x, y, arrival)`, `latlon(lat, lon)` or `(latlon(lat, lon), arrival)`.
fn explicit(cx: &mut Cx, v: &Value, label: Option<String>) -> Option<ExplicitCustomer> {
    let is_latlon =
        |v: &Value| matches!(&v.kind, ValueKind::Call { name, .. } if name.name == "latlon");
    match &v.kind {
        _ if is_latlon(v) => Some(ExplicitCustomer {
            label,
            position: cx.point(v, "customer")?,
            arrival_s: 0.0,
        }),
        ValueKind::Tuple(items) if items.len() == 2 && is_latlon(&items[0]) => {
            let position = cx.point(&items[0], "customer");
            let t = cx.non_negative(&items[1], units::TIME, "customer arrival");
            Some(ExplicitCustomer {
                label,
                position: position?,
                arrival_s: t?,
            })
        }
        ValueKind::Tuple(items) if items.len() == 2 || items.len() == 3 => {
            let x = cx.quantity(&items[0], units::LENGTH, "customer x");
            let y = cx.quantity(&items[1], units::LENGTH, "customer y");
            let t = match items.get(2) {
                Some(t) => cx.non_negative(t, units::TIME, "customer arrival"),
                None => Some(0.0),
            };
            Some(ExplicitCustomer {
                label,
                position: safegpt_engine::geometry::point(x?, y?),
                arrival_s: t?,
            })
        }
        _ => {
            cx.mismatch(
                v,
                "customer",
                "`(x, y)`, `(x, y, arrival time)` or `(latlon(lat, lon), arrival time)`, e.g. `(120 m, -40 m, 5 min)`",
            );
            None
        }
    }
}

fn generate(
    cx: &mut Cx,
    place: &str,
    body: &[Stmt],
    sectors: &[String],
) -> Option<Vec<CustomerGroup>> {
    let f = Fields::new(cx, place, body, &schema::GENERATE);
    let arrivals = match f.value("arrivals") {
        Some(v) => arrivals(cx, v),
        None => Some(Arrivals::AtStart),
    };
    let placement = match f.value("placement") {
        Some(v) => placement(cx, v, sectors),
        None => Some(Placement::Uniform { sector: None }),
    };
    let count = f
        .value("count")
        .map(|v| cx.count(v, &format!("{place}.count"), 1));
    let per_sector = f
        .get("per_sector")
        .map(|(k, v)| (k, cx.count(v, &format!("{place}.per_sector"), 1)));
    let (arrivals, placement) = (arrivals?, placement?);
    match (count, per_sector) {
        (Some(_), Some((k, _))) => {
            cx.push(
                Diag::error(
                    "scn::conflict",
                    k.span,
                    "set either `count` or `per_sector`, not both",
                )
                .label("second count")
                .help(
                    "`count` is the total; `per_sector` puts that many customers in every sector",
                ),
            );
            None
        }
        (None, Some((k, n))) => {
            let n = n?;
            if placement != (Placement::Uniform { sector: None }) {
                cx.push(
                    Diag::error(
                        "scn::conflict",
                        k.span,
                        "`per_sector` places customers uniformly in each sector",
                    )
                    .label("per-sector count")
                    .help("remove `placement`, or give a total `count` instead"),
                );
                return None;
            }
            Some(
                (0..sectors.len())
                    .map(|i| CustomerGroup {
                        count: Some(n),
                        placement: Placement::Uniform { sector: Some(i) },
                        arrivals: arrivals.clone(),
                    })
                    .collect(),
            )
        }
        (count, None) => {
            let count = match count {
                Some(c) => Some(c?),
                None => None,
            };
            if count.is_none() && arrivals == Arrivals::AtStart {
                cx.push(missing_key(body, place, "count", "count = 100"));
                return None;
            }
            Some(vec![CustomerGroup {
                count,
                placement,
                arrivals,
            }])
        }
    }
}

/// `at_start` or `poisson(rate = 2 /min, from = 0 min, until = 1 h)`.
fn arrivals(cx: &mut Cx, v: &Value) -> Option<Arrivals> {
    match &v.kind {
        ValueKind::Ident(s) if s == "at_start" => Some(Arrivals::AtStart),
        ValueKind::Call { name, args } if name.name == "poisson" => {
            let (pos, named) = split_args(cx, "poisson", args, &["rate", "from", "until"]);
            let get = |k: &str, i: usize| {
                named
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| *v)
                    .or(pos.get(i).copied())
            };
            let Some(rate) = get("rate", 0) else {
                cx.push(
                    Diag::error("scn::missing", v.span, "`poisson` needs a `rate`")
                        .label("no rate")
                        .help("write `poisson(rate = 2 /min, from = 0 min, until = 1 h)`"),
                );
                return None;
            };
            let rate_per_s = cx.positive(rate, units::RATE, "poisson rate");
            let start_s = match get("from", 1) {
                Some(x) => cx.non_negative(x, units::TIME, "poisson from"),
                None => Some(0.0),
            };
            let Some(until) = get("until", 2) else {
                cx.push(
                    Diag::error("scn::missing", v.span, "`poisson` needs an `until` time")
                        .label("no end of the arrival window")
                        .help("write `poisson(rate = 2 /min, from = 0 min, until = 1 h)`"),
                );
                return None;
            };
            let end_s = cx.positive(until, units::TIME, "poisson until");
            let (rate_per_s, start_s, end_s) = (rate_per_s?, start_s?, end_s?);
            if end_s <= start_s {
                cx.push(
                    Diag::error(
                        "scn::range::window",
                        until.span,
                        "the arrival window ends before it starts",
                    )
                    .label("`until` is not after `from`")
                    .help("make `until` later than `from`"),
                );
                return None;
            }
            Some(Arrivals::Poisson {
                rate_per_s,
                start_s,
                end_s,
            })
        }
        ValueKind::Ident(s) => {
            cx.unknown_name(v, s, &["at_start", "poisson"], "arrival process");
            None
        }
        _ => {
            cx.mismatch(
                v,
                "arrivals",
                "`at_start` or `poisson(rate = 2 /min, from = 0 s, until = 1 h)`",
            );
            None
        }
    }
}

/// `uniform`, `uniform(SECTOR)`, `clustered(centers = [...], sigma = 50 m)` or
/// `weights(east = 1, north = 3, ...)`.
fn placement(cx: &mut Cx, v: &Value, sectors: &[String]) -> Option<Placement> {
    let sector_names: Vec<&str> = sectors.iter().map(String::as_str).collect();
    match &v.kind {
        ValueKind::Ident(s) if s == "uniform" => Some(Placement::Uniform { sector: None }),
        ValueKind::Call { name, args } if name.name == "uniform" => {
            let (pos, _) = split_args(cx, "uniform", args, &[]);
            let [sv] = pos.as_slice() else {
                cx.mismatch(v, "placement", "`uniform` or `uniform(SECTOR)`");
                return None;
            };
            let s = cx.symbol(sv, "sector", &sector_names, "sector")?;
            Some(Placement::Uniform {
                sector: sectors.iter().position(|x| *x == s),
            })
        }
        ValueKind::Call { name, args } if name.name == "clustered" => {
            let (_, named) = split_args(cx, "clustered", args, &["centers", "sigma"]);
            let centers = named.iter().find(|(n, _)| *n == "centers").map(|(_, v)| *v);
            let sigma = named.iter().find(|(n, _)| *n == "sigma").map(|(_, v)| *v);
            let (Some(cv), Some(sv)) = (centers, sigma) else {
                cx.push(
                    Diag::error(
                        "scn::missing",
                        v.span,
                        "`clustered` needs `centers` and `sigma`",
                    )
                    .label("incomplete")
                    .help("write `clustered(centers = [(200 m, 100 m)], sigma = 50 m)`"),
                );
                return None;
            };
            let sigma_m = cx.positive(sv, units::LENGTH, "clustered sigma");
            let items = cx.list(cv, "clustered centers")?;
            let pts: Vec<_> = items
                .iter()
                .map(|p| cx.point(p, "cluster centre"))
                .collect();
            let centers: Vec<_> = pts.into_iter().collect::<Option<_>>()?;
            if centers.is_empty() {
                cx.out_of_range(cv, "clustered centers", "must list at least one centre");
                return None;
            }
            Some(Placement::Clustered {
                centers,
                sigma_m: sigma_m?,
            })
        }
        ValueKind::Call { name, args } if name.name == "weights" => {
            let mut weights = vec![0.0; sectors.len()];
            let mut ok = true;
            for a in args {
                let Some(n) = &a.name else {
                    cx.mismatch(&a.value, "weights", "`SECTOR = weight` pairs");
                    ok = false;
                    continue;
                };
                let Some(i) = sectors.iter().position(|s| *s == n.name) else {
                    cx.push(
                        Diag::error(
                            "scn::name::sector",
                            n.span,
                            format!("unknown sector `{}`", n.name),
                        )
                        .label("no sector has this name")
                        .help(crate::suggest::did_you_mean(
                            &n.name,
                            &sector_names,
                            "sectors",
                        )),
                    );
                    ok = false;
                    continue;
                };
                match cx.real(&a.value, "weight") {
                    Some(w) if w >= 0.0 => weights[i] = w,
                    Some(_) => {
                        cx.out_of_range(&a.value, "weight", "must not be negative");
                        ok = false;
                    }
                    None => ok = false,
                }
            }
            if ok && weights.iter().sum::<f64>() <= 0.0 {
                cx.push(
                    Diag::error(
                        "scn::range::weights",
                        v.span,
                        "the sector weights are all zero",
                    )
                    .label("no sector can receive a customer")
                    .help("give at least one sector a positive weight"),
                );
                ok = false;
            }
            ok.then_some(Placement::SectorWeights { weights })
        }
        ValueKind::Ident(s)
        | ValueKind::Call {
            name: crate::ast::Ident { name: s, .. },
            ..
        } => {
            cx.unknown_name(v, s, &["uniform", "clustered", "weights"], "placement");
            None
        }
        _ => {
            cx.mismatch(
                v,
                "placement",
                "`uniform`, `uniform(SECTOR)`, `clustered(...)` or `weights(...)`",
            );
            None
        }
    }
}
