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
