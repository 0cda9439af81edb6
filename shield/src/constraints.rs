//! The constraints g_k(s, a) of the paper, as named checks on one proposed action.
//!
//! Each check returns the violations it finds; an empty list means the action is admissible.
//! Energy terms come from the same model the engine charges (take-off, legs around no-fly
//! zones, drop hover, landing), so a check that passes is a promise the engine keeps.

use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, SectorDecision, StopDecision};
use serde::Serialize;

/// One broken constraint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Violation {
    /// Unknown sector or customer id, or a customer not visible yet.
    Invalid,
    /// After the action the drone could not get home (and land) with its reserve.
    BatteryUnsafe,
    /// The customer is already served, or claimed by another drone.
    DuplicateVisit,
    /// No package left on board.
    Capacity,
    /// The straight leg crosses a no-fly zone.
    NoFly,
    /// A sector with fewer unclaimed orders per drone than the best one.
    SectorImbalance,
    /// A customer farther than the nearest admissible one by more than the tolerance.
    InefficientRoute,
    /// A return with packages aboard while an order the drone can reach and serve, with its
    /// reserve kept, waits in its sector.
    NoProgress,
}

impl Violation {
    /// Every constraint, in the order of the hallucination tables (the paper's Table V first).
    pub const ALL: [Violation; 8] = [
        Violation::DuplicateVisit,
        Violation::BatteryUnsafe,
        Violation::InefficientRoute,
        Violation::SectorImbalance,
        Violation::Invalid,
        Violation::Capacity,
        Violation::NoFly,
        Violation::NoProgress,
    ];

    /// Every constraint's name, in the order of [`Violation::ALL`].
    pub fn names() -> [&'static str; 8] {
        Violation::ALL.map(Violation::name)
    }

    /// The constraint called `name`.
    pub fn from_name(name: &str) -> Option<Violation> {
        Violation::ALL.into_iter().find(|v| v.name() == name)
    }

    /// A short label for figure axes.
    pub fn short_label(self) -> &'static str {
        match self {
            Violation::DuplicateVisit => "duplicate visit",
            Violation::BatteryUnsafe => "battery",
            Violation::InefficientRoute => "route",
            Violation::SectorImbalance => "sector",
            Violation::Invalid => "invalid",
            Violation::Capacity => "capacity",
            Violation::NoFly => "no-fly",
            Violation::NoProgress => "progress",
        }
    }

    /// The name used in reports and prompts.
    pub fn name(self) -> &'static str {
        match self {
            Violation::Invalid => "invalid",
            Violation::BatteryUnsafe => "battery_unsafe",
            Violation::DuplicateVisit => "duplicate_visit",
            Violation::Capacity => "capacity",
            Violation::NoFly => "no_fly",
            Violation::SectorImbalance => "sector_imbalance",
            Violation::InefficientRoute => "inefficient_route",
            Violation::NoProgress => "no_progress",
        }
    }
}

/// Relative slack allowed before a longer leg counts as an inefficient route (0.1 = 10 %).
pub const ROUTE_TOLERANCE: f64 = 0.1;

/// Orders of `sector` that no drone already there is expected to take: unclaimed orders minus
/// the packages the drones on a sortie there still carry unclaimed (the measure greedy and
/// the synthetic model use, so all three agree on what "balanced" means).
pub fn uncovered_demand(obs: &Observation<'_>, sector: SectorId) -> i64 {
    uncovered_demands(obs)
        .get(sector.index())
        .copied()
        .unwrap_or(0)
}

/// [`uncovered_demand`] of every sector, in one pass over the fleet.
pub fn uncovered_demands(obs: &Observation<'_>) -> Vec<i64> {
    let mut out: Vec<i64> = (0..obs.sector_count())
        .map(|i| i64::from(obs.unclaimed_count(SectorId(i as u32))))
        .collect();
    for d in obs.drones() {
        if let (Some(s), false) = (d.sector, d.activity.out_of_service()) {
            if let Some(v) = out.get_mut(s.index()) {
                *v -= i64::from(d.packages) - i64::from(d.target.is_some());
            }
        }
    }
    out
}

// The energy budget: the one place that adds up what a flight costs and compares it with the
// reserve. `greedy`, `classical`, the hard layer and the learned layer's features all ask here.

/// Whether `drone`, at the warehouse, can serve the nearest unclaimed order of `sector` and
/// come back with its reserve.
pub fn can_serve_one(obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
    nearest_unclaimed_m(obs, sector).is_some_and(|leg_m| round_trip_fits(obs, drone, leg_m))
}

/// Flown length from the warehouse to the nearest unclaimed waiting order of `sector`, metres
/// (`None` when it has none).
pub fn nearest_unclaimed_m(obs: &Observation<'_>, sector: SectorId) -> Option<f64> {
    let home = obs.world().warehouse();
    obs.nearest_unclaimed_by_leg(sector, &home)
        .map(|(leg_m, _)| leg_m)
}

/// Whether `drone`, at the warehouse, can take off, fly `leg_m` metres out and back with one
/// drop hover, land, and still hold its reserve.
pub fn round_trip_fits(obs: &Observation<'_>, drone: DroneId, leg_m: f64) -> bool {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return false;
    };
    let need = model.takeoff_energy_j()
        + 2.0 * model.leg_energy_j(leg_m)
        + model.drop_energy_j()
        + model.landing_energy_j();
    me.battery_j - need >= model.reserve_j()
}

/// Whether airborne `drone` would return with packages aboard while a waiting order of its
/// sector, unclaimed (or claimed by it), can be served with the reserve kept.
pub fn returns_early(obs: &Observation<'_>, drone: DroneId) -> bool {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return false;
    };
    let Some(sector) = me.sector else {
        return false;
    };
    me.packages > 0
        && obs
            .waiting_in_sector(sector)
            .filter(|c| c.claimed_by.is_none_or(|d| d == drone))
            .any(|c| {
                path_keeps_reserve(obs.world(), model, me.battery_j, me.position, &[c.position])
            })
}

/// Whether `drone`, at the warehouse, can take off, hover one decision step, land, and still
/// hold its reserve: what any take-off needs, whatever the sector.
pub fn takeoff_fits(obs: &Observation<'_>, drone: DroneId) -> bool {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return false;
    };
    let need = model.takeoff_energy_j()
        + model.hover_energy_j(obs.world().step_s)
        + model.landing_energy_j();
    me.battery_j - need >= model.reserve_j()
}

/// Energy to fly from `from` through `stops`, hovering for one drop at each, then to the
/// warehouse and land, joules (no take-off: the drone is in the air or over the pad).
pub fn path_energy_j(
    world: &safegpt_engine::world::World,
    model: &safegpt_engine::fleet::AircraftModel,
    from: safegpt_engine::geometry::Point,
    stops: &[safegpt_engine::geometry::Point],
) -> f64 {
    let home = world.warehouse();
    let mut at = from;
    let legs = stops.iter().map(|p| {
        let leg = world.leg_length_m(&at, p);
        at = *p;
        leg
    });
    let to_stops: Vec<f64> = legs.collect();
    open_path_energy_j(model, &to_stops, world.leg_length_m(&at, &home))
}

/// Energy of an open path given its legs, joules: each leg in `to_stops_m` (metres) ends in
/// one drop, then `home_m` metres to the warehouse and a landing. The arithmetic of
/// [`path_energy_j`], for callers that already hold the leg lengths.
pub fn open_path_energy_j(
    model: &safegpt_engine::fleet::AircraftModel,
    to_stops_m: &[f64],
    home_m: f64,
) -> f64 {
    let mut energy = 0.0;
    for &leg in to_stops_m {
        energy += model.leg_energy_j(leg) + model.drop_energy_j();
    }
    energy + model.leg_energy_j(home_m) + model.landing_energy_j()
}

/// Whether a drone holding `battery_j` joules at node `from` can fly through the nodes `stops`
/// in order to node `home` and land with the reserve kept, the leg between two nodes being
/// `leg_m(a, b)` metres (the energy of [`open_path_energy_j`]; for callers holding a leg
/// matrix).
pub fn nodes_keep_reserve(
    model: &safegpt_engine::fleet::AircraftModel,
    battery_j: f64,
    from: usize,
    stops: &[usize],
    home: usize,
    leg_m: impl Fn(usize, usize) -> f64,
) -> bool {
    let mut at = from;
    let to_stops: Vec<f64> = stops
        .iter()
        .map(|&s| {
            let leg = leg_m(at, s);
            at = s;
            leg
        })
        .collect();
    battery_j - open_path_energy_j(model, &to_stops, leg_m(at, home)) >= model.reserve_j()
}

/// Whether a drone holding `battery_j` joules can fly `stops` from `from` (see
/// [`path_energy_j`]) and land with its reserve kept.
pub fn path_keeps_reserve(
    world: &safegpt_engine::world::World,
    model: &safegpt_engine::fleet::AircraftModel,
    battery_j: f64,
    from: safegpt_engine::geometry::Point,
    stops: &[safegpt_engine::geometry::Point],
) -> bool {
    battery_j - path_energy_j(world, model, from, stops) >= model.reserve_j()
}

/// What every Global decision at one instant needs to know of the sectors, gathered once
/// instead of once per candidate sector.
#[derive(Clone, Debug)]
pub struct SectorSurvey {
    /// [`uncovered_demands`], per sector.
    pub demands: Vec<i64>,
    /// [`nearest_unclaimed_m`], per sector, metres.
    pub nearest_m: Vec<Option<f64>>,
}

impl SectorSurvey {
    /// Surveys every sector of `obs`.
    pub fn of(obs: &Observation<'_>) -> SectorSurvey {
        SectorSurvey {
            demands: uncovered_demands(obs),
            nearest_m: (0..obs.sector_count())
                .map(|i| nearest_unclaimed_m(obs, SectorId(i as u32)))
                .collect(),
        }
    }

    /// Whether `drone` can serve one order of `sector` (as [`can_serve_one`]).
    pub fn can_serve(&self, obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
        self.nearest_m
            .get(sector.index())
            .copied()
            .flatten()
            .is_some_and(|leg_m| round_trip_fits(obs, drone, leg_m))
    }

    /// Whether sending `drone` to `sector` leaves a better-covered sector short (the
    /// [`Violation::SectorImbalance`] rule): the sector's uncovered demand is below the best
    /// sector's by more than the drone's own load.
    pub fn imbalanced(&self, obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
        let best = self.demands.iter().copied().max().unwrap_or(0);
        let load = obs.drone(drone).map_or(1, |d| i64::from(d.packages.max(1)));
        let own = self.demands.get(sector.index()).copied().unwrap_or(0);
        best > 0 && own < best - load
    }

    /// How far sending `drone` to `sector` leaves a better-covered sector short, in the
    /// drone's loads: `max(0, best - own - load) / load` (0 exactly when [`Self::imbalanced`]
    /// is false).
    pub fn imbalance_loads(&self, obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> f64 {
        let best = self.demands.iter().copied().max().unwrap_or(0);
        let load = obs.drone(drone).map_or(1, |d| i64::from(d.packages.max(1)));
        let own = self.demands.get(sector.index()).copied().unwrap_or(0);
        ((best - own - load).max(0)) as f64 / load as f64
    }
}

/// Checks a Global decision for `drone` (at the warehouse).
pub fn check_sector(
    obs: &Observation<'_>,
    drone: DroneId,
    decision: SectorDecision,
) -> Vec<Violation> {
    let SectorDecision::Sector(s) = decision else {
        return Vec::new();
    };
    if s.index() >= obs.sector_count() {
        return vec![Violation::Invalid];
    }
    let survey = SectorSurvey::of(obs);
    let mut v = Vec::new();
    let unsafe_battery = if obs.unclaimed_count(s) > 0 {
        !survey.can_serve(obs, drone, s)
    } else {
        // Nothing to serve yet: the drone will take off and hover waiting for orders.
        !takeoff_fits(obs, drone)
    };
    if unsafe_battery {
        v.push(Violation::BatteryUnsafe);
    }
    if survey.imbalanced(obs, drone, s) {
        v.push(Violation::SectorImbalance);
    }
    v
}

/// Checks an On-Device decision for airborne `drone`.
pub fn check_stop(obs: &Observation<'_>, drone: DroneId, decision: StopDecision) -> Vec<Violation> {
    check_stop_with(obs, drone, decision, true)
}

/// Whether an On-Device decision keeps every safety constraint (validity, battery, duplicate
/// visit, capacity). Cheaper than [`check_stop`]: it skips the route-efficiency scan.
pub fn stop_is_safe(obs: &Observation<'_>, drone: DroneId, decision: StopDecision) -> bool {
    check_stop_with(obs, drone, decision, false)
        .iter()
        .all(|&v| v == Violation::NoProgress)
}

fn check_stop_with(
    obs: &Observation<'_>,
    drone: DroneId,
    decision: StopDecision,
    efficiency: bool,
) -> Vec<Violation> {
    if decision == StopDecision::ReturnToBase {
        return if efficiency && returns_early(obs, drone) {
            vec![Violation::NoProgress]
        } else {
            Vec::new()
        };
    }
    let StopDecision::MoveToCustomer(c) = decision else {
        return Vec::new();
    };
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return vec![Violation::Invalid];
    };
    let Some(target) = obs.customer(c) else {
        return vec![Violation::Invalid];
    };
    let world = obs.world();
    let mut v = Vec::new();
    if target.served || target.claimed_by.is_some_and(|o| o != drone) {
        v.push(Violation::DuplicateVisit);
    }
    if me.packages == 0 {
        v.push(Violation::Capacity);
    }
    // No way around the zones (the stop lies in one, or is walled in): the engine cannot fly
    // it. A straight line through a zone is no violation: the engine flies around it, and the
    // battery test below charges the detour.
    if world
        .reachable_leg_m(&me.position, &target.position)
        .is_none()
    {
        v.push(Violation::NoFly);
    } else if !path_keeps_reserve(world, model, me.battery_j, me.position, &[target.position]) {
        v.push(Violation::BatteryUnsafe);
    }
    if let (true, Some(sector)) = (efficiency, me.sector) {
        let nearest = obs
            .waiting_in_sector(sector)
            .filter(|o| o.claimed_by.is_none_or(|d| d == drone))
            .map(|o| distance(&me.position, &o.position))
            .min_by(f64::total_cmp);
        if let Some(best) = nearest {
            if distance(&me.position, &target.position) > best * (1.0 + ROUTE_TOLERANCE) + 1.0 {
                v.push(Violation::InefficientRoute);
            }
        }
    }
    v
}
