//! Deadlines are observable: each customer view carries when it was ordered and when it is
//! due, and the observation gives a drone's slack to reach it. Without a deadline neither
//! exists.

use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};

/// Flies nothing and checks, at every decision, what the observation says of each order.
struct Inspector {
    checked: usize,
}

impl Inspector {
    fn check(&mut self, obs: &Observation<'_>, drone: DroneId) {
        let deadline = obs.deadline();
        let me = obs.drone(drone).unwrap();
        let speed = obs.aircraft(drone).unwrap().speed_m_s();
        for c in obs.waiting() {
            assert!(
                c.ordered_at <= obs.now(),
                "{c:?} is waiting before it was ordered"
            );
            match deadline {
                None => {
                    assert_eq!(c.due, None);
                    assert_eq!(obs.slack_s(drone, c.id), None);
                }
                Some(d) => {
                    assert_eq!(c.due, Some(c.ordered_at + d));
                    // The paper world has no no-fly zone: the leg is the straight line.
                    let leg_s = distance(&me.position, &c.position) / speed;
                    let expected = c.due.unwrap().as_secs_f64() - obs.now().as_secs_f64() - leg_s;
                    let slack = obs.slack_s(drone, c.id).unwrap();
                    assert!((slack - expected).abs() < 1e-6, "{slack} vs {expected}");
                }
            }
            self.checked += 1;
        }
        assert_eq!(obs.slack_s(drone, CustomerId(u32::MAX)), None);
    }
}

impl Policy for Inspector {
    fn name(&self) -> &str {
        "inspector"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        self.check(obs, drone);
        SectorDecision::Idle
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        self.check(obs, drone);
        StopDecision::ReturnToBase
    }
}

fn inspect(deadline_s: Option<f64>) -> usize {
    let mut s = Scenario::paper();
    s.customers.deadline_s = deadline_s;
    let mut p = Inspector { checked: 0 };
    Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut p);
    p.checked
}

#[test]
fn every_waiting_order_shows_its_due_time_and_slack() {
    assert!(inspect(Some(300.0)) > 100, "orders were inspected");
}

#[test]
fn without_a_deadline_no_order_is_due() {
    assert!(inspect(None) > 100);
}

#[test]
fn slack_falls_as_time_passes_and_goes_negative_once_the_order_is_late() {
    let mut s = Scenario::paper();
    s.customers.deadline_s = Some(60.0);
    struct Slack(Vec<f64>);
    impl Policy for Slack {
        fn name(&self) -> &str {
            "slack"
        }
        fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
            if let Some(c) = obs.waiting().find(|c| c.id == CustomerId(0)) {
                self.0.push(obs.slack_s(drone, c.id).unwrap());
            }
            SectorDecision::Idle
        }
        fn next_stop(&mut self, _: &Observation<'_>, _: DroneId) -> StopDecision {
            StopDecision::ReturnToBase
        }
    }
    let mut p = Slack(Vec::new());
    Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut p);
    assert!(p.0.len() > 2, "{:?}", p.0);
    assert!(
        p.0.windows(2).all(|w| w[1] <= w[0]),
        "slack never grows: {:?}",
        p.0
    );
    assert!(p.0[0] > 0.0 && *p.0.last().unwrap() < 0.0, "{:?}", p.0);
}

/// Flies every drone to its sector's nearest waiting order until it is empty: a planner
/// that ignores deadlines, so some deliveries are late and some orders are never served.
struct Nearest;

impl Policy for Nearest {
    fn name(&self) -> &str {
        "nearest"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, _: DroneId) -> SectorDecision {
        (0..obs.sector_count())
            .map(|s| safegpt_engine::ids::SectorId(s as u32))
            .find(|&s| obs.unclaimed_count(s) > 0)
            .map_or(SectorDecision::Idle, SectorDecision::Sector)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let me = obs.drone(drone).unwrap();
        match me
            .sector
            .and_then(|s| obs.nearest_unclaimed(s, &me.position))
        {
            Some((_, c)) if me.packages > 0 => StopDecision::MoveToCustomer(c.id),
            _ => StopDecision::ReturnToBase,
        }
    }
}

/// Lateness recomputed from the trace: for each ordered customer, from its due time to its
/// delivery, or to the episode's end if it was never delivered.
fn lateness_from_trace(outcome: &safegpt_engine::sim::EpisodeOutcome, deadline_s: f64) -> f64 {
    use safegpt_engine::trace::TraceKind;
    use std::collections::BTreeMap;
    let mut ordered = BTreeMap::new();
    let mut delivered = BTreeMap::new();
    for r in &outcome.trace {
        let t = r.t_us as f64 / 1e6;
        match r.kind {
            TraceKind::OrderArrived { customer, .. } => {
                ordered.insert(customer, t);
            }
            TraceKind::Delivered { customer } => {
                delivered.insert(customer, t);
            }
            _ => {}
        }
    }
    let end = outcome.report.end_s;
    ordered
        .iter()
        .map(|(c, at)| (delivered.get(c).copied().unwrap_or(end) - (at + deadline_s)).max(0.0))
        .sum::<f64>()
        / 60.0
}

#[test]
fn lateness_counts_late_deliveries_and_orders_left_waiting_past_their_due_time() {
    let mut s = Scenario::paper();
    s.customers.deadline_s = Some(120.0);
    let outcome = Simulation::new(&s, SimOptions { trace: true })
        .unwrap()
        .run_to_end(&mut Nearest);
    let r = &outcome.report;
    let lateness = r.lateness_min.expect("a deadline gives a lateness");
    let late = r.delivered - r.on_time.unwrap();
    assert!(late > 0, "the nearest-first planner is late somewhere");
    let expected = lateness_from_trace(&outcome, 120.0);
    assert!(expected > 0.0);
    assert!(
        (lateness - expected).abs() < 1e-6 * expected.max(1.0),
        "{lateness} min against {expected} min recomputed from the trace"
    );

    // A fleet that never flies is late by every order's whole overdue time.
    let idle = Simulation::new(&s, SimOptions { trace: true })
        .unwrap()
        .run_to_end(&mut Inspector { checked: 0 });
    assert_eq!(idle.report.delivered, 0);
    let expected = lateness_from_trace(&idle, 120.0);
    assert!((idle.report.lateness_min.unwrap() - expected).abs() < 1e-6 * expected.max(1.0));
    assert!(idle.report.lateness_min.unwrap() > lateness);

    s.customers.deadline_s = None;
    let plain = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut Nearest);
    assert_eq!(plain.report.lateness_min, None);
}
