//! Liveness: every episode ends, whatever the policy decides. Random scenarios, every policy
//! (and a policy that answers at random), and each hallucination kind at its own rate drawn
//! from 0, 100 % or anywhere between: the episode must finish within a wall-clock watchdog,
//! and its events per drone and simulated step stay under a stated bound.
//!
//! Why the bound holds: a decision that neither flies nor drops costs a step (the engine's
//! progress invariant, `docs/architecture.md`), a flight or a drop takes positive time, and
//! one decision schedules at most a handful of phase events. Before that invariant, a visit
//! to the customer a drone stood at took no time and one instant repeated forever.

use crate::common;
use common::Chaos;

use proptest::prelude::*;
use safegpt_engine::report::EpisodeReport;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_lab::run::run_episode;
use safegpt_llm::synthetic::HallucinationRates;
use safegpt_llm::{BackendKind, LlmConfig};
use safegpt_policies::PolicyContext;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

/// Most events per drone per simulated step of the horizon, plus per customer (arrival,
/// delivery, and the decisions they cause). Measured at most about 4 across these cases.
const EVENTS_PER_DRONE_STEP: f64 = 12.0;
const EVENTS_PER_CUSTOMER: f64 = 12.0;
/// Wall-clock time one episode may take before the test calls it a hang.
const WATCHDOG: Duration = Duration::from_secs(60);

#[derive(Clone, Debug)]
struct Case {
    text: String,
    policy: &'static str,
    rates: HallucinationRates,
    step_s: u32,
    steps: u32,
    drones: u32,
}

fn rate() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(1.0), 0.0f64..=1.0]
}

fn case() -> impl Strategy<Value = Case> {
    let rates = (rate(), rate(), rate(), rate(), rate(), rate());
    let world = (300u32..2000, 1u32..6, 1u32..40, 1u32..4);
    let run = (
        5u32..90,
        1u32..30,
        any::<u64>(),
        prop::sample::select(vec![
            "greedy",
            "classical",
            "planner",
            "gpt_only",
            "gpt_rules",
            "safegpt",
            "rl_only",
            "chaos",
        ]),
    );
    (rates, world, run).prop_map(
        |((dv, bu, ir, si, ma, nf), (side, drones, count, capacity), (steps, step_s, seed, policy))| {
            let text = format!(
                "name = \"live\"\n\
                 world {{\n    bounds = square({side} m)\n    warehouse = (0 m, 0 m)\n}}\n\
                 aircraft a {{\n    preset = paper_table\n    capacity = {capacity}\n}}\n\
                 fleet {{\n    size = {drones}\n    aircraft = a\n}}\n\
                 chargers {{\n    count = 1\n    power = 360 kW\n}}\n\
                 customers {{\n    generate {{\n        count = {count}\n    }}\n    \
                 generate rush {{\n        arrivals = poisson(rate = 3 /min, from = 0 min, until = 2 min)\n    }}\n}}\n\
                 horizon = {steps} steps of {step_s} s\ncadence = {}\nseed = {}\n\
                 policy {{\n    name = {}\n}}\n",
                // Half the cases ask drones in flight at every step as well.
                if seed % 2 == 0 { "every_step" } else { "at_events" },
                seed % 1_000_000,
                if policy == "chaos" { "greedy" } else { policy },
            );
            Case {
                text,
                policy,
                rates: HallucinationRates {
                    duplicate_visit: dv,
                    battery_unsafe: bu,
                    inefficient_route: ir,
                    sector_imbalance: si,
                    malformed: ma,
                    no_fly: nf,
                },
                step_s,
                steps,
                drones,
            }
        },
    )
}

/// Runs the case on another thread; `None` if it outlives the watchdog (a panic there is
/// passed on).
fn run_with_watchdog(c: &Case) -> Option<EpisodeReport> {
    let (tx, rx) = mpsc::channel();
    let c2 = c.clone();
    std::thread::spawn(move || {
        let loaded = safegpt_dsl::load_str("live.scn", &c2.text, &[])
            .unwrap_or_else(|d| panic!("{}\n{}", c2.text, d.render_human()));
        let report = if c2.policy == "chaos" {
            let sim = Simulation::new(&loaded.scenario, SimOptions::default()).unwrap();
            let mut chaos = Chaos::new(loaded.scenario.seed);
            sim.run_to_end(&mut chaos).report
        } else {
            let ctx = PolicyContext {
                llm: LlmConfig {
                    backend: BackendKind::Synthetic,
                    synthetic: c2.rates.clone(),
                    ..LlmConfig::default()
                },
                scenario_dir: PathBuf::new(),
            };
            run_episode(&loaded.scenario, SimOptions::default(), &ctx)
                .unwrap_or_else(|e| panic!("{}\n{e}", c2.text))
                .report
        };
        let _ = tx.send(report);
    });
    match rx.recv_timeout(WATCHDOG) {
        Ok(report) => Some(report),
        Err(mpsc::RecvTimeoutError::Timeout) => None,
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("the episode panicked: {c:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: common::proptest_cases(48), ..ProptestConfig::default() })]

    #[test]
    fn every_episode_ends_and_its_events_stay_bounded(c in case()) {
        let report = run_with_watchdog(&c)
            .unwrap_or_else(|| panic!("no end within {WATCHDOG:?}: {c:?}"));
        prop_assert!(report.end_s <= f64::from(c.steps * c.step_s) + 1e-6, "{c:?}");
        let bound = EVENTS_PER_DRONE_STEP * f64::from(c.drones) * f64::from(c.steps + 1)
            + EVENTS_PER_CUSTOMER * f64::from(report.total_customers);
        prop_assert!(
            (report.events_processed as f64) <= bound,
            "{} events, bound {bound}: {c:?}",
            report.events_processed
        );
    }
}
