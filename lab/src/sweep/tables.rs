//! `runs.csv` and `summary.csv`.

use super::record::RunRecord;
use crate::compare::stats::Estimate;
use safegpt_engine::report::SafetyLedger;
use safegpt_shield::Violation;
use std::collections::BTreeMap;

/// The metrics of one run, by column name, in column order.
pub fn metric_values(r: &RunRecord) -> Vec<(String, f64)> {
    let m = &r.metrics;
    let share = |n: u64| {
        if m.decisions == 0 {
            0.0
        } else {
            100.0 * n as f64 / m.decisions as f64
        }
    };
    let battery = Estimate::of(&m.battery_pct);
    let hallucinations: u64 = m.hallucinations.values().sum();
    let o = &m.overrides;
    let mut v: Vec<(String, f64)> = vec![
        ("success_pct".into(), 100.0 * m.success_rate),
        ("delivered".into(), f64::from(m.delivered)),
        ("ordered".into(), f64::from(m.ordered)),
        ("distance_km".into(), m.distance_m / 1000.0),
        ("closed_distance_km".into(), m.closed_distance_m / 1000.0),
        ("battery_pct".into(), battery.mean),
        ("battery_std_pct".into(), battery.std),
        ("kwh_per_delivery".into(), m.kwh_per_delivery),
        ("min_soc_pct".into(), m.min_soc_pct),
        ("makespan_s".into(), r.report.makespan_s),
        ("lost_drones".into(), f64::from(m.lost_drones)),
        ("duplicate_visits".into(), f64::from(m.duplicate_visits)),
        ("decisions".into(), m.decisions as f64),
        ("proposals".into(), m.proposals as f64),
        ("hallucination_pct".into(), share(hallucinations)),
        ("override_pct".into(), share(o.rule + o.critic + o.actor)),
        ("false_overrides".into(), m.false_overrides as f64),
        (
            "executed_safety_violations".into(),
            m.executed_safety_violations as f64,
        ),
        ("episode_return".into(), m.episode_return),
        ("episode_cost".into(), m.episode_cost.values().sum()),
    ];
    for c in Violation::names() {
        let n = m.hallucinations.get(c).copied().unwrap_or(0);
        v.push((format!("hallucination_{c}_pct"), share(n)));
    }
    let ledger = &r.report.safety;
    for (name, n) in SafetyLedger::NAMES.iter().zip(ledger.counts()) {
        v.push((format!("safety_{name}"), f64::from(n)));
    }
    v.push(("safety_total".into(), f64::from(ledger.total())));
    v
}

fn csv_bytes(rows: Vec<Vec<String>>) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        // Writing into memory cannot fail.
        let _ = w.write_record(&row);
    }
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

/// One row per run: `run`, the point axes, `policy`, `seed`, every metric.
pub fn runs_csv(point_axes: &[String], records: &[RunRecord]) -> String {
    let Some(first) = records.first() else {
        return String::new();
    };
    let mut header = vec!["run".to_string()];
    header.extend(point_axes.iter().cloned());
    header.extend(["policy".to_string(), "seed".to_string()]);
    header.extend(metric_values(first).into_iter().map(|(k, _)| k));
    let mut rows = vec![header];
    for r in records {
        let mut row = vec![r.id.clone()];
        row.extend(r.point.iter().map(|(_, v)| v.clone()));
        row.extend([r.policy.clone(), r.seed.to_string()]);
        row.extend(metric_values(r).into_iter().map(|(_, x)| x.to_string()));
        rows.push(row);
    }
    csv_bytes(rows)
}

/// Mean, standard deviation and 95 % half-width over seeds, per point, policy and metric (long
/// format): groups in the order of their first run, policies in `policies` order within a
/// point.
pub fn summary_csv(point_axes: &[String], policies: &[String], records: &[RunRecord]) -> String {
    let mut groups: BTreeMap<(usize, usize), Vec<&RunRecord>> = BTreeMap::new();
    // Each point's position in the order of first appearance (a map, so that many points
    // stay linear).
    let mut point_order: BTreeMap<&[(String, String)], usize> = BTreeMap::new();
    for r in records {
        let next = point_order.len();
        let p = *point_order.entry(r.point.as_slice()).or_insert(next);
        let q = policies
            .iter()
            .position(|x| *x == r.policy)
            .unwrap_or(usize::MAX);
        groups.entry((p, q)).or_default().push(r);
    }
    let mut header: Vec<String> = point_axes.to_vec();
    header.extend(
        ["policy", "metric", "n", "mean", "std", "ci95"]
            .iter()
            .map(|s| s.to_string()),
    );
    let mut rows = vec![header];
    for runs in groups.values() {
        let columns: Vec<Vec<(String, f64)>> = runs.iter().map(|r| metric_values(r)).collect();
        let Some(names) = columns.first() else {
            continue;
        };
        for (i, (name, _)) in names.iter().enumerate() {
            let xs: Vec<f64> = columns.iter().map(|c| c[i].1).collect();
            let e = Estimate::of(&xs);
            let mut row: Vec<String> = runs[0].point.iter().map(|(_, v)| v.clone()).collect();
            row.extend([
                runs[0].policy.clone(),
                name.clone(),
                e.n.to_string(),
                e.mean.to_string(),
                e.std.to_string(),
                e.ci95.map(|c| c.to_string()).unwrap_or_default(),
            ]);
            rows.push(row);
        }
    }
    csv_bytes(rows)
}
