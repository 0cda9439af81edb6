//! Aircraft performance and the drones of the fleet.

use crate::energy::JOULES_PER_KWH;
use crate::geometry::{Point, Polyline};
use crate::ids::{CustomerId, DroneId, SectorId};
use crate::scenario::AircraftSpec;
use crate::time::SimTime;
use serde::{Deserialize, Serialize};

/// An aircraft type with its power figures precomputed from the rotor model.
#[derive(Clone, Debug, PartialEq)]
pub struct AircraftModel {
    /// The scenario's description.
    pub spec: AircraftSpec,
    /// Power in level cruise at the cruise speed, W.
    pub cruise_power_w: f64,
    /// Power in hover, W.
    pub hover_power_w: f64,
}

impl AircraftModel {
    /// Precomputes the power figures of `spec`.
    pub fn new(spec: AircraftSpec) -> AircraftModel {
        AircraftModel {
            cruise_power_w: spec.rotor.power_w(spec.cruise_speed_m_s),
            hover_power_w: spec.rotor.hover_power_w(),
            spec,
        }
    }

    /// Cruise speed, m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.spec.cruise_speed_m_s
    }

    /// Time to fly `distance_m` at cruise speed, seconds.
    pub fn leg_time_s(&self, distance_m: f64) -> f64 {
        distance_m / self.spec.cruise_speed_m_s
    }

    /// Energy to fly `distance_m` at cruise speed, joules.
    pub fn leg_energy_j(&self, distance_m: f64) -> f64 {
        self.cruise_power_w * self.leg_time_s(distance_m)
    }

    /// Energy to hover for `seconds`, joules.
    pub fn hover_energy_j(&self, seconds: f64) -> f64 {
        self.hover_power_w * seconds
    }

    /// Energy of the take-off hover, joules.
    pub fn takeoff_energy_j(&self) -> f64 {
        self.hover_energy_j(self.spec.phases.takeoff_s)
    }

    /// Energy of the landing hover, joules.
    pub fn landing_energy_j(&self) -> f64 {
        self.hover_energy_j(self.spec.phases.landing_s)
    }

    /// Energy of one drop hover at a customer, joules.
    pub fn drop_energy_j(&self) -> f64 {
        self.hover_energy_j(self.spec.phases.drop_s)
    }

    /// The reserve planners should keep, joules.
    pub fn reserve_j(&self) -> f64 {
        self.spec.battery.reserve_fraction * self.spec.battery.capacity_j
    }

    /// Battery capacity, joules.
    pub fn capacity_j(&self) -> f64 {
        self.spec.battery.capacity_j
    }

    /// Battery capacity, kWh.
    pub fn capacity_kwh(&self) -> f64 {
        self.spec.battery.capacity_j / JOULES_PER_KWH
    }
}

/// What a drone is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activity {
    /// On the ground at the warehouse, waiting for a sector decision.
    Ready,
    /// On the ground at the warehouse after an `idle` sector decision.
    GroundIdle,
    /// Hovering up from the warehouse.
    TakingOff,
    /// Flying to a customer.
    FlyingToCustomer(CustomerId),
    /// Flying back to the warehouse.
    Returning,
    /// Hovering over a customer to drop the package.
    Dropping(CustomerId),
    /// Hovering in place after an `idle` stop decision.
    Hovering,
    /// Hovering down onto the warehouse.
    Landing,
    /// On the ground, waiting for a free charger.
    QueuedForCharger,
    /// On a charger.
    Charging,
    /// Battery ran out away from the warehouse: the drone is lost.
    Lost,
    /// Battery ran out while landing at the warehouse: grounded for the rest of the episode.
    Inactive,
}

impl Activity {
    /// Whether the drone is in the air.
    pub fn airborne(self) -> bool {
        matches!(
            self,
            Activity::TakingOff
                | Activity::FlyingToCustomer(_)
                | Activity::Returning
                | Activity::Dropping(_)
                | Activity::Hovering
                | Activity::Landing
        )
    }

    /// Whether the drone is out of the episode.
    pub fn out_of_service(self) -> bool {
        matches!(self, Activity::Lost | Activity::Inactive)
    }
}

/// The energy and motion of the drone's current activity, from `start` to `end`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Phase {
    pub start: SimTime,
    pub end: SimTime,
    /// Energy drawn (positive) or charged (negative) over the whole phase, joules.
    pub energy_j: f64,
    /// Distance covered over the whole phase, metres.
    pub distance_m: f64,
    /// The way flown, start to end, corners around no-fly zones included; every position
    /// the engine reports during the phase lies on it.
    pub way: Polyline,
}

impl Phase {
    pub(crate) fn still(at: SimTime, position: Point) -> Phase {
        Phase {
            start: at,
            end: at,
            energy_j: 0.0,
            distance_m: 0.0,
            way: Polyline::straight(position, position),
        }
    }

    /// The completed fraction of the phase at `now`, in [0, 1].
    pub(crate) fn fraction_at(&self, now: SimTime) -> f64 {
        if self.end <= self.start {
            return 1.0;
        }
        let done = now.0.clamp(self.start.0, self.end.0) - self.start.0;
        done as f64 / (self.end.0 - self.start.0) as f64
    }
}

/// Running totals of one drone.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DroneStats {
    /// Energy drawn from the battery, joules.
    pub consumed_j: f64,
    /// Energy put into the battery by chargers, joules.
    pub charged_j: f64,
    /// Distance flown, metres.
    pub distance_m: f64,
    /// Packages delivered.
    pub deliveries: u32,
    /// Sorties (take-offs).
    pub trips: u32,
    /// Time spent on a charger, seconds.
    pub charging_s: f64,
    /// Time spent waiting for a charger, seconds.
    pub charger_wait_s: f64,
    /// Lowest state of charge seen, joules.
    pub min_battery_j: f64,
}

/// One drone: its state at the start of the current phase plus the phase itself.
#[derive(Clone, Debug)]
pub struct Drone {
    /// Handle.
    pub id: DroneId,
    /// Index into the world's aircraft models.
    pub aircraft: usize,
    /// Current activity.
    pub activity: Activity,
    /// Battery at the start of the current phase, joules.
    pub(crate) battery_j: f64,
    /// Packages on board.
    pub packages: u32,
    /// Sector of the current sortie, if any.
    pub sector: Option<SectorId>,
    /// Customer currently flown to or served, if any.
    pub target: Option<CustomerId>,
    /// Running totals (settled at the start of the current phase).
    pub(crate) stats: DroneStats,
    pub(crate) phase: Phase,
    pub(crate) pending: Option<crate::queue::EventHandle>,
    /// When the drone joined the charger queue.
    pub(crate) queued_since: SimTime,
    /// Whether the current phase has already been counted as a reserve breach.
    pub(crate) breach_counted: bool,
}

impl Drone {
    /// Battery at `now`, joules, interpolating the current phase.
    pub fn battery_at(&self, now: SimTime) -> f64 {
        (self.battery_j - self.phase.energy_j * self.phase.fraction_at(now)).max(0.0)
    }

    /// Position at `now`, metres, along the way of the current phase.
    pub fn position_at(&self, now: SimTime) -> Point {
        self.phase.way.at_fraction(self.phase.fraction_at(now))
    }

    /// Distance flown up to `now`, metres.
    pub fn distance_at(&self, now: SimTime) -> f64 {
        self.stats.distance_m + self.phase.distance_m * self.phase.fraction_at(now)
    }

    /// Running totals settled at the start of the current phase.
    pub fn stats(&self) -> &DroneStats {
        &self.stats
    }

    /// The way of the current phase from its last settled point to its end, metres.
    pub fn way(&self) -> &Polyline {
        &self.phase.way
    }
}
