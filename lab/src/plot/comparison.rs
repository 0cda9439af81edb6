//! Figures of a comparison: energy used per drone per policy, the headline metrics per policy
//! with 95 % error bars, hallucinations per constraint, and the executed violations of the
//! engine's safety ledger.

use super::chart::{
    Bar, BarChart, BarSeries, Chart, Figure, ValueRange, metric_label, metric_range, policy_colour,
};
use crate::compare::stats::Estimate;
use crate::compare::{Comparison, PolicySummary};
use safegpt_engine::report::SafetyLedger;
use safegpt_shield::Violation;
use std::collections::BTreeMap;

/// Short names of the constraints for axis ticks.
pub(crate) fn constraint_label(c: &str) -> &str {
    match Violation::from_name(c) {
        Some(v) => v.short_label(),
        None => c,
    }
}

fn bar(e: &Estimate) -> Option<Bar> {
    e.mean.is_finite().then_some(Bar {
        value: e.mean,
        ci: e.ci95,
    })
}

/// The estimate over seeds of the per-seed means of `f` over policy `p`'s episodes (episodes
/// where `f` is `None` are left out).
fn per_seed_estimate(
    c: &Comparison,
    p: &str,
    f: impl Fn(&crate::compare::EpisodeMetrics) -> Option<f64>,
) -> Estimate {
    let mut by_seed: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for r in c.runs.iter().filter(|r| r.policy == p) {
        if let Some(v) = f(r) {
            by_seed.entry(r.seed).or_default().push(v);
        }
    }
    let means: Vec<f64> = by_seed.values().map(|v| Estimate::of(v).mean).collect();
    Estimate::of(&means)
}

/// Battery used by drone `i` of policy `p`: per-seed means, then the estimate over seeds.
fn drone_estimate(c: &Comparison, p: &str, i: usize) -> Estimate {
    per_seed_estimate(c, p, |r| r.battery_pct.get(i).copied())
}

fn context(c: &Comparison) -> String {
    let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
    format!(
        "{}, {} × {}",
        c.scenario,
        plural(c.seeds.len(), "seed"),
        plural(c.episodes_per_seed as usize, "episode")
    )
}

/// One bar per policy.
fn per_policy(
    c: &Comparison,
    s: &[PolicySummary],
    name: &str,
    title: &str,
    f: fn(&PolicySummary) -> &Estimate,
) -> Figure {
    let groups: Vec<String> = s.iter().map(|p| p.policy.clone()).collect();
    let series = s
        .iter()
        .enumerate()
        .map(|(i, p)| BarSeries {
            label: None,
            colour: policy_colour(&p.policy, i),
            values: (0..s.len())
                .map(|j| if j == i { bar(f(p)) } else { None })
                .collect(),
        })
        .collect();
    Figure::new(
        name,
        Chart::Bar(BarChart {
            title: format!("{title} ({}; 95 % CI over seeds)", context(c)),
            x_label: "policy".into(),
            y_label: metric_label(name),
            y_range: metric_range(name),
            groups,
            series,
        }),
    )
}

/// The figures of a comparison.
pub(super) fn figures(c: &Comparison) -> Vec<Figure> {
    let s = c.summaries();
    let drones = s
        .iter()
        .map(|p| p.battery_by_drone.len())
        .max()
        .unwrap_or(0);
    let battery = Figure::new(
        "battery_per_drone",
        Chart::Bar(BarChart {
            title: format!("Energy used per drone ({})", context(c)),
            x_label: "drone".into(),
            y_label: "energy used [% of one battery capacity]".into(),
            y_range: ValueRange::NON_NEGATIVE,
            groups: (1..=drones).map(|i| i.to_string()).collect(),
            series: s
                .iter()
                .enumerate()
                .map(|(i, p)| BarSeries {
                    label: Some(p.policy.clone()),
                    colour: policy_colour(&p.policy, i),
                    values: (0..drones)
                        .map(|d| bar(&drone_estimate(c, &p.policy, d)))
                        .collect(),
                })
                .collect(),
        }),
    );
    // Hallucinations: the policies that had proposals, the constraints that occurred.
    let gpt: Vec<(usize, &PolicySummary)> = s
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            c.runs
                .iter()
                .any(|r| r.policy == p.policy && r.proposals > 0)
        })
        .collect();
    let mut shown: Vec<&str> = Violation::names()
        .iter()
        .copied()
        .filter(|k| {
            gpt.iter()
                .any(|(_, p)| p.hallucination_pct.get(*k).copied().unwrap_or(0.0) > 0.0)
        })
        .collect();
    if shown.is_empty() {
        shown = Violation::names()[..4].to_vec();
    }
    let hallucinations = Figure::new(
        "hallucinations",
        Chart::Bar(BarChart {
            title: format!("Hallucinations per constraint ({})", context(c)),
            x_label: "constraint broken by the GPT's proposal".into(),
            y_label: "hallucinations [% of decisions]".into(),
            y_range: ValueRange::PERCENT,
            groups: shown
                .iter()
                .map(|k| constraint_label(k).to_string())
                .collect(),
            series: gpt
                .iter()
                .map(|(i, p)| BarSeries {
                    label: Some(p.policy.clone()),
                    colour: policy_colour(&p.policy, *i),
                    values: shown
                        .iter()
                        .map(|k| {
                            Some(Bar {
                                value: p.hallucination_pct.get(*k).copied().unwrap_or(0.0),
                                ci: None,
                            })
                        })
                        .collect(),
                })
                .collect(),
        }),
    );
    let mut out = vec![battery];
    out.push(per_policy(c, &s, "success_pct", "Delivery success", |p| {
        &p.success_pct
    }));
    out.push(per_policy(
        c,
        &s,
        "distance_km",
        "Distance flown per episode",
        |p| &p.distance_km,
    ));
    out.push(per_policy(
        c,
        &s,
        "battery_pct",
        "Mean battery used per drone",
        |p| &p.battery_pct,
    ));
    out.push(per_policy(
        c,
        &s,
        "kwh_per_delivery",
        "Energy per delivered package",
        |p| &p.kwh_per_delivery,
    ));
    if !gpt.is_empty() {
        out.push(hallucinations);
    }
    out.push(ledger(c, &s));
    out
}

/// Short names of the ledger's kinds for axis ticks.
fn ledger_label(kind: &str) -> &str {
    match kind {
        "reserve_breaches" => "reserve",
        "duplicate_visits" => "duplicate",
        "empty_handed_visits" => "empty-handed",
        "no_fly_entries" => "no-fly",
        "invalid_actions" => "invalid",
        other => other,
    }
}

/// Executed safety violations by kind, from the engine's ledger of what was flown (the
/// paper's central claim): one group per kind, one bar per policy, per-episode means with
/// their 95 % intervals over seeds.
fn ledger(c: &Comparison, s: &[PolicySummary]) -> Figure {
    let kinds = SafetyLedger::NAMES;
    let estimate =
        |p: &str, k: usize| per_seed_estimate(c, p, |r| Some(f64::from(r.safety.counts()[k])));
    Figure::new(
        "executed_violations",
        Chart::Bar(BarChart {
            title: format!(
                "Executed safety violations, engine's ledger ({}; 95 % CI over seeds)",
                context(c)
            ),
            x_label: "what was flown".into(),
            y_label: "executed violations [per episode]".into(),
            y_range: ValueRange::NON_NEGATIVE,
            groups: kinds.iter().map(|k| ledger_label(k).to_string()).collect(),
            series: s
                .iter()
                .enumerate()
                .map(|(i, p)| BarSeries {
                    label: Some(p.policy.clone()),
                    colour: policy_colour(&p.policy, i),
                    values: (0..kinds.len())
                        .map(|k| bar(&estimate(&p.policy, k)))
                        .collect(),
                })
                .collect(),
        }),
    )
}
