//! Running one episode and rendering its results.

use safegpt_engine::report::EpisodeReport;
use safegpt_engine::scenario::{Scenario, ScenarioError};
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_engine::time::SimTime;
use safegpt_policies::{self as policy, PolicyContext, PolicyError};
use std::fmt::Write as _;
use thiserror::Error;

/// Why an episode could not be run.
#[derive(Debug, Error)]
pub enum RunError {
    /// The scenario is invalid.
    #[error("invalid scenario: {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Scenario(Vec<ScenarioError>),
    /// The policy could not be built.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The policy failed during the episode (e.g. a cassette miss or an unreachable server).
    #[error("the episode stopped at t = {at_s:.3} s: {failure}")]
    Failed {
        /// Simulated time of the failure, seconds.
        at_s: f64,
        /// What went wrong: the policy's error, typed (downcast it, e.g. to
        /// `safegpt_llm::LlmError`).
        failure: safegpt_engine::policy::PolicyFailure,
    },
}

/// Runs one episode of `scenario` with the policy it names.
pub fn run_episode(
    scenario: &Scenario,
    options: SimOptions,
    ctx: &PolicyContext,
) -> Result<EpisodeOutcome, RunError> {
    run_episode_until(scenario, options, ctx, None)
}

/// [`run_episode`], ended early at `stop_at` (simulated time) when given: the episode is the
/// same up to then, because the scenario's horizon, which the learned layer reads, is kept
/// (see [`Simulation::stop_at`]). This replays a cassette that covers only the start of an
/// episode.
pub fn run_episode_until(
    scenario: &Scenario,
    options: SimOptions,
    ctx: &PolicyContext,
    stop_at: Option<SimTime>,
) -> Result<EpisodeOutcome, RunError> {
    let mut policy = policy::build(scenario, ctx)?;
    let sim = Simulation::new(scenario, options).map_err(RunError::Scenario)?;
    let outcome = match stop_at {
        Some(until) => sim.stop_at(until, policy.as_mut()),
        None => sim.run_to_end(policy.as_mut()),
    };
    match policy.failure() {
        Some(failure) => Err(RunError::Failed {
            at_s: outcome.report.end_s,
            failure,
        }),
        None => Ok(outcome),
    }
}

/// Runs `scenario` with a trace and renders it with [`snapshot_text`]: the one call a user's
/// snapshot test needs (see `docs/snapshots.md`).
pub fn episode_snapshot(scenario: &Scenario, ctx: &PolicyContext) -> Result<String, RunError> {
    let outcome = run_episode(scenario, SimOptions { trace: true }, ctx)?;
    Ok(snapshot_text(&outcome))
}

/// A stable, review-friendly rendering of an episode for snapshot tests: the report as pretty
/// JSON followed by the trace as JSON lines. Contains nothing that depends on the wall clock.
pub fn snapshot_text(outcome: &EpisodeOutcome) -> String {
    let mut out = serde_json::to_string_pretty(&outcome.report).unwrap_or_default();
    out.push_str("\n--- trace ---\n");
    out.push_str(&safegpt_engine::trace::to_json_lines(&outcome.trace));
    out
}

/// The human table printed by `safegpt run`.
pub fn render_table(r: &EpisodeReport, wall_time_s: Option<f64>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scenario {}  policy {}  seed {}  safegpt-engine {}",
        r.scenario, r.policy, r.seed, r.engine_version
    );
    let _ = writeln!(
        s,
        "{:>5} {:>10} {:>8} {:>10} {:>10} {:>6} {:>5} {:>10} {:>8} {:>6}",
        "drone",
        "energy kWh",
        "used %cap",
        "charged",
        "distance m",
        "deliv",
        "trips",
        "charging s",
        "min SoC%",
        "status"
    );
    for d in &r.drones {
        let status = if d.lost {
            "LOST"
        } else if d.inactive {
            "empty"
        } else {
            "ok"
        };
        let _ = writeln!(
            s,
            "{:>5} {:>10.2} {:>8.1} {:>10.2} {:>10.0} {:>6} {:>5} {:>10.0} {:>8.1} {:>6}",
            d.drone.to_string(),
            d.energy_used_kwh,
            d.energy_used_pct,
            d.charged_kwh,
            d.distance_m,
            d.deliveries,
            d.trips,
            d.charging_s,
            d.min_soc_pct,
            status
        );
    }
    let on_time = r
        .on_time
        .map(|n| format!(", {n} on time"))
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "delivered {}/{}{on_time} ({:.1} %)  makespan {:.1} s  ended at {:.1} s ({})",
        r.delivered,
        r.ordered,
        100.0 * r.success_rate,
        r.makespan_s,
        r.end_s,
        r.end_reason
    );
    let _ = writeln!(
        s,
        "energy {:.2} kWh ({:.1} ± {:.1} % of one battery capacity per drone, over 100 % after recharging; {:.3} kWh per package)  distance {:.0} m ({:.0} m with every trip closed)",
        r.total_energy_kwh,
        r.mean_energy_used_pct,
        r.std_energy_used_pct,
        r.kwh_per_delivery,
        r.total_distance_m,
        r.closed_trip_distance_m
    );
    let l = &r.safety;
    let _ = writeln!(
        s,
        "safety ledger (engine): lost {}  stranded {}  reserve breaches {}  duplicate visits {}  empty-handed {}  no-fly entries {}  invalid {}",
        l.lost,
        l.stranded,
        l.reserve_breaches,
        l.duplicate_visits,
        l.empty_handed_visits,
        l.no_fly_entries,
        l.invalid_actions
    );
    s.push_str(&policy_lines(r));
    let i = &r.incidents;
    let _ = writeln!(
        s,
        "incidents: duplicate {}  no-package {}  invalid {}  lost {}  inactive {}  idle {}/{} (ground/air)",
        i.duplicate_visits,
        i.no_package_visits,
        i.invalid_actions,
        i.lost_drones,
        i.inactive_drones,
        i.ground_idles,
        i.hover_idles
    );
    let _ = write!(
        s,
        "events {}  decisions {}",
        r.events_processed, r.decisions
    );
    if let Some(w) = wall_time_s {
        let _ = write!(s, "  wall {:.3} ms", w * 1e3);
    }
    s.push('\n');
    s
}

/// What the policy itself saw: the GPT's calls, hallucinations by kind, and overrides by
/// layer (empty for a policy without a GPT or a shield).
fn policy_lines(r: &EpisodeReport) -> String {
    let mut s = String::new();
    let stats = match policy::PolicyStats::from_report(&r.policy_stats) {
        Ok(stats) => stats,
        Err(e) => {
            let _ = writeln!(s, "policy statistics: not in this version's format ({e})");
            return s;
        }
    };
    let kinds = |m: &std::collections::BTreeMap<String, u64>| {
        let parts: Vec<String> = m
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(k, n)| format!("{k} {n}"))
            .collect();
        if parts.is_empty() {
            "none".to_string()
        } else {
            parts.join("  ")
        }
    };
    if let Some(tiers) = &stats.tiers {
        let calls: u64 = tiers.values().map(|t| t.calls).sum();
        let malformed: u64 = tiers.values().map(|t| t.malformed).sum();
        let passes: u64 = tiers.values().map(|t| t.passes).sum();
        let _ = write!(
            s,
            "gpt: {calls} calls, {malformed} malformed, {passes} passes"
        );
        if let Some(injected) = stats
            .backend_stats
            .as_ref()
            .and_then(|b| b.get("hallucinations"))
            .and_then(|h| h.as_object())
        {
            let by_kind: std::collections::BTreeMap<String, u64> = injected
                .iter()
                .map(|(k, v)| (k.clone(), v["injected"].as_u64().unwrap_or(0)))
                .collect();
            let _ = write!(s, "; injected by the stand-in: {}", kinds(&by_kind));
        }
        s.push('\n');
    }
    if let Some(shield) = &stats.shield {
        let _ = writeln!(
            s,
            "hallucinations (proposals breaking a rule, of {}): {}",
            shield.proposals,
            kinds(&shield.violations)
        );
        let (rule, critic, actor) = match &stats.overrides {
            Some(o) => (o.rule, o.critic, o.actor),
            None => (shield.overrides, 0, 0),
        };
        let _ = write!(
            s,
            "GPT proposals overridden, by layer: rule {rule}  critic {critic}  actor {actor}"
        );
        if let Some(l) = &stats.learned {
            let _ = write!(
                s,
                "  (in all, the critic replaced the actor's own pick {} times in {} decisions, \
                 {} of them on the cost-to-go G alone)",
                l.critic_overrides, l.decisions, l.critic_overrides_by_future_cost
            );
        }
        s.push('\n');
    } else if let Some(l) = &stats.learned {
        let _ = writeln!(
            s,
            "learned layer: the critic replaced the actor's pick {} times in {} decisions, \
             {} of them on the cost-to-go G alone",
            l.critic_overrides, l.decisions, l.critic_overrides_by_future_cost
        );
    }
    s
}

/// A warning when the episode's learned layer ran on a checkpoint trained on another
/// scenario (which one, and which parts differ) or written in an older format (what it
/// lacks). `None` otherwise.
pub fn checkpoint_warning(report: &EpisodeReport) -> Option<String> {
    let stats = match policy::PolicyStats::from_report(&report.policy_stats) {
        Ok(stats) => stats,
        Err(e) => {
            return Some(format!(
                "warning: the report's policy statistics are not in this version's format ({e}), \
                 so its checkpoint could not be checked"
            ));
        }
    };
    let trained = stats.learned?.checkpoint_trained_on?;
    let mut warnings = Vec::new();
    if !trained.differs.is_empty() {
        warnings.push(format!(
            "warning: the `{}` checkpoint was trained on `{}`, and this scenario differs in its {}; \
             its choices may not carry over (train one with `safegpt train --policy {}`)",
            report.policy,
            trained.scenario,
            trained.differs.join(", "),
            report.policy
        ));
    }
    if let Some(format) = &trained.upgraded_from {
        warnings.push(format!(
            "warning: the `{}` checkpoint is in the older format `{format}`: it was trained \
             without deadlines in its view, and its lateness channel is off (retrain with \
             `safegpt train --policy {}` to use them)",
            report.policy, report.policy
        ));
    }
    (!warnings.is_empty()).then(|| warnings.join("\n"))
}
