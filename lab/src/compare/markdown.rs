//! The comparison's tables as Markdown: the engine's ledger, the paper's Tables II-V beside
//! their figures, distance against the fleet plan, and the safe-RL columns.

use super::summary::PolicySummary;
use super::{Comparison, EpisodeMetrics, paper};
use safegpt_engine::report::SafetyLedger;
use safegpt_shield::Violation;
use std::collections::BTreeMap;
use std::fmt::Write as _;

impl Comparison {
    /// The paper's rows for the tables: all of them on the paper's set-up, none elsewhere.
    fn paper_methods(&self) -> &'static [paper::PaperMethod] {
        if self.paper_setup {
            &paper::METHODS
        } else {
            &[]
        }
    }

    /// The tables as Markdown, ready to paste. Every column states its unit: `[total]` over
    /// all episodes, `[per episode]` as a mean over seeds, or a percentage; rows in italics
    /// are the paper's own figures.
    pub fn markdown(&self) -> String {
        let s = self.summaries();
        let mut out = String::new();
        let _ = writeln!(
            out,
            "Scenario `{}`, seeds {:?}, {} episode(s) per seed, LLM backend {}, safegpt {}. \
             ± is the 95 % confidence half-width over seeds. {}\n",
            self.scenario,
            self.seeds,
            self.episodes_per_seed,
            crate::tables::backend_phrase(&self.backend, self.cassette_mode.as_deref()),
            self.safegpt_version,
            if self.paper_setup {
                "Rows in italics are the paper's figures (one run each, no interval)."
            } else {
                "The paper's figures are not shown: this is not the paper's set-up."
            }
        );
        let episodes = self.seeds.len() as u64 * self.episodes_per_seed;
        self.ledger_table(&mut out, &s, episodes);
        let _ = writeln!(out, "**Delivery success rate** (paper Table II)\n");
        let _ = writeln!(out, "| policy | success [%] |\n|---|---|");
        for p in &s {
            let _ = writeln!(out, "| {} | {} |", p.policy, p.success_pct.show(1));
        }
        for m in self.paper_methods() {
            let _ = writeln!(out, "| *paper: {}* | *{:.0}* |", m.name, m.success_pct);
        }
        self.energy_tables(&mut out, &s);
        self.distance_table(&mut out);
        self.hallucination_table(&mut out, &s, episodes);
        let _ = writeln!(out, "\n**Safety and efficiency**\n");
        let _ = writeln!(
            out,
            "Overrides count the GPT proposals the shield did not execute, by the layer that \
             replaced them. A *false override* replaced a proposal that broke no safety \
             constraint (validity, battery, duplicate visit, capacity): only a soft rule such \
             as an inefficient route or sector imbalance, or none; a high share means the \
             shield mostly steers for efficiency, not safety.\n"
        );
        if self.cadence == "every_step" {
            let _ = writeln!(
                out,
                "Under `cadence = every_step` the learned layer's return and soft cost are \
                 summed per decision, and a drone asked again in flight is credited its leg \
                 again: compare them only between runs of the same cadence. Success, \
                 distance, energy and the ledger are measured by the engine and compare \
                 across cadences.\n"
            );
        }
        let _ = writeln!(
            out,
            "| policy | return [per episode] | soft cost [per episode] | overrides rule / critic / actor [% of decisions] | critic overrides by G alone [per episode] | false overrides [% of overrides] | shield's view: executed safety violations [per episode] | lost drones [per episode] | duplicate visits [per episode] | distance [km per episode] | closed-trip distance [km per episode] | energy per package [kWh] | min SoC [%] |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for p in &s {
            let [violations, lost, duplicates, by_g] = &p.per_episode;
            let _ = writeln!(
                out,
                "| {} | {} | {} | {:.2} / {:.2} / {:.2} | {} | {:.1} | {} | {} | {} | {} | {} | {} | {} |",
                p.policy,
                p.episode_return.show(2),
                p.episode_cost.show(2),
                p.override_pct[0],
                p.override_pct[1],
                p.override_pct[2],
                by_g.show(2),
                p.false_override_pct,
                violations.show(2),
                lost.show(2),
                duplicates.show(2),
                p.distance_km.show(2),
                p.closed_distance_km.show(2),
                p.kwh_per_delivery.show(2),
                p.min_soc_pct.show(1)
            );
        }
        out
    }

    /// The engine's safety ledger, totals.
    fn ledger_table(&self, out: &mut String, s: &[PolicySummary], episodes: u64) {
        let _ = writeln!(
            out,
            "**Safety ledger** (counted by the engine from what was flown, not by the shield; \
             totals over all {episodes} episodes)\n"
        );
        let mut header = String::from("| policy |");
        let mut rule = String::from("|---|");
        for n in SafetyLedger::NAMES {
            let _ = write!(header, " {} [total] |", n.replace('_', " "));
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in s {
            let mut row = format!("| {} |", p.policy);
            for k in 0..SafetyLedger::NAMES.len() {
                let _ = write!(row, " {} |", p.safety_totals.get(k).copied().unwrap_or(0));
            }
            let _ = writeln!(out, "{row}");
        }
        let _ = writeln!(out);
    }

    /// Closed-trip distance against the fleet planner's (paired by episode, when `planner` is
    /// compared) and against the lower bound.
    fn distance_table(&self, out: &mut String) {
        let planner: BTreeMap<(u64, u64), f64> = self
            .runs
            .iter()
            .filter(|r| r.policy == safegpt_policies::registry::FLEET_PLANNER.name)
            .map(|r| ((r.seed, r.episode), r.closed_distance_m))
            .collect();
        let has_bound = self
            .runs
            .iter()
            .all(|r| r.closed_distance_bound_m.is_some());
        if planner.is_empty() && !has_bound {
            return;
        }
        let _ = writeln!(
            out,
            "\n**Distance against the fleet plan** (closed trips: every drone flown home; the gap \
             to `planner` is paired by episode; the lower bound is the larger of the radial and \
             spanning-tree bounds over all customers, `docs/routing.md`, and holds for a policy \
             that serves them all)\n"
        );
        let _ = writeln!(
            out,
            "| policy | closed-trip distance [km per episode] | above `planner` [%] | above the lower bound [%] | success [%] |\n|---|---|---|---|---|"
        );
        for p in &self.policies {
            let runs: Vec<&EpisodeMetrics> = self.runs_of(p).collect();
            let closed = self.per_seed(&runs, |r| r.closed_distance_m / 1000.0);
            let paired = runs
                .iter()
                .all(|r| planner.contains_key(&(r.seed, r.episode)));
            let over_planner = if paired && !planner.is_empty() {
                self.per_seed(&runs, |r| {
                    100.0 * (r.closed_distance_m / planner[&(r.seed, r.episode)] - 1.0)
                })
                .show(2)
            } else {
                "–".into()
            };
            let over_bound = if has_bound {
                self.per_seed(&runs, |r| {
                    100.0
                        * (r.closed_distance_m / r.closed_distance_bound_m.unwrap_or(f64::NAN)
                            - 1.0)
                })
                .show(1)
            } else {
                "–".into()
            };
            let success = self.per_seed(&runs, |r| 100.0 * r.success_rate);
            let _ = writeln!(
                out,
                "| {p} | {} | {over_planner} | {over_bound} | {} |",
                closed.show(2),
                success.show(1)
            );
        }
    }

    /// Tables III and IV: energy used per drone, in battery capacities. A drone that
    /// recharged can use more than one capacity, so the figures may exceed 100 %.
    fn energy_tables(&self, out: &mut String, s: &[PolicySummary]) {
        let drones = s
            .iter()
            .map(|p| p.battery_by_drone.len())
            .max()
            .unwrap_or(0);
        let _ = writeln!(
            out,
            "\n**Energy used per drone [% of one battery capacity; over 100 % after \
             recharging]** (paper Table III: battery consumption)\n"
        );
        let mut header = String::from("| policy |");
        let mut rule = String::from("|---|");
        for i in 0..drones.max(10) {
            let _ = write!(header, " {} |", i + 1);
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in s {
            let mut row = format!("| {} |", p.policy);
            for i in 0..drones.max(10) {
                match p.battery_by_drone.get(i) {
                    Some(v) => {
                        let _ = write!(row, " {v:.0} |");
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(out, "{row}");
        }
        for m in self.paper_methods() {
            let mut row = format!("| *paper: {}* |", m.name);
            for i in 0..drones.max(10) {
                match m.battery_by_drone.get(i) {
                    Some(v) => {
                        let _ = write!(row, " *{v:.0}* |");
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(out, "{row}");
        }
        let _ = writeln!(
            out,
            "\n**Energy used per drone, summary [% of one battery capacity]** (paper Table IV)\n"
        );
        let _ = writeln!(
            out,
            "| policy | mean over drones [%] | std over drones [%] |\n|---|---|---|"
        );
        for p in s {
            let _ = writeln!(
                out,
                "| {} | {} | {:.1} |",
                p.policy,
                p.battery_pct.show(1),
                p.battery_pct.std
            );
        }
        for m in self.paper_methods() {
            let (mean, std) = m.battery_mean_std;
            let _ = writeln!(out, "| *paper: {}* | *{mean:.1}* | *{std:.1}* |", m.name);
        }
    }

    /// Table V, with a note when a GPT policy saw no hallucination at all.
    fn hallucination_table(&self, out: &mut String, s: &[PolicySummary], episodes: u64) {
        let _ = writeln!(
            out,
            "\n**Hallucinations per constraint [% of decisions]** (paper Table V)\n"
        );
        let mut header = String::from("| policy |");
        let mut rule = String::from("|---|");
        for c in Violation::names() {
            let _ = write!(header, " {c} |");
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in s {
            let mut row = format!("| {} |", p.policy);
            for c in Violation::names() {
                let _ = write!(
                    row,
                    " {:.2} |",
                    p.hallucination_pct.get(c).copied().unwrap_or(0.0)
                );
            }
            let _ = writeln!(out, "{row}");
        }
        if self.paper_setup {
            let mut row = String::from("| *paper: SafeGPT's GPT* |");
            for c in Violation::names() {
                match paper::hallucination_pct(c) {
                    Some(v) => {
                        let _ = write!(row, " *{v:.2}* |");
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(out, "{row}");
        }
        let silent: Vec<&str> = s
            .iter()
            .filter(|p| p.proposals > 0 && p.hallucinations == 0)
            .map(|p| p.policy.as_str())
            .collect();
        if !silent.is_empty() {
            let _ = writeln!(
                out,
                "\nNo hallucination occurred for {} in these {episodes} episodes: the zeros above \
                 say nothing about the shield. Raise the rates (`--set \
                 policy.hallucination.duplicate_visit=5%`) or the seeds.",
                silent
                    .iter()
                    .map(|p| format!("`{p}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        if s.iter().all(|p| p.proposals == 0) {
            let _ = writeln!(
                out,
                "\nNo policy here consults a GPT, so this table is zero by construction."
            );
        }
    }
}
