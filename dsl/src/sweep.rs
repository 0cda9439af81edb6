//! Sweeps: `sweep { fleet.size = [5, 10]; seed = 1..10; policy = [greedy, safegpt] }`.
//!
//! An axis path is anything `--set` accepts (a main-file parameter or a dotted path into the
//! scenario); its values are a list, or an integer range `a..b` with both ends included. The
//! runs are the cross product of the axes in the order written, the **first axis varying
//! slowest**, numbered from 0.
//!
//! **Seeds.** A run's seed is the `seed` axis value when the sweep has a `seed` axis, used as
//! given; otherwise every run keeps the scenario's root seed, so runs that differ only in
//! fleet size or policy see the same customers (common random numbers).

use crate::ast::{Axis, Value, ValueKind};
use crate::diagnostics::{Diag, Diagnostics};
use crate::load::{Ctx, Loaded, build};
use crate::resolve::Override;
use safegpt_engine::scenario::Scenario;
use std::collections::BTreeMap;

/// Most runs one sweep may expand to.
pub const MAX_RUNS: usize = 100_000;

/// The axes of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// In the order written; the first varies slowest.
    pub axes: Vec<SweepAxis>,
}

/// One axis.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepAxis {
    /// The dotted path, as written (`fleet.size`, `seed`, `policy`).
    pub path: String,
    /// Each value as written (`10`, `150 kWh`, `safegpt`), in order.
    pub values: Vec<String>,
    raw: Vec<(crate::ast::Path, Value)>,
}

impl Sweep {
    /// How many runs the sweep expands to.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether the sweep has no run (never true for a loaded sweep).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRun {
    /// Position in the expansion, from 0.
    pub index: usize,
    /// Axis path -> value as written, for this run.
    pub labels: BTreeMap<String, String>,
    /// The run's scenario (validated).
    pub scenario: Scenario,
}

impl Loaded {
    /// Expands the sweep into its runs (one run, the scenario itself, without a sweep).
    pub fn expand_sweep(&self) -> Result<Vec<SweepRun>, Diagnostics> {
        let Some(sweep) = &self.sweep else {
            return Ok(vec![SweepRun {
                index: 0,
                labels: BTreeMap::new(),
                scenario: self.scenario.clone(),
            }]);
        };
        let mut runs = Vec::with_capacity(sweep.len());
        let mut diags: Vec<Diag> = Vec::new();
        for index in 0..sweep.len() {
            let mut rest = index;
            let mut picks = vec![0; sweep.axes.len()];
            for (i, a) in sweep.axes.iter().enumerate().rev() {
                picks[i] = rest % a.values.len();
                rest /= a.values.len();
            }
            let mut labels = BTreeMap::new();
            let mut extra = Vec::new();
            for (a, &p) in sweep.axes.iter().zip(&picks) {
                labels.insert(a.path.clone(), a.values[p].clone());
                let (path, value) = a.raw[p].clone();
                extra.push(Override { path, value });
            }
            match build(&self.ctx, &extra) {
                Ok((scenario, _, _, _)) => runs.push(SweepRun {
                    index,
                    labels,
                    scenario,
                }),
                Err(d) => {
                    for x in d {
                        if !diags.contains(&x) {
                            diags.push(x);
                        }
                    }
                }
            }
        }
        if diags.is_empty() {
            Ok(runs)
        } else {
            Err(Diagnostics::new(&self.ctx.ws.map, diags))
        }
    }
}

/// Reads the sweep axes and checks each value on its own (every combination is checked by
/// [`Loaded::expand_sweep`]).
pub(crate) fn build_sweep(
    ctx: &Ctx,
    all_axes: &[Axis],
    sweep_span: Option<crate::source::Span>,
) -> Result<Option<Sweep>, Vec<Diag>> {
    if all_axes.is_empty() {
        if let Some(span) = sweep_span {
            return Err(vec![
                Diag::error("scn::sweep::empty", span, "the sweep has no axis")
                    .label("empty sweep")
                    .help("add an axis such as `seed = 1..10`, or remove the block"),
            ]);
        }
        return Ok(None);
    }
    let mut diags = Vec::new();
    let mut axes = Vec::new();
    for axis in all_axes {
        if let Some(a) = axes
            .iter()
            .find(|a: &&SweepAxis| a.path == axis.path.dotted())
        {
            let _ = a;
            diags.push(
                Diag::error(
                    "scn::sweep::duplicate",
                    axis.path.span,
                    format!("`{}` is swept twice", axis.path.dotted()),
                )
                .label("second axis")
                .help("list all its values in one axis"),
            );
            continue;
        }
        if let Some(a) = values(ctx, axis, &mut diags) {
            axes.push(a);
        }
    }
    if diags.is_empty() {
        let total = axes
            .iter()
            .try_fold(1usize, |acc, a: &SweepAxis| acc.checked_mul(a.values.len()));
        if total.is_none_or(|t| t > MAX_RUNS) {
            let span = sweep_span.unwrap_or_default();
            diags.push(
                Diag::error(
                    "scn::sweep::too_large",
                    span,
                    format!("the sweep expands to more than {MAX_RUNS} runs"),
                )
                .label("too many combinations")
                .help("sweep fewer values, or split the experiment into several files"),
            );
        }
    }
    for a in &axes {
        for (path, value) in &a.raw {
            if let Err(d) = build(
                ctx,
                &[Override {
                    path: path.clone(),
                    value: value.clone(),
                }],
            ) {
                for x in d {
                    if !diags.contains(&x) {
                        diags.push(x);
                    }
                }
            }
        }
    }
    if diags.is_empty() {
        Ok(Some(Sweep { axes }))
    } else {
        Err(diags)
    }
}

fn values(ctx: &Ctx, axis: &Axis, diags: &mut Vec<Diag>) -> Option<SweepAxis> {
    let v = &axis.values;
    let items: Vec<Value> = match &v.kind {
        ValueKind::List(items) => items.clone(),
        ValueKind::Range(lo, hi) => {
            let int = |x: &Value| match &x.kind {
                ValueKind::Number(n) if n.is_integer_literal() && n.value >= 0.0 => {
                    Some(n.value as u64)
                }
                _ => None,
            };
            let (Some(a), Some(b)) = (int(lo), int(hi)) else {
                diags.push(
                    Diag::error(
                        "scn::sweep::range",
                        v.span,
                        "a sweep range runs over whole numbers, e.g. `1..10`",
                    )
                    .label("not a whole-number range")
                    .help("use a list for other values: `[150 kWh, 100 kWh]`"),
                );
                return None;
            };
            if b < a || b - a >= MAX_RUNS as u64 {
                diags.push(
                    Diag::error(
                        "scn::sweep::range",
                        v.span,
                        format!("the range {a}..{b} is empty or too long"),
                    )
                    .label("bad range")
                    .help("write `low..high` with low <= high (both ends are included)"),
                );
                return None;
            }
            (a..=b)
                .map(|x| Value {
                    kind: ValueKind::Number(crate::ast::Num {
                        text: x.to_string(),
                        value: x as f64,
                    }),
                    span: v.span,
                })
                .collect()
        }
        _ => {
            diags.push(
                Diag::error(
                    "scn::sweep::values",
                    v.span,
                    format!(
                        "a sweep axis takes a list or a range, found {}",
                        v.describe()
                    ),
                )
                .label("not a list of values")
                .help(format!(
                    "write `{} = [a, b, c]` or `{} = 1..10`",
                    axis.path.dotted(),
                    axis.path.dotted()
                )),
            );
            return None;
        }
    };
    if items.is_empty() {
        diags.push(
            Diag::error(
                "scn::sweep::empty",
                v.span,
                format!("the axis `{}` has no value", axis.path.dotted()),
            )
            .label("empty list")
            .help("list at least one value"),
        );
        return None;
    }
    let texts = items
        .iter()
        .map(|i| match &i.kind {
            ValueKind::Number(n) if i.span == v.span => n.text.clone(),
            _ => ctx.ws.map.text(i.span).to_string(),
        })
        .collect();
    Some(SweepAxis {
        path: axis.path.dotted(),
        values: texts,
        raw: items.into_iter().map(|i| (axis.path.clone(), i)).collect(),
    })
}
