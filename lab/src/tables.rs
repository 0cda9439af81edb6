//! `safegpt report`: the tables of an output folder as Markdown, ready to paste into a paper.
//!
//! - a comparison prints the same tables as `safegpt compare` (`Comparison::markdown`);
//! - a training run prints the first and last tenth of its iterations side by side;
//! - a sweep prints one table per metric group (delivery success, battery per drone,
//!   hallucinations per constraint, safety and efficiency, then any other metric), one row
//!   per point and policy, each cell `mean ± 95 % half-width` over seeds.

use crate::plot::results::{Results, Sweep, TrainingPoint, TrainingRun};
use safegpt_shield::Violation;
use safegpt_shield::learned::features::COSTS;
use std::fmt::Write as _;

/// The Markdown tables of the results.
pub fn markdown(results: &Results) -> String {
    match results {
        Results::Comparison(c) => c.markdown(),
        Results::Training(runs) => runs.iter().map(training).collect::<Vec<_>>().join("\n"),
        Results::Sweep(s) => sweep(s),
    }
}

/// Mean of `f` over a window of iterations.
fn mean(points: &[TrainingPoint], f: &dyn Fn(&TrainingPoint) -> f64) -> f64 {
    points.iter().map(f).sum::<f64>() / points.len().max(1) as f64
}

/// A training run: first and last window means.
pub fn training(run: &TrainingRun) -> String {
    let mut out = String::new();
    let n = run.points.len();
    let Some(last) = run.points.last() else {
        let _ = writeln!(out, "**Training run `{}`**: empty log.", run.name);
        return out;
    };
    let per = run.points[0].episodes.max(1);
    let k = (n / 10).max(1);
    let (first, tail) = (&run.points[..k], &run.points[n - k..]);
    let _ = writeln!(
        out,
        "**Training run `{}`**: {} iterations, {} episodes ({} per iteration). First and last \
         window: the means over the first and the last {} iteration(s) ({} episodes).\n",
        run.name,
        n,
        last.episodes,
        per,
        k,
        k as u64 * per
    );
    let _ = writeln!(
        out,
        "| metric | first window | last window | change |\n|---|---|---|---|"
    );
    type Row<'a> = (String, usize, Box<dyn Fn(&TrainingPoint) -> f64 + 'a>);
    let mut rows: Vec<Row> = vec![
        ("mean episode return".into(), 2, Box::new(|p| p.mean_return)),
        (
            "delivery success [%]".into(),
            1,
            Box::new(|p| 100.0 * p.success_rate),
        ),
        (
            "distance per episode [km]".into(),
            2,
            Box::new(|p| p.distance_m / 1000.0),
        ),
        (
            "battery used per drone [%]".into(),
            1,
            Box::new(|p| p.battery_pct),
        ),
        (
            "learned overrides [% of decisions]".into(),
            2,
            Box::new(|p| 100.0 * p.learned_override_rate),
        ),
        (
            "critic overrides [% of decisions]".into(),
            2,
            Box::new(|p| 100.0 * p.critic_override_rate),
        ),
        (
            "hard-layer overrides [% of proposals]".into(),
            2,
            Box::new(|p| 100.0 * p.rule_override_rate),
        ),
    ];
    for (i, c) in COSTS.iter().enumerate() {
        rows.push((
            format!("cost {c}"),
            3,
            Box::new(move |p| p.mean_cost.get(i).copied().unwrap_or(f64::NAN)),
        ));
    }
    for (i, c) in COSTS.iter().enumerate() {
        rows.push((
            format!("λ {c}"),
            3,
            Box::new(move |p| p.lambda.get(i).copied().unwrap_or(f64::NAN)),
        ));
    }
    for (label, d, f) in &rows {
        let (a, b) = (mean(first, f), mean(tail, f));
        let _ = writeln!(out, "| {label} | {a:.d$} | {b:.d$} | {:+.d$} |", b - a);
    }
    out
}

/// Decimals of a sweep metric in the tables.
fn digits(metric: &str) -> usize {
    if metric.starts_with("hallucination") || metric == "override_pct" {
        2
    } else if metric.ends_with("_pct") {
        1
    } else if metric.ends_with("_s") {
        0
    } else if matches!(
        metric,
        "delivered" | "lost_drones" | "duplicate_visits" | "executed_safety_violations"
    ) {
        1
    } else if metric == "decisions" {
        0
    } else {
        2
    }
}

/// A table: its title, its columns (metric, header) and whether cells show the CI.
struct Group {
    title: &'static str,
    columns: Vec<(String, String)>,
    ci: bool,
}

fn groups(s: &Sweep) -> Vec<Group> {
    let col = |m: &str, h: &str| (m.to_string(), h.to_string());
    let mut out = vec![
        Group {
            title: "Delivery success",
            columns: vec![
                col("success_pct", "success [%]"),
                col("delivered", "delivered [per episode]"),
                col("makespan_s", "makespan [s]"),
                col("lost_drones", "lost drones [per episode]"),
            ],
            ci: true,
        },
        Group {
            title: "Energy used per drone [% of one battery capacity; over 100 % after recharging]",
            columns: vec![
                col("battery_pct", "mean over drones [%]"),
                col("battery_std_pct", "std over drones [%]"),
                col("kwh_per_delivery", "energy per package [kWh]"),
                col("min_soc_pct", "min SoC [%]"),
            ],
            ci: true,
        },
        Group {
            title: "Hallucinations per constraint [% of decisions]",
            columns: Violation::names()
                .iter()
                .map(|c| col(&format!("hallucination_{c}_pct"), c))
                .chain([
                    col("hallucination_pct", "all"),
                    col("override_pct", "overrides"),
                ])
                .collect(),
            ci: false,
        },
        Group {
            title: "Safety and efficiency",
            columns: vec![
                col(
                    "executed_safety_violations",
                    "executed safety violations [per episode]",
                ),
                col("duplicate_visits", "duplicate visits [per episode]"),
                col("distance_km", "distance [km per episode]"),
                col("episode_return", "return [per episode]"),
                col("episode_cost", "soft cost [per episode]"),
                col("decisions", "decisions [per episode]"),
            ],
            ci: true,
        },
    ];
    let have = s.metrics();
    let known: Vec<String> = out
        .iter()
        .flat_map(|g| g.columns.iter().map(|c| c.0.clone()))
        .collect();
    out.push(Group {
        title: "Other metrics",
        columns: have
            .iter()
            .filter(|m| !known.contains(m))
            .map(|m| col(m, m))
            .collect(),
        ci: true,
    });
    for g in &mut out {
        g.columns.retain(|(m, _)| have.contains(m));
    }
    out.retain(|g| !g.columns.is_empty());
    out
}

/// The LLM backend as a header names it: the backend's kind, and when a cassette answered
/// for it, how (`replay` calls no model, so the header must not suggest one was asked).
pub fn backend_phrase(kind: &str, cassette_mode: Option<&str>) -> String {
    match cassette_mode {
        Some("replay") => format!("`{kind}` replayed from cassettes (no model was called)"),
        Some("record") => format!("`{kind}`, recorded into cassettes"),
        Some("auto") => format!("`{kind}` replayed from cassettes, misses asked and recorded"),
        Some(other) => format!("`{kind}` (cassette mode `{other}`)"),
        None => format!("`{kind}`"),
    }
}

/// A sweep: one table per metric group, rows = points × policies.
pub fn sweep(s: &Sweep) -> String {
    let m = &s.manifest;
    let mut out = String::new();
    let hash: String = m.scenario_hash.chars().take(12).collect();
    let _ = write!(
        out,
        "Sweep of scenario `{}` (source hash `{hash}`), safegpt {}",
        m.scenario, m.safegpt_version
    );
    if let Some(r) = &m.git_revision {
        let _ = write!(out, " at `{r}`");
    }
    let _ = write!(
        out,
        ", LLM backend {}",
        backend_phrase(&m.backend, m.record_mode.as_deref())
    );
    if let Some(c) = &m.cassettes {
        let _ = write!(out, " (cassettes in `{c}`)");
    }
    let _ = write!(out, "; {} runs, seeds {:?}", m.runs_total, m.seeds);
    if let Some(shard) = &m.shard {
        let _ = write!(out, "; shard {shard} only");
    }
    if let Some(done) = s.partial {
        let _ = write!(
            out,
            ".\n\n**partial: {done} of {} runs**; the sweep was interrupted: continue it with the \
             same `safegpt sweep` command and `--resume`. The tables below hold the finished runs \
             only",
            m.runs_total
        );
    }
    let _ = writeln!(
        out,
        ". Each cell is a mean over the n seeds of a per-episode figure (its unit in the \
         header); ± is the 95 % confidence half-width.\n"
    );
    let points = s.points();
    let policies = s.policies();
    for g in groups(s) {
        let _ = writeln!(out, "**{}**\n", g.title);
        let mut header = String::from("|");
        let mut rule = String::from("|");
        for a in &s.point_axes {
            let _ = write!(header, " {a} |");
            rule.push_str("---|");
        }
        header.push_str(" policy | n |");
        rule.push_str("---|---|");
        for (_, h) in &g.columns {
            let _ = write!(header, " {h} |");
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in &points {
            for pol in &policies {
                let cells: Vec<_> = g.columns.iter().map(|(m, _)| s.get(p, pol, m)).collect();
                if cells.iter().all(Option::is_none) {
                    continue;
                }
                let n = cells.iter().flatten().map(|r| r.n).max().unwrap_or(0);
                let mut row = String::from("|");
                for v in p {
                    let _ = write!(row, " {v} |");
                }
                let _ = write!(row, " {pol} | {n} |");
                for ((metric, _), cell) in g.columns.iter().zip(&cells) {
                    let d = digits(metric);
                    match cell {
                        None => row.push_str(" – |"),
                        Some(r) => match r.ci95.filter(|_| g.ci) {
                            Some(ci) => {
                                let _ = write!(row, " {:.d$} ± {ci:.d$} |", r.mean);
                            }
                            None => {
                                let _ = write!(row, " {:.d$} |", r.mean);
                            }
                        },
                    }
                }
                let _ = writeln!(out, "{row}");
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_tables_group_metrics_and_skip_missing_groups() {
        let manifest = r#"{"format":"safegpt-sweep/1","scenario":"paper","scenario_hash":"abcdef0123456789",
            "safegpt_version":"0.1.0","backend":"synthetic","axes":[{"path":"fleet.size","values":["5"]}],
            "point_axes":["fleet.size"],"policies":["greedy"],"seeds":[1,2],"runs_total":2}"#;
        let csv = "fleet.size,policy,metric,n,mean,std,ci95\n\
                   5,greedy,success_pct,2,97.5,3.5355,31.77\n\
                   5,greedy,hallucination_duplicate_visit_pct,2,0.126,0.01,0.09\n\
                   5,greedy,new_metric,2,1,0,\n";
        let s = Sweep::parse(manifest, csv).unwrap();
        let md = sweep(&s);
        assert!(md.contains("source hash `abcdef012345`"), "{md}");
        assert!(md.contains("| 5 | greedy | 2 | 97.5 ± 31.8 |"), "{md}");
        assert!(md.contains("| 5 | greedy | 2 | 0.13 |"), "{md}");
        assert!(md.contains("**Other metrics**"), "{md}");
        assert!(md.contains("| 5 | greedy | 2 | 1.00 |"), "{md}");
        assert!(!md.contains("Energy used"), "{md}");
    }
}
