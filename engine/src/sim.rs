//! The discrete-event simulator: builds an episode from a scenario and runs it.
//!
//! ```text
//! Ready ─assign_sector─▶ TakingOff ─next_stop─▶ FlyingToCustomer ─▶ Dropping ─next_stop─▶ …
//!   ▲                                   │                 Hovering ◀─idle─┘
//!   │                                   └─return─▶ Returning ─▶ Landing ─▶ (queue) Charging ─┘
//! ```
//! Each drone has at most one pending event: the end of its current phase, or the instant its
//! battery runs out during that phase, whichever comes first.
//!
//! Before the first of two or more decisions that fall at one instant, the simulation takes
//! the rest of that instant's events out of the queue into a look-ahead list (kept in exact
//! queue order, with events scheduled meanwhile merged in by class) and announces the due
//! decisions with [`Policy::prepare`]. The look-ahead never changes the order in which events
//! are handled.

mod handlers;

use crate::demand;
use crate::fleet::{Activity, Drone, DroneStats, Phase};
use crate::ids::{CustomerId, DroneId};
use crate::observation::{Observation, SectorCounts};
use crate::policy::{DecisionKind, PendingDecision, Policy, PolicyData};
use crate::queue::EventQueue;
use crate::report::{DroneReport, EpisodeReport, Incidents, SafetyLedger, kwh, mean_std};
use crate::scenario::{EpisodeEnd, Scenario, ScenarioError};
use crate::spatial::ClaimableIndex;
use crate::time::{SimDuration, SimTime};
use crate::trace::{TraceKind, TraceRecord};
use crate::world::{Customer, CustomerStatus, World};
use std::collections::{BTreeSet, VecDeque};

/// Tie-break classes: at one instant, batteries run out first, then orders arrive, then drones
/// act, and the horizon closes the instant last.
pub(crate) mod class {
    pub(crate) const DEPLETION: u8 = 0;
    pub(crate) const ORDER: u8 = 1;
    pub(crate) const DRONE: u8 = 2;
    pub(crate) const STEP: u8 = 3;
    pub(crate) const HORIZON: u8 = 4;
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Event {
    /// The drone is on the ground, charged, and needs a sector.
    Ready(DroneId),
    /// The drone's current phase is complete.
    PhaseDone(DroneId),
    /// The drone's battery ran out during its current phase.
    Depleted(DroneId),
    /// A customer's order appears.
    OrderArrives(CustomerId),
    /// A step boundary under [`crate::scenario::Cadence::EveryStep`]: drones in flight decide.
    Step,
    /// The episode's time is up.
    Horizon,
}

impl Event {
    /// The tie-break class the event was scheduled with.
    fn class(self) -> u8 {
        match self {
            Event::Depleted(_) => class::DEPLETION,
            Event::OrderArrives(_) => class::ORDER,
            Event::Ready(_) | Event::PhaseDone(_) => class::DRONE,
            Event::Step => class::STEP,
            Event::Horizon => class::HORIZON,
        }
    }

    /// The decision this event leads to straight away, given the drones' current activities:
    /// a ready drone picks a sector; a drone done taking off or hovering picks its next stop.
    /// Events that first change the world (a drop, an arrival) are not counted.
    fn immediate_decision(self, drones: &[Drone]) -> Option<PendingDecision> {
        let (drone, kind) = match self {
            Event::Ready(d) => (d, DecisionKind::Sector),
            Event::PhaseDone(d) => (d, DecisionKind::Stop),
            _ => return None,
        };
        let activity = drones.get(drone.index())?.activity;
        let due = match kind {
            DecisionKind::Sector => matches!(activity, Activity::Ready | Activity::GroundIdle),
            DecisionKind::Stop => matches!(activity, Activity::TakingOff | Activity::Hovering),
        };
        due.then_some(PendingDecision { drone, kind })
    }
}

/// An event of the current instant taken out of the queue ahead of its turn.
#[derive(Clone, Copy, Debug)]
struct Ahead {
    event: Event,
    /// Already announced to the policy by [`Policy::prepare`].
    announced: bool,
}

/// Options that change what is recorded, never what happens.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimOptions {
    /// Keep the full event trace.
    pub trace: bool,
}

/// What a finished episode produced.
#[derive(Clone, Debug)]
pub struct EpisodeOutcome {
    /// The metrics.
    pub report: EpisodeReport,
    /// The event trace, if [`SimOptions::trace`] was set.
    pub trace: Vec<TraceRecord>,
    /// The policy's statistics as it typed them ([`Policy::episode_stats`]); the report holds
    /// the same as JSON (`report.policy_stats`).
    pub policy_stats: Option<PolicyData>,
}

/// One episode in progress.
pub struct Simulation {
    pub(crate) scenario_name: String,
    pub(crate) seed: u64,
    pub(crate) world: World,
    pub(crate) drones: Vec<Drone>,
    pub(crate) customers: Vec<Customer>,
    /// Every customer of each sector, in id order.
    pub(crate) by_sector: Vec<Vec<CustomerId>>,
    /// The waiting (ordered, undelivered) customers of each sector.
    pub(crate) waiting_by_sector: Vec<BTreeSet<CustomerId>>,
    /// The claimable (waiting, unclaimed) customers of each sector, for nearest queries.
    pub(crate) claimable: ClaimableIndex,
    pub(crate) unsectored: Vec<CustomerId>,
    pub(crate) counts: Vec<SectorCounts>,
    pub(crate) queue: EventQueue<Event>,
    pub(crate) free_chargers: u32,
    pub(crate) charger_queue: VecDeque<DroneId>,
    pub(crate) charger_power_w: f64,
    pub(crate) now: SimTime,
    pub(crate) end: SimTime,
    /// What ends the episode once every customer is served.
    pub(crate) episode_end: EpisodeEnd,
    pub(crate) finished: Option<&'static str>,
    pub(crate) ordered: u32,
    pub(crate) served: u32,
    /// Deliveries made after their order's deadline.
    pub(crate) late: u32,
    /// Seconds past their deadlines of the orders delivered late, summed.
    pub(crate) late_delivered_s: f64,
    /// Seconds an order may wait for its delivery, if the plan sets a deadline.
    pub(crate) deadline: Option<SimDuration>,
    pub(crate) last_delivery: SimTime,
    pub(crate) events_processed: u64,
    pub(crate) decisions: u64,
    pub(crate) incidents: Incidents,
    /// Reserve breaches and no-fly entries measured on what was flown (the rest of the
    /// safety ledger comes from `incidents` and the drones at the end).
    pub(crate) safety: SafetyLedger,
    pub(crate) trace: Option<Vec<TraceRecord>>,
    start_battery_j: Vec<f64>,
    /// Events of the instant `now` already taken from the queue, in the queue's order.
    lookahead: VecDeque<Ahead>,
}

impl Simulation {
    /// Validates `scenario` and builds its episode at time zero.
    pub fn new(scenario: &Scenario, options: SimOptions) -> Result<Simulation, Vec<ScenarioError>> {
        scenario.validate()?;
        let world = World::new(scenario);
        let seeds = demand::generate(scenario);
        let customers: Vec<Customer> = seeds
            .into_iter()
            .enumerate()
            .map(|(i, s)| Customer::new(CustomerId(i as u32), s, &world.spec))
            .collect();
        let mut by_sector = vec![Vec::new(); world.sector_count()];
        let mut unsectored = Vec::new();
        for c in &customers {
            match c.sector {
                Some(s) => by_sector[s.index()].push(c.id),
                None => unsectored.push(c.id),
            }
        }
        let claimable = ClaimableIndex::new(&customers, world.sector_count());
        let mut drones = Vec::new();
        for group in &scenario.fleet {
            let model = &world.aircraft[group.aircraft];
            for _ in 0..group.count {
                let battery = model.spec.battery.initial_fraction * model.capacity_j();
                drones.push(Drone {
                    id: DroneId(drones.len() as u32),
                    aircraft: group.aircraft,
                    activity: Activity::Ready,
                    battery_j: battery,
                    packages: 0,
                    sector: None,
                    target: None,
                    stats: DroneStats {
                        min_battery_j: battery,
                        ..DroneStats::default()
                    },
                    phase: Phase::still(SimTime::ZERO, world.warehouse()),
                    pending: None,
                    queued_since: SimTime::ZERO,
                    breach_counted: false,
                });
            }
        }
        let end = SimTime::ZERO + SimDuration::from_secs_f64(scenario.horizon.duration_s);
        let mut sim = Simulation {
            scenario_name: scenario.name.clone(),
            seed: scenario.seed,
            counts: vec![SectorCounts::default(); world.sector_count()],
            start_battery_j: drones.iter().map(|d| d.battery_j).collect(),
            world,
            queue: EventQueue::with_capacity(drones.len() + 16),
            free_chargers: scenario.chargers.count,
            charger_queue: VecDeque::new(),
            charger_power_w: scenario.chargers.power_w,
            drones,
            customers,
            waiting_by_sector: vec![BTreeSet::new(); by_sector.len()],
            by_sector,
            claimable,
            unsectored,
            now: SimTime::ZERO,
            end,
            episode_end: scenario.horizon.end,
            finished: None,
            ordered: 0,
            served: 0,
            late: 0,
            late_delivered_s: 0.0,
            deadline: scenario
                .customers
                .deadline_s
                .map(SimDuration::from_secs_f64),
            last_delivery: SimTime::ZERO,
            events_processed: 0,
            decisions: 0,
            incidents: Incidents::default(),
            safety: SafetyLedger::default(),
            trace: options.trace.then(Vec::new),
            lookahead: VecDeque::new(),
        };
        for i in 0..sim.customers.len() {
            let c = &sim.customers[i];
            if c.arrival == SimTime::ZERO {
                sim.order_arrives(c.id);
            } else if c.arrival < end {
                sim.queue
                    .schedule(c.arrival, class::ORDER, Event::OrderArrives(c.id));
            }
        }
        for i in 0..sim.drones.len() {
            sim.queue
                .schedule(SimTime::ZERO, class::DRONE, Event::Ready(DroneId(i as u32)));
        }
        sim.queue.schedule(end, class::HORIZON, Event::Horizon);
        if scenario.horizon.cadence == crate::scenario::Cadence::EveryStep {
            let first = SimTime::ZERO + SimDuration::from_secs_f64(sim.world.step_s);
            if first < end {
                sim.queue.schedule(first, class::STEP, Event::Step);
            }
        }
        sim.check_all_served();
        Ok(sim)
    }

    /// Current simulated time.
    pub fn now(&self) -> SimTime {
        self.now
    }

    /// The view a policy would get now.
    pub fn observation(&self) -> Observation<'_> {
        Observation {
            now: self.now,
            world: &self.world,
            drones: &self.drones,
            customers: &self.customers,
            by_sector: &self.by_sector,
            waiting_by_sector: &self.waiting_by_sector,
            claimable: &self.claimable,
            counts: &self.counts,
            unsectored: &self.unsectored,
            incidents: &self.incidents,
            flown: &self.safety,
            deadline: self.deadline,
            late_delivered_s: self.late_delivered_s,
        }
    }

    /// Recomputes every incrementally kept index (per-sector counts and drone loads, waiting
    /// sets, the claimable-customer trees) from the drones and customers, and describes the
    /// first mismatch. For tests; costs a pass over everything.
    #[doc(hidden)]
    pub fn verify_indexes(&self) -> Result<(), String> {
        let mut counts = vec![SectorCounts::default(); self.counts.len()];
        let mut waiting = vec![BTreeSet::new(); self.counts.len()];
        for c in &self.customers {
            if let (Some(s), true) = (c.sector, c.is_waiting()) {
                counts[s.index()].waiting += 1;
                waiting[s.index()].insert(c.id);
                if c.claimed_by.is_none() {
                    counts[s.index()].unclaimed += 1;
                }
            }
            let claimable = c.sector.is_some() && c.is_waiting() && c.claimed_by.is_none();
            if self.claimable.is_live(c.id) != claimable {
                return Err(format!(
                    "customer {}: claimable {claimable} but not so in the tree",
                    c.id
                ));
            }
        }
        for d in &self.drones {
            if let (Some(s), false) = (d.sector, d.activity.out_of_service()) {
                counts[s.index()].drones += 1;
                counts[s.index()].packages += d.packages;
                counts[s.index()].targets += u32::from(d.target.is_some());
            }
        }
        for (i, (kept, fresh)) in self.counts.iter().zip(&counts).enumerate() {
            if kept != fresh {
                return Err(format!("sector {i}: kept {kept:?}, recomputed {fresh:?}"));
            }
            if self.waiting_by_sector[i] != waiting[i] {
                return Err(format!("sector {i}: waiting set differs"));
            }
            let live = self.claimable.live_count(crate::ids::SectorId(i as u32));
            if live != fresh.unclaimed {
                return Err(format!(
                    "sector {i}: {live} claimable in the tree, {} unclaimed",
                    fresh.unclaimed
                ));
            }
        }
        Ok(())
    }

    /// Processes the next event; returns `false` once the episode is over.
    pub fn step(&mut self, policy: &mut dyn Policy) -> bool {
        if self.finished.is_some() {
            return false;
        }
        let Some((t, event, announced)) = self.next_event() else {
            self.finish(self.now, "horizon");
            return false;
        };
        debug_assert!(t >= self.now, "time went back");
        self.now = t;
        self.events_processed += 1;
        if !announced {
            if let Some(first) = event.immediate_decision(&self.drones) {
                self.announce(first, policy);
            }
        }
        match event {
            Event::Ready(d) => self.on_ready(d, policy),
            Event::PhaseDone(d) => self.on_phase_done(d, policy),
            Event::Depleted(d) => self.on_depleted(d),
            Event::OrderArrives(c) => self.order_arrives(c),
            Event::Step => self.on_step(policy),
            Event::Horizon => self.finish(t, "horizon"),
        }
        self.finished.is_none()
    }

    /// Runs until the next event would be later than `until` (or the episode ends).
    pub fn run_until(&mut self, until: SimTime, policy: &mut dyn Policy) {
        while self.finished.is_none() && self.peek_time().is_some_and(|t| t <= until) {
            self.step(policy);
        }
    }

    /// The time of the next event, looked-ahead or queued.
    fn peek_time(&mut self) -> Option<SimTime> {
        if self.lookahead.is_empty() {
            self.queue.peek_time()
        } else {
            Some(self.now)
        }
    }

    /// Takes the next event in `(time, class, sequence)` order, with whether it was announced.
    fn next_event(&mut self) -> Option<(SimTime, Event, bool)> {
        if self.lookahead.is_empty() {
            return self.queue.pop().map(|(t, e)| (t, e, false));
        }
        self.absorb_instant();
        let ahead = self.lookahead.pop_front()?;
        Some((self.now, ahead.event, ahead.announced))
    }

    /// Moves every queued event of the instant `now` into the look-ahead list, keeping queue
    /// order: an event scheduled after the list was filled has a later sequence number than
    /// everything in it, so it goes right after the listed events of its class or a lower one.
    fn absorb_instant(&mut self) {
        while self.queue.peek_time() == Some(self.now) {
            let Some((_, event)) = self.queue.pop() else {
                break;
            };
            let class = event.class();
            // The list is sorted by class, so when its last event's class is not higher
            // (the usual case) the search would end at the back anyway.
            let at = match self.lookahead.back() {
                Some(last) if last.event.class() > class => self
                    .lookahead
                    .iter()
                    .position(|a| a.event.class() > class)
                    .unwrap_or(self.lookahead.len()),
                _ => self.lookahead.len(),
            };
            self.lookahead.insert(
                at,
                Ahead {
                    event,
                    announced: false,
                },
            );
        }
    }

    /// `first` is due now: announces it with every other decision due at this instant, if
    /// there are any (see [`Policy::prepare`]).
    fn announce(&mut self, first: PendingDecision, policy: &mut dyn Policy) {
        self.absorb_instant();
        let drones = &self.drones;
        if !self
            .lookahead
            .iter()
            .any(|a| a.event.immediate_decision(drones).is_some())
        {
            return;
        }
        let mut pending = vec![first];
        for a in self.lookahead.iter_mut() {
            if let Some(p) = a.event.immediate_decision(drones) {
                a.announced = true;
                pending.push(p);
            }
        }
        policy.prepare(&self.observation(), &pending);
    }

    /// Runs the episode to its end and returns its report and trace.
    ///
    /// Stops early, with the episode unfinished, if the policy reports a
    /// [`Policy::failure`]; check it before trusting the outcome.
    pub fn run_to_end(mut self, policy: &mut dyn Policy) -> EpisodeOutcome {
        while self.step(policy) {
            if policy.failure().is_some() {
                break;
            }
        }
        self.conclude(policy)
    }

    /// Runs the episode up to `until` and ends it there with the reason `"stopped"`, as if
    /// it were interrupted: drones in the middle of a leg are settled at `until`, as at the
    /// horizon. Nothing before `until` differs from [`Simulation::run_to_end`], because the
    /// horizon (which policies may read) stays the scenario's. An episode that ends earlier
    /// ends as it would anyway.
    ///
    /// Used to replay a cassette that covers only the start of an episode.
    pub fn stop_at(mut self, until: SimTime, policy: &mut dyn Policy) -> EpisodeOutcome {
        while self.finished.is_none()
            && policy.failure().is_none()
            && self.peek_time().is_some_and(|t| t <= until)
        {
            self.step(policy);
        }
        if policy.failure().is_none() && self.finished.is_none() {
            self.finish(until.max(self.now), "stopped");
        }
        self.conclude(policy)
    }

    /// Tells the policy the episode is over and builds the outcome with its statistics.
    fn conclude(self, policy: &mut dyn Policy) -> EpisodeOutcome {
        policy.episode_end();
        let stats = policy.episode_stats();
        let mut outcome = self.outcome(policy.name());
        outcome.report.policy_stats = stats
            .as_ref()
            .map_or(serde_json::Value::Null, PolicyData::to_json);
        outcome.policy_stats = stats;
        outcome
    }

    pub(crate) fn record(&mut self, drone: Option<DroneId>, kind: TraceKind) {
        if let Some(trace) = &mut self.trace {
            let battery_j = drone.map(|d| self.drones[d.index()].battery_at(self.now));
            trace.push(TraceRecord {
                t_us: self.now.0,
                drone,
                kind,
                battery_j,
            });
        }
    }

    pub(crate) fn order_arrives(&mut self, c: CustomerId) {
        let cust = &mut self.customers[c.index()];
        if cust.status != CustomerStatus::Future {
            return;
        }
        cust.status = CustomerStatus::Waiting;
        if let Some(s) = cust.sector {
            self.counts[s.index()].waiting += 1;
            self.waiting_by_sector[s.index()].insert(c);
            // A customer can only be claimed once waiting, so this one is unclaimed.
            self.counts[s.index()].unclaimed += 1;
            self.claimable.set_live(c, true);
        }
        self.ordered += 1;
        self.record(None, TraceKind::OrderArrived { customer: c });
    }

    /// Ends the episode if every customer is served and, under [`EpisodeEnd::AllHome`],
    /// no drone is in the air. Called after each delivery, landing and loss.
    pub(crate) fn check_all_served(&mut self) {
        if self.finished.is_some() || (self.served as usize) < self.customers.len() {
            return;
        }
        match self.episode_end {
            EpisodeEnd::LastDelivery => self.finish(self.now, "all_served"),
            EpisodeEnd::AllHome => {
                if self.drones.iter().all(|d| !d.activity.airborne()) {
                    self.finish(self.now, "all_home");
                }
            }
        }
    }

    /// The fleet's distance with every trip closed, metres: what was flown, plus, for each
    /// drone still in the air at the end (and not lost), the rest of its current leg and the
    /// way from there back to the warehouse.
    fn closed_trip_distance_m(&self) -> f64 {
        let home = self.world.warehouse();
        self.drones
            .iter()
            .map(|d| {
                let mut m = d.stats.distance_m;
                if d.activity.airborne() {
                    m += d.phase.distance_m;
                    if d.activity != Activity::Returning {
                        let end = d.phase.way.end();
                        m += self
                            .world
                            .reachable_leg_m(&end, &home)
                            .unwrap_or_else(|| crate::geometry::distance(&end, &home));
                    }
                }
                m
            })
            .sum()
    }

    fn finish(&mut self, t: SimTime, reason: &'static str) {
        if self.finished.is_some() {
            return;
        }
        self.now = t;
        for i in 0..self.drones.len() {
            self.settle(DroneId(i as u32), t);
        }
        self.finished = Some(reason);
        self.record(
            None,
            TraceKind::EpisodeEnd {
                reason: reason.to_string(),
            },
        );
    }

    /// The safety ledger at the end of the episode.
    fn ledger(&self) -> SafetyLedger {
        let stranded = self
            .drones
            .iter()
            .filter(|d| {
                let model = &self.world.aircraft[d.aircraft];
                let grounded = matches!(d.activity, Activity::Ready | Activity::GroundIdle);
                d.activity == Activity::Inactive
                    || (grounded
                        && d.battery_j < model.takeoff_energy_j() + model.landing_energy_j())
            })
            .count() as u32;
        SafetyLedger {
            lost: self.incidents.lost_drones,
            stranded,
            reserve_breaches: self.safety.reserve_breaches,
            duplicate_visits: self.incidents.duplicate_visits,
            empty_handed_visits: self.incidents.no_package_visits,
            no_fly_entries: self.safety.no_fly_entries,
            invalid_actions: self.incidents.invalid_actions,
        }
    }

    fn outcome(mut self, policy: &str) -> EpisodeOutcome {
        if self.finished.is_none() {
            self.finish(self.now, "horizon");
        }
        let drones: Vec<DroneReport> = self
            .drones
            .iter()
            .map(|d| {
                let cap = self.world.aircraft[d.aircraft].capacity_j();
                let s = &d.stats;
                DroneReport {
                    drone: d.id,
                    energy_used_kwh: kwh(s.consumed_j),
                    energy_used_pct: 100.0 * s.consumed_j / cap,
                    charged_kwh: kwh(s.charged_j),
                    start_kwh: kwh(self.start_battery_j[d.id.index()]),
                    end_kwh: kwh(d.battery_j),
                    min_soc_pct: 100.0 * s.min_battery_j / cap,
                    distance_m: s.distance_m,
                    deliveries: s.deliveries,
                    trips: s.trips,
                    charging_s: s.charging_s,
                    charger_wait_s: s.charger_wait_s,
                    lost: d.activity == Activity::Lost,
                    inactive: d.activity == Activity::Inactive,
                }
            })
            .collect();
        let safety = self.ledger();
        let pct: Vec<f64> = drones.iter().map(|d| d.energy_used_pct).collect();
        let (mean_pct, std_pct) = mean_std(&pct);
        let total_energy_kwh: f64 = drones.iter().map(|d| d.energy_used_kwh).sum();
        let report = EpisodeReport {
            scenario: self.scenario_name.clone(),
            policy: policy.to_string(),
            seed: self.seed,
            engine_version: env!("CARGO_PKG_VERSION").to_string(),
            delivered: self.served,
            ordered: self.ordered,
            total_customers: self.customers.len() as u32,
            success_rate: if self.ordered == 0 {
                1.0
            } else {
                (self.served - self.late) as f64 / self.ordered as f64
            },
            on_time: self.deadline.map(|_| self.served - self.late),
            lateness_min: self
                .deadline
                .map(|_| self.observation().lateness_so_far_s() / 60.0),
            makespan_s: self.last_delivery.as_secs_f64(),
            end_s: self.now.as_secs_f64(),
            end_reason: self.finished.unwrap_or("horizon").to_string(),
            events_processed: self.events_processed,
            decisions: self.decisions,
            total_energy_kwh,
            total_distance_m: drones.iter().map(|d| d.distance_m).sum(),
            closed_trip_distance_m: self.closed_trip_distance_m(),
            kwh_per_delivery: if self.served == 0 {
                0.0
            } else {
                total_energy_kwh / self.served as f64
            },
            mean_energy_used_pct: mean_pct,
            std_energy_used_pct: std_pct,
            incidents: self.incidents.clone(),
            safety,
            policy_stats: serde_json::Value::Null,
            drones,
        };
        EpisodeOutcome {
            report,
            trace: self.trace.take().unwrap_or_default(),
            policy_stats: None,
        }
    }
}
