//! What each event does to the world.

use super::{Event, Simulation, class};
use crate::fleet::{Activity, Drone, Phase};
use crate::geometry::{Point, Polyline};
use crate::ids::{CustomerId, DroneId, SectorId};
use crate::policy::{Policy, SectorDecision, StopDecision};
use crate::time::{SimDuration, SimTime};
use crate::trace::{InvalidReason, TraceKind};
use crate::world::{CustomerStatus, Leg};

/// Charging needs below this many joules are skipped.
const NEGLIGIBLE_CHARGE_J: f64 = 1e-6;

/// A battery this many joules below the reserve counts as a breach (rounding aside).
const RESERVE_TOLERANCE_J: f64 = 1e-6;

impl Simulation {
    /// Brings the drone's battery, distance and position up to `t`, shortening its phase.
    pub(crate) fn settle(&mut self, d: DroneId, t: SimTime) {
        let drone = &mut self.drones[d.index()];
        let phase = &drone.phase;
        if t <= phase.start {
            return;
        }
        let f = phase.fraction_at(t);
        let energy = phase.energy_j * f;
        if energy >= 0.0 {
            drone.stats.consumed_j += energy;
        } else {
            drone.stats.charged_j -= energy;
        }
        drone.battery_j -= energy;
        if drone.battery_j < 0.0 {
            drone.stats.consumed_j += drone.battery_j;
            drone.battery_j = 0.0;
        }
        drone.stats.min_battery_j = drone.stats.min_battery_j.min(drone.battery_j);
        let phase = drone.phase.clone();
        let reserve_j = self.world.aircraft[drone.aircraft].reserve_j();
        if energy > 0.0
            && !drone.breach_counted
            && drone.battery_j < reserve_j - RESERVE_TOLERANCE_J
        {
            drone.breach_counted = true;
            self.safety.reserve_breaches += 1;
        }
        drone.stats.distance_m += phase.distance_m * f;
        if drone.activity == Activity::Charging {
            drone.stats.charging_s += (t - phase.start).as_secs_f64();
        }
        drone.phase = Phase {
            start: t,
            end: phase.end.max(t),
            energy_j: phase.energy_j - energy,
            distance_m: phase.distance_m * (1.0 - f),
            way: phase.way.remaining_after(f),
        };
    }

    /// Starts a phase for `d` now that moves in a straight line from where it is to `to`.
    fn start_phase(
        &mut self,
        d: DroneId,
        activity: Activity,
        duration_s: f64,
        energy_j: f64,
        distance_m: f64,
        to: Point,
    ) {
        let from = self.drones[d.index()].position_at(self.now);
        let way = Polyline::straight(from, to);
        self.start_phase_along(d, activity, duration_s, energy_j, distance_m, way);
    }

    /// Starts a phase for `d` now along `way`. A phase that draws more than the battery holds
    /// ends in a depletion event instead of completing.
    fn start_phase_along(
        &mut self,
        d: DroneId,
        activity: Activity,
        duration_s: f64,
        energy_j: f64,
        distance_m: f64,
        way: Polyline,
    ) {
        let now = self.now;
        let drone = &mut self.drones[d.index()];
        let duration = SimDuration::from_secs_f64(duration_s);
        drone.activity = activity;
        drone.breach_counted = false;
        drone.phase = Phase {
            start: now,
            end: now + duration,
            energy_j,
            distance_m,
            way,
        };
        let handle = if energy_j > drone.battery_j {
            let fraction = (drone.battery_j / energy_j).clamp(0.0, 1.0);
            let at = now + duration.fraction_floor(fraction);
            self.queue
                .schedule(at, class::DEPLETION, Event::Depleted(d))
        } else {
            self.queue
                .schedule(now + duration, class::DRONE, Event::PhaseDone(d))
        };
        self.drones[d.index()].pending = Some(handle);
    }

    fn hold_still(&mut self, d: DroneId, activity: Activity) {
        let now = self.now;
        let drone = &mut self.drones[d.index()];
        let at = drone.position_at(now);
        drone.activity = activity;
        drone.phase = Phase::still(now, at);
        drone.pending = None;
    }

    pub(crate) fn on_ready(&mut self, d: DroneId, policy: &mut dyn Policy) {
        let activity = self.drones[d.index()].activity;
        if !matches!(activity, Activity::Ready | Activity::GroundIdle) {
            return;
        }
        self.decisions += 1;
        let decision = policy.assign_sector(&self.observation(), d);
        if self.trace.is_some() {
            let note = policy.decision_note().map(|n| n.to_json());
            self.record(Some(d), TraceKind::SectorDecision { decision, note });
        }
        match decision {
            SectorDecision::Sector(s) if s.index() < self.world.sector_count() => {
                self.take_off(d, s)
            }
            SectorDecision::Sector(_) => {
                self.incidents.invalid_actions += 1;
                self.record(
                    Some(d),
                    TraceKind::InvalidAction {
                        reason: InvalidReason::UnknownSector,
                    },
                );
                self.ground_idle(d);
            }
            SectorDecision::Idle => {
                self.incidents.ground_idles += 1;
                self.ground_idle(d);
            }
        }
    }

    /// Stays on the ground for a step; a drone that is not full charges instead (taking a
    /// charger if one is free, queueing otherwise) and is asked again when it is done.
    fn ground_idle(&mut self, d: DroneId) {
        if self.charge_needed_j(d) > NEGLIGIBLE_CHARGE_J {
            self.request_charger(d);
            return;
        }
        self.hold_still(d, Activity::GroundIdle);
        self.record(Some(d), TraceKind::GroundIdle);
        let at = self.now + SimDuration::from_secs_f64(self.world.step_s);
        let handle = self.queue.schedule(at, class::DRONE, Event::Ready(d));
        self.drones[d.index()].pending = Some(handle);
    }

    fn take_off(&mut self, d: DroneId, sector: SectorId) {
        let model = &self.world.aircraft[self.drones[d.index()].aircraft];
        let (packages, takeoff_s, energy) = (
            model.spec.capacity_packages,
            model.spec.phases.takeoff_s,
            model.takeoff_energy_j(),
        );
        self.update_drone(d, |drone| {
            drone.sector = Some(sector);
            drone.packages = packages;
            drone.stats.trips += 1;
        });
        self.record(Some(d), TraceKind::TakeOff { sector, packages });
        let at = self.world.warehouse();
        self.start_phase(d, Activity::TakingOff, takeoff_s, energy, 0.0, at);
    }

    pub(crate) fn on_phase_done(&mut self, d: DroneId, policy: &mut dyn Policy) {
        self.drones[d.index()].pending = None;
        self.settle(d, self.now);
        match self.drones[d.index()].activity {
            Activity::TakingOff | Activity::Hovering => self.next_stop(d, policy),
            Activity::FlyingToCustomer(c) => self.arrive_at_customer(d, c),
            Activity::Dropping(c) => {
                self.complete_drop(d, c);
                if self.finished.is_none() {
                    self.next_stop(d, policy);
                }
            }
            Activity::Returning => {
                let model = &self.world.aircraft[self.drones[d.index()].aircraft];
                let (landing_s, energy) = (model.spec.phases.landing_s, model.landing_energy_j());
                let at = self.world.warehouse();
                self.start_phase(d, Activity::Landing, landing_s, energy, 0.0, at);
            }
            Activity::Landing => self.land(d),
            Activity::Charging => self.charge_done(d),
            _ => {}
        }
    }

    /// A step boundary under [`crate::scenario::Cadence::EveryStep`]: every drone flying to a
    /// customer or home, and not arriving at this very instant, decides again from where it
    /// is. The leg flown so far is settled (energy, distance, position on its polyline), its
    /// claim released, and the drone holds still while the policy answers; the same stop
    /// again re-plans the rest of the way from there.
    pub(crate) fn on_step(&mut self, policy: &mut dyn Policy) {
        let step = SimDuration::from_secs_f64(self.world.step_s);
        if self.now + step < self.end {
            self.queue
                .schedule(self.now + step, class::STEP, Event::Step);
        }
        for i in 0..self.drones.len() {
            if self.finished.is_some() {
                return;
            }
            let d = DroneId(i as u32);
            let drone = &self.drones[i];
            let en_route = matches!(
                drone.activity,
                Activity::FlyingToCustomer(_) | Activity::Returning
            );
            if !en_route || drone.phase.end <= self.now {
                continue;
            }
            if let Some(h) = self.drones[i].pending.take() {
                self.queue.cancel(h);
            }
            self.settle(d, self.now);
            if let Activity::FlyingToCustomer(c) = self.drones[i].activity {
                self.release_claim(d, c);
                self.update_drone(d, |drone| drone.target = None);
            }
            self.hold_still(d, Activity::Hovering);
            self.next_stop(d, policy);
        }
    }

    fn next_stop(&mut self, d: DroneId, policy: &mut dyn Policy) {
        self.decisions += 1;
        let decision = policy.next_stop(&self.observation(), d);
        if self.trace.is_some() {
            let note = policy.decision_note().map(|n| n.to_json());
            self.record(Some(d), TraceKind::StopDecision { decision, note });
        }
        match decision {
            StopDecision::MoveToCustomer(c) => {
                let from = self.drones[d.index()].position_at(self.now);
                let leg = match self.customers.get(c.index()) {
                    None => Err(InvalidReason::UnknownCustomer),
                    Some(cust) if cust.status == CustomerStatus::Future => {
                        Err(InvalidReason::NotYetOrdered)
                    }
                    Some(cust) => self
                        .world
                        .leg(&from, &cust.position)
                        .ok_or(InvalidReason::Unreachable),
                };
                match leg {
                    Err(reason) => {
                        self.incidents.invalid_actions += 1;
                        self.record(Some(d), TraceKind::InvalidAction { reason });
                        self.hover_idle(d);
                    }
                    Ok(leg) => self.fly_to_customer(d, c, leg),
                }
            }
            StopDecision::ReturnToBase => {
                let from = self.drones[d.index()].position_at(self.now);
                let home = self.world.warehouse();
                // Every flown leg was reachable, so home is; a straight line is the last
                // resort, and the ledger counts its entries.
                let leg = self.world.leg(&from, &home).unwrap_or_else(|| Leg {
                    way: Polyline::straight(from, home),
                    length_m: crate::geometry::distance(&from, &home),
                });
                self.update_drone(d, |drone| drone.target = None);
                let distance_m = leg.length_m;
                self.record(Some(d), TraceKind::ReturnHome { distance_m });
                self.fly(d, Activity::Returning, leg);
            }
            StopDecision::Idle => {
                self.incidents.hover_idles += 1;
                self.hover_idle(d);
            }
        }
    }

    /// Flies `leg`; the ledger counts every piece of it that enters a zone.
    fn fly(&mut self, d: DroneId, activity: Activity, leg: Leg) {
        self.safety.no_fly_entries += self.world.zone_entries(&leg.way);
        let model = &self.world.aircraft[self.drones[d.index()].aircraft];
        let distance_m = leg.length_m;
        let (time_s, energy) = (model.leg_time_s(distance_m), model.leg_energy_j(distance_m));
        self.start_phase_along(d, activity, time_s, energy, distance_m, leg.way);
    }

    fn hover_idle(&mut self, d: DroneId) {
        self.record(Some(d), TraceKind::HoverIdle);
        self.hover_step(d);
    }

    /// One decision step of hovering in place; the next decision comes when it ends. Every
    /// decision that neither flies nor drops costs one, so simulated time always advances.
    fn hover_step(&mut self, d: DroneId) {
        let model = &self.world.aircraft[self.drones[d.index()].aircraft];
        let step = self.world.step_s;
        let energy = model.hover_energy_j(step);
        let at = self.drones[d.index()].position_at(self.now);
        self.start_phase(d, Activity::Hovering, step, energy, 0.0, at);
    }

    fn fly_to_customer(&mut self, d: DroneId, c: CustomerId, leg: Leg) {
        let cust = &mut self.customers[c.index()];
        if cust.is_waiting() && cust.claimed_by.is_none() {
            cust.claimed_by = Some(d);
            if let Some(s) = cust.sector {
                self.counts[s.index()].unclaimed -= 1;
                self.claimable.set_live(c, false);
            }
        }
        self.update_drone(d, |drone| drone.target = Some(c));
        self.record(
            Some(d),
            TraceKind::Depart {
                customer: c,
                distance_m: leg.length_m,
            },
        );
        self.fly(d, Activity::FlyingToCustomer(c), leg);
    }

    fn release_claim(&mut self, d: DroneId, c: CustomerId) {
        let cust = &mut self.customers[c.index()];
        if cust.claimed_by == Some(d) {
            cust.claimed_by = None;
            if let (true, Some(s)) = (cust.is_waiting(), cust.sector) {
                self.counts[s.index()].unclaimed += 1;
                self.claimable.set_live(c, true);
            }
        }
    }

    /// A visit that delivers nothing costs a hover step before the next decision (a visit to
    /// the customer the drone is already over takes no flight, so without it the same instant
    /// could repeat forever).
    fn wasted_visit(&mut self, d: DroneId, c: CustomerId) {
        self.release_claim(d, c);
        self.update_drone(d, |drone| drone.target = None);
        self.hover_step(d);
    }

    fn arrive_at_customer(&mut self, d: DroneId, c: CustomerId) {
        if self.customers[c.index()].is_served() {
            self.incidents.duplicate_visits += 1;
            self.record(Some(d), TraceKind::DuplicateVisit { customer: c });
            self.wasted_visit(d, c);
        } else if self.drones[d.index()].packages == 0 {
            self.incidents.no_package_visits += 1;
            self.record(Some(d), TraceKind::NoPackage { customer: c });
            self.wasted_visit(d, c);
        } else {
            let model = &self.world.aircraft[self.drones[d.index()].aircraft];
            let (drop_s, energy) = (model.spec.phases.drop_s, model.drop_energy_j());
            let at = self.customers[c.index()].position;
            self.start_phase(d, Activity::Dropping(c), drop_s, energy, 0.0, at);
        }
    }

    fn complete_drop(&mut self, d: DroneId, c: CustomerId) {
        self.update_drone(d, |drone| drone.target = None);
        if self.customers[c.index()].is_served() {
            // Another drone finished its drop first while this one hovered.
            self.incidents.duplicate_visits += 1;
            self.record(Some(d), TraceKind::DuplicateVisit { customer: c });
            self.release_claim(d, c);
            return;
        }
        self.release_claim(d, c);
        let cust = &mut self.customers[c.index()];
        cust.status = CustomerStatus::Served {
            by: d,
            at: self.now,
        };
        if let Some(s) = cust.sector {
            let counts = &mut self.counts[s.index()];
            counts.waiting -= 1;
            self.waiting_by_sector[s.index()].remove(&c);
            if cust.claimed_by.is_none() {
                counts.unclaimed -= 1;
                self.claimable.set_live(c, false);
            }
        }
        self.update_drone(d, |drone| {
            drone.packages -= 1;
            drone.stats.deliveries += 1;
        });
        self.served += 1;
        let arrival = self.customers[c.index()].arrival;
        if let Some(due) = self.deadline.map(|d| arrival + d) {
            if self.now > due {
                self.late += 1;
                self.late_delivered_s += (self.now - due).as_secs_f64();
            }
        }
        self.last_delivery = self.now;
        self.record(Some(d), TraceKind::Delivered { customer: c });
        self.check_all_served();
    }

    fn land(&mut self, d: DroneId) {
        let (home, now) = (self.world.warehouse(), self.now);
        self.update_drone(d, |drone| {
            drone.sector = None;
            drone.target = None;
            drone.packages = 0;
            drone.phase = Phase::still(now, home);
        });
        self.record(Some(d), TraceKind::Landed);
        self.request_charger(d);
        self.check_all_served();
    }

    fn charge_needed_j(&self, d: DroneId) -> f64 {
        let drone = &self.drones[d.index()];
        let battery = &self.world.aircraft[drone.aircraft].spec.battery;
        (battery.capacity_j - drone.battery_j)
            .min(battery.charge_cap_per_visit_j)
            .max(0.0)
    }

    fn request_charger(&mut self, d: DroneId) {
        if self.charge_needed_j(d) <= NEGLIGIBLE_CHARGE_J {
            self.become_ready(d);
        } else if self.free_chargers > 0 {
            self.free_chargers -= 1;
            self.start_charging(d);
        } else {
            self.hold_still(d, Activity::QueuedForCharger);
            self.drones[d.index()].queued_since = self.now;
            self.charger_queue.push_back(d);
            self.record(Some(d), TraceKind::ChargeQueued);
        }
    }

    fn start_charging(&mut self, d: DroneId) {
        let needed = self.charge_needed_j(d);
        let drone = &mut self.drones[d.index()];
        if drone.activity == Activity::QueuedForCharger {
            drone.stats.charger_wait_s += (self.now - drone.queued_since).as_secs_f64();
        }
        self.record(Some(d), TraceKind::ChargeStart { energy_j: needed });
        let at = self.world.warehouse();
        let duration_s = needed / self.charger_power_w;
        self.start_phase(d, Activity::Charging, duration_s, -needed, 0.0, at);
    }

    fn charge_done(&mut self, d: DroneId) {
        self.record(Some(d), TraceKind::ChargeDone);
        self.become_ready(d);
        match self.charger_queue.pop_front() {
            Some(next) => self.start_charging(next),
            None => self.free_chargers += 1,
        }
    }

    /// Adds (`sign` = 1) or removes (`sign` = -1) drone `d`'s share of its sector's load
    /// counters ([`SectorCounts`](crate::observation::SectorCounts)): nothing unless it is in service on a sortie.
    fn add_load(&mut self, d: DroneId, sign: i32) {
        let drone = &self.drones[d.index()];
        let (Some(s), false) = (drone.sector, drone.activity.out_of_service()) else {
            return;
        };
        let (packages, target) = (drone.packages, u32::from(drone.target.is_some()));
        let counts = &mut self.counts[s.index()];
        if sign > 0 {
            counts.drones += 1;
            counts.packages += packages;
            counts.targets += target;
        } else {
            counts.drones -= 1;
            counts.packages -= packages;
            counts.targets -= target;
        }
    }

    /// Changes drone `d` with `f`, keeping its sector's load counters in step.
    fn update_drone<R>(&mut self, d: DroneId, f: impl FnOnce(&mut Drone) -> R) -> R {
        self.add_load(d, -1);
        let out = f(&mut self.drones[d.index()]);
        self.add_load(d, 1);
        out
    }

    fn become_ready(&mut self, d: DroneId) {
        self.hold_still(d, Activity::Ready);
        let handle = self.queue.schedule(self.now, class::DRONE, Event::Ready(d));
        self.drones[d.index()].pending = Some(handle);
    }

    pub(crate) fn on_depleted(&mut self, d: DroneId) {
        self.settle(d, self.now);
        // Out of service from now on: the drone leaves its sector's load.
        self.add_load(d, -1);
        let drone = &mut self.drones[d.index()];
        drone.pending = None;
        drone.stats.consumed_j += drone.battery_j;
        drone.battery_j = 0.0;
        drone.stats.min_battery_j = 0.0;
        let over_home = drone.activity == Activity::Landing;
        let target = drone.target.take();
        if let Some(c) = target {
            self.release_claim(d, c);
        }
        if over_home {
            self.incidents.inactive_drones += 1;
            self.hold_still(d, Activity::Inactive);
            self.record(Some(d), TraceKind::Inactive);
        } else {
            self.incidents.lost_drones += 1;
            self.hold_still(d, Activity::Lost);
            self.record(Some(d), TraceKind::Lost);
        }
        self.check_all_served();
    }
}
