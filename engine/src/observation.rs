//! A read-only view of the world at a decision point.

use crate::fleet::{Activity, AircraftModel, Drone};
use crate::geometry::{Point, distance};
use crate::ids::{CustomerId, DroneId, SectorId};
use crate::report::{Incidents, SafetyLedger};
use crate::spatial::{ClaimableIndex, box_distance};
use crate::time::{SimDuration, SimTime};
use crate::world::{Customer, CustomerStatus, World};
use std::collections::BTreeSet;

/// Counts kept per sector, updated as orders arrive, are claimed and are served, and as
/// drones take off, claim, drop and land.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct SectorCounts {
    /// Ordered and not yet delivered.
    pub waiting: u32,
    /// Waiting and not claimed by any drone.
    pub unclaimed: u32,
    /// In-service drones (not lost or grounded) whose sortie is in the sector.
    pub drones: u32,
    /// Packages on board those drones.
    pub packages: u32,
    /// Those drones that have a target customer (flying to it or dropping there).
    pub targets: u32,
}

/// Relative slack on the bound of [`Observation::nearest_unclaimed_by_leg`]: a computed path
/// around no-fly zones is a sum of a few straight segments, so rounding can make it shorter
/// than the straight line by a few ulps, never by anything near this.
const LEG_BOUND_SLACK: f64 = 1e-9;

/// What a policy may see. Cheap to build; borrows the simulator's state.
pub struct Observation<'a> {
    pub(crate) now: SimTime,
    pub(crate) world: &'a World,
    pub(crate) drones: &'a [Drone],
    pub(crate) customers: &'a [Customer],
    pub(crate) by_sector: &'a [Vec<CustomerId>],
    pub(crate) waiting_by_sector: &'a [BTreeSet<CustomerId>],
    pub(crate) claimable: &'a ClaimableIndex,
    pub(crate) counts: &'a [SectorCounts],
    pub(crate) unsectored: &'a [CustomerId],
    pub(crate) incidents: &'a Incidents,
    pub(crate) flown: &'a SafetyLedger,
    pub(crate) deadline: Option<SimDuration>,
    pub(crate) late_delivered_s: f64,
}

/// One drone as seen at the observation time.
#[derive(Clone, Debug, PartialEq)]
pub struct DroneView {
    /// Handle.
    pub id: DroneId,
    /// Position, metres.
    pub position: Point,
    /// State of charge, joules.
    pub battery_j: f64,
    /// State of charge as a fraction of capacity.
    pub battery_fraction: f64,
    /// Packages on board.
    pub packages: u32,
    /// Sector of the current sortie.
    pub sector: Option<SectorId>,
    /// Customer being flown to or served.
    pub target: Option<CustomerId>,
    /// What it is doing.
    pub activity: Activity,
    /// Distance flown so far, metres.
    pub distance_m: f64,
}

/// One customer as seen at the observation time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CustomerView {
    /// Handle.
    pub id: CustomerId,
    /// Delivery point, metres.
    pub position: Point,
    /// Sector.
    pub sector: Option<SectorId>,
    /// Whether it was already delivered.
    pub served: bool,
    /// The drone flying to it, if any.
    pub claimed_by: Option<DroneId>,
    /// When the order was placed.
    pub ordered_at: SimTime,
    /// When its delivery is due (`ordered_at` plus the scenario's deadline); `None` without
    /// a deadline. A later delivery still happens but counts as late.
    pub due: Option<SimTime>,
}

impl<'a> Observation<'a> {
    /// Simulated time of the decision.
    pub fn now(&self) -> SimTime {
        self.now
    }

    /// How long an order may wait for its delivery, if the scenario sets a deadline.
    pub fn deadline(&self) -> Option<SimDuration> {
        self.deadline
    }

    /// The slack of `customer` for `drone`, seconds: its due time minus the earliest the drone
    /// could reach it from where it is now, flying the leg (around no-fly zones) at cruise
    /// speed with no stop on the way. Negative when the drone can no longer be on time.
    /// `None` without a deadline, for an unknown drone or customer, or for a point the drone
    /// cannot reach.
    pub fn slack_s(&self, drone: DroneId, customer: CustomerId) -> Option<f64> {
        let c = self.customer(customer)?;
        let due = c.due?;
        let me = self.drone(drone)?;
        let model = self.aircraft(drone)?;
        let leg_m = self.world.reachable_leg_m(&me.position, &c.position)?;
        let arrival_s = self.now.as_secs_f64() + model.leg_time_s(leg_m);
        Some(due.as_secs_f64() - arrival_s)
    }

    /// Seconds past their deadlines so far, summed over every order: late deliveries from
    /// their due time to their delivery, waiting orders from their due time to now. 0 without a
    /// deadline. Costs a pass over the waiting orders.
    pub fn lateness_so_far_s(&self) -> f64 {
        if self.deadline.is_none() {
            return 0.0;
        }
        let now = self.now.as_secs_f64();
        let waiting: f64 = self
            .waiting()
            .filter_map(|c| c.due)
            .map(|due| (now - due.as_secs_f64()).max(0.0))
            .sum();
        self.late_delivered_s + waiting
    }

    /// The engine's safety ledger so far, counted from what was flown (not from any
    /// shield's checks): `stranded` is only known at the episode's end and is 0 here.
    pub fn safety_so_far(&self) -> SafetyLedger {
        SafetyLedger {
            lost: self.incidents.lost_drones,
            stranded: 0,
            reserve_breaches: self.flown.reserve_breaches,
            duplicate_visits: self.incidents.duplicate_visits,
            empty_handed_visits: self.incidents.no_package_visits,
            no_fly_entries: self.flown.no_fly_entries,
            invalid_actions: self.incidents.invalid_actions,
        }
    }

    /// The static world (geometry, aircraft, step length).
    pub fn world(&self) -> &'a World {
        self.world
    }

    /// Number of drones.
    pub fn drone_count(&self) -> usize {
        self.drones.len()
    }

    /// Number of sectors.
    pub fn sector_count(&self) -> usize {
        self.counts.len()
    }

    /// Drone `id` at the observation time.
    pub fn drone(&self, id: DroneId) -> Option<DroneView> {
        let d = self.drones.get(id.index())?;
        let capacity = self.world.aircraft[d.aircraft].capacity_j();
        let battery_j = d.battery_at(self.now);
        Some(DroneView {
            id: d.id,
            position: d.position_at(self.now),
            battery_j,
            battery_fraction: battery_j / capacity,
            packages: d.packages,
            sector: d.sector,
            target: d.target,
            activity: d.activity,
            distance_m: d.distance_at(self.now),
        })
    }

    /// Every drone, in id order.
    pub fn drones(&self) -> impl Iterator<Item = DroneView> + '_ {
        self.drones.iter().filter_map(|d| self.drone(d.id))
    }

    /// The aircraft model of drone `id`.
    pub fn aircraft(&self, id: DroneId) -> Option<&'a AircraftModel> {
        let d = self.drones.get(id.index())?;
        self.world.aircraft.get(d.aircraft)
    }

    /// Customer `id`, if it exists and its order is visible (arrived).
    pub fn customer(&self, id: CustomerId) -> Option<CustomerView> {
        let c = self.customers.get(id.index())?;
        if c.status == CustomerStatus::Future {
            return None;
        }
        Some(view(c, self.deadline))
    }

    /// Orders waiting for delivery in `sector` (arrived, not served), in customer id order.
    /// Costs the number of waiting orders, not of all customers.
    pub fn waiting_in_sector(&self, sector: SectorId) -> impl Iterator<Item = CustomerView> + '_ {
        self.waiting_by_sector
            .get(sector.index())
            .into_iter()
            .flatten()
            .map(|&c| view(&self.customers[c.index()], self.deadline))
    }

    /// The unclaimed waiting order of `sector` nearest to `from` in a straight line, with
    /// that distance in metres; ties go to the lowest customer id.
    ///
    /// The same answer as the minimum of `waiting_in_sector(sector)` filtered on
    /// `claimed_by.is_none()`, by `(distance(from, c.position), c.id)`, found in a 2-d tree
    /// (about logarithmic in the sector's customers instead of linear).
    pub fn nearest_unclaimed(&self, sector: SectorId, from: &Point) -> Option<(f64, CustomerView)> {
        self.claimable
            .nearest(
                sector,
                |p| distance(from, p),
                |min, max| box_distance(from, min, max),
            )
            .map(|(d, c)| (d, view(&self.customers[c.index()], self.deadline)))
    }

    /// The unclaimed waiting order of `sector` with the shortest flight from `from`
    /// ([`World::leg_length_m`], around no-fly zones), with that length in metres; ties go to
    /// the lowest customer id. Without no-fly zones this is [`Observation::nearest_unclaimed`].
    ///
    /// The same answer as the minimum of `waiting_in_sector(sector)` filtered on
    /// `claimed_by.is_none()`, by `(world.leg_length_m(from, c.position), c.id)`: a flight is
    /// never shorter than the straight line, so the tree prunes by straight-line distance.
    pub fn nearest_unclaimed_by_leg(
        &self,
        sector: SectorId,
        from: &Point,
    ) -> Option<(f64, CustomerView)> {
        if self.world.paths.is_none() {
            return self.nearest_unclaimed(sector, from);
        }
        self.claimable
            .nearest(
                sector,
                |p| self.world.leg_length_m(from, p),
                |min, max| box_distance(from, min, max) * (1.0 - LEG_BOUND_SLACK),
            )
            .map(|(d, c)| (d, view(&self.customers[c.index()], self.deadline)))
    }

    /// Orders of `sector` already delivered, in customer id order.
    pub fn served_in_sector(&self, sector: SectorId) -> impl Iterator<Item = CustomerView> + '_ {
        self.by_sector
            .get(sector.index())
            .map_or(&[][..], |v| v.as_slice())
            .iter()
            .map(|&c| &self.customers[c.index()])
            .filter(|c| c.is_served())
            .map(|c| view(c, self.deadline))
    }

    /// Every waiting order in every sector (and those outside all sectors), sector by sector,
    /// each in customer id order.
    pub fn waiting(&self) -> impl Iterator<Item = CustomerView> + '_ {
        let unsectored = self
            .unsectored
            .iter()
            .map(|&c| &self.customers[c.index()])
            .filter(|c| c.is_waiting());
        self.waiting_by_sector
            .iter()
            .flatten()
            .map(|&c| &self.customers[c.index()])
            .chain(unsectored)
            .map(|c| view(c, self.deadline))
    }

    /// Number of waiting orders in `sector`.
    pub fn waiting_count(&self, sector: SectorId) -> u32 {
        self.counts.get(sector.index()).map_or(0, |c| c.waiting)
    }

    /// Number of waiting orders in `sector` that no drone has claimed.
    pub fn unclaimed_count(&self, sector: SectorId) -> u32 {
        self.counts.get(sector.index()).map_or(0, |c| c.unclaimed)
    }

    /// Number of drones currently assigned to `sector` (on a sortie there, not lost or
    /// grounded).
    pub fn drones_assigned(&self, sector: SectorId) -> usize {
        self.counts.get(sector.index()).map_or(0, |c| c.drones) as usize
    }

    /// Packages on board the drones assigned to `sector` (see
    /// [`Observation::drones_assigned`]).
    pub fn packages_assigned(&self, sector: SectorId) -> u32 {
        self.counts.get(sector.index()).map_or(0, |c| c.packages)
    }

    /// Number of drones assigned to `sector` that have a target customer (flying to it or
    /// dropping there).
    pub fn targets_assigned(&self, sector: SectorId) -> u32 {
        self.counts.get(sector.index()).map_or(0, |c| c.targets)
    }
}

fn view(c: &Customer, deadline: Option<SimDuration>) -> CustomerView {
    CustomerView {
        id: c.id,
        position: c.position,
        sector: c.sector,
        served: c.is_served(),
        claimed_by: c.claimed_by,
        ordered_at: c.arrival,
        due: deadline.map(|d| c.arrival + d),
    }
}
