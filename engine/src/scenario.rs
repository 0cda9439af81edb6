//! The scenario: everything an episode needs, in SI units, with no parsing concerns.
//!
//! The `dsl` crate lowers `.scn` text into these types; library users may also build them in
//! code (start from [`Scenario::paper`]). [`Scenario::validate`] checks the static constraints
//! that the simulator relies on; the DSL reports the same problems with source spans first.

mod fingerprint;
mod param_problem;
mod validate;

pub use fingerprint::Fingerprint;
pub use param_problem::{ParamCheck, ParamProblem, PolicyCatalog, SwitchedPolicy};
pub use validate::{MAX_CUSTOMERS, MAX_DECISION_STEPS, MAX_DRONES, ScenarioError};

use crate::energy::{JOULES_PER_KWH, RotorParams};
use crate::geometry::{Bounds, Compass, Point, SectorShape, Zone, point};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A complete episode description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// A short name for reports.
    pub name: String,
    /// Geometry of the delivery area.
    pub world: WorldSpec,
    /// Aircraft types by name, referenced by the fleet groups.
    pub aircraft: Vec<AircraftSpec>,
    /// Groups of drones; drones are numbered group by group.
    pub fleet: Vec<FleetGroup>,
    /// Charging stations at the warehouse.
    pub chargers: ChargerSpec,
    /// Who receives a package and when they appear.
    pub customers: CustomerPlan,
    /// When the episode stops.
    pub horizon: Horizon,
    /// The root seed from which every RNG stream is derived.
    pub seed: u64,
    /// The policy to fly the fleet with, and its parameters (interpreted above the engine).
    pub policy: PolicySpec,
}

/// Geometry of the delivery area.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldSpec {
    /// The area drones may fly in, metres.
    pub bounds: Bounds,
    /// The warehouse (depot and charging site), metres.
    pub warehouse: Point,
    /// The sectors, in order; a customer belongs to the first sector that contains it.
    pub sectors: Vec<SectorSpec>,
    /// Areas drones must never enter.
    pub no_fly_zones: Vec<NoFlyZone>,
    /// Where the metric plane touches the Earth, when the scenario set one: the point
    /// `(0 m, 0 m)`, with x pointing east and y north. Only for showing positions as latitude
    /// and longitude (the viewer's and the plots' axes); the engine never reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<GeoOrigin>,
}

/// A geographic position on the WGS84 ellipsoid, degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeoOrigin {
    /// Latitude, degrees north, in [-90, 90].
    pub lat_deg: f64,
    /// Longitude, degrees east, in [-180, 180].
    pub lon_deg: f64,
}

/// A named sector of the partition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SectorSpec {
    /// Name used in scenarios, prompts and reports (e.g. `east`).
    pub name: String,
    /// The region.
    pub shape: SectorShape,
}

/// A named no-fly zone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoFlyZone {
    /// Name used in reports.
    pub name: String,
    /// The region.
    pub zone: Zone,
}

/// An aircraft type: rotor physics, cruise, battery, payload and flight phases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AircraftSpec {
    /// Name referenced by fleet groups.
    pub name: String,
    /// Rotor parameters for the power model.
    pub rotor: RotorParams,
    /// Cruise speed, m/s (> 0). Paper: 73.762.
    pub cruise_speed_m_s: f64,
    /// Packages carried per trip (>= 1). Paper: 4.
    pub capacity_packages: u32,
    /// The battery.
    pub battery: BatterySpec,
    /// Hover phases charged on top of cruise.
    pub phases: FlightPhases,
}

/// Battery of one drone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatterySpec {
    /// Usable capacity, joules (> 0). Paper: 150 kWh.
    pub capacity_j: f64,
    /// State of charge at the episode start, as a fraction of capacity (0, 1]. Paper: full.
    pub initial_fraction: f64,
    /// Reserve that planners should keep, as a fraction of capacity [0, 1). Not in the paper;
    /// 0.2 chosen (see `docs/energy.md`).
    pub reserve_fraction: f64,
    /// Most energy added in one charging visit, joules (> 0). Paper: 30 kWh.
    pub charge_cap_per_visit_j: f64,
}

/// Hover phases that the power model charges at hover power.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightPhases {
    /// Hover for take-off at the warehouse, seconds (>= 0).
    pub takeoff_s: f64,
    /// Hover for landing at the warehouse, seconds (>= 0).
    pub landing_s: f64,
    /// Hover while dropping a package at a customer, seconds (>= 0).
    pub drop_s: f64,
}

/// A group of identical drones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FleetGroup {
    /// Number of drones (>= 1).
    pub count: u32,
    /// Index into [`Scenario::aircraft`].
    pub aircraft: usize,
}

/// Charging stations at the warehouse.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChargerSpec {
    /// Number of chargers (>= 1); drones queue FIFO when all are busy.
    pub count: u32,
    /// Power of one charger, watts (> 0). Paper: 360 kW.
    pub power_w: f64,
}

/// Customers: listed explicitly and/or generated from distributions.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CustomerPlan {
    /// Customers given one by one.
    pub explicit: Vec<ExplicitCustomer>,
    /// Generated groups; each draws from its own RNG sub-stream of `demand`.
    pub generated: Vec<CustomerGroup>,
    /// Every order must be delivered within this many seconds of its arrival; a later
    /// delivery still happens but counts as a miss (the paper's strict deadlines). `None`: no
    /// deadline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadline_s: Option<f64>,
}

/// One listed customer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExplicitCustomer {
    /// Optional label, shown in traces and prompts.
    pub label: Option<String>,
    /// Delivery point, metres.
    pub position: Point,
    /// When the order appears, seconds after the start (>= 0).
    pub arrival_s: f64,
}

/// A generated group of customers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CustomerGroup {
    /// How many customers. `None` only with Poisson arrivals: the process decides.
    pub count: Option<u64>,
    /// Where they are.
    pub placement: Placement,
    /// When they appear.
    pub arrivals: Arrivals,
}

impl CustomerGroup {
    /// How many customers the group brings: its count, or for Poisson arrivals without one
    /// the expected number (rate × window); 0 for a group at the start without a count.
    pub fn expected_count(&self) -> f64 {
        match (self.count, &self.arrivals) {
            (Some(n), _) => n as f64,
            (
                None,
                Arrivals::Poisson {
                    rate_per_s,
                    start_s,
                    end_s,
                },
            ) => rate_per_s * (end_s - start_s),
            (None, Arrivals::AtStart) => 0.0,
        }
    }
}

impl CustomerPlan {
    /// The listed customers plus every group's [`CustomerGroup::expected_count`].
    pub fn expected_count(&self) -> f64 {
        self.explicit.len() as f64
            + self
                .generated
                .iter()
                .map(CustomerGroup::expected_count)
                .sum::<f64>()
    }
}

/// Where generated customers are placed. Points falling in a no-fly zone are redrawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Placement {
    /// Uniform over the bounds, or over one sector when `sector` is set (index).
    Uniform {
        /// Restrict to this sector.
        sector: Option<usize>,
    },
    /// Gaussian clusters: a centre chosen uniformly among `centers`, then an isotropic normal
    /// offset with standard deviation `sigma_m`, clipped into the bounds.
    Clustered {
        /// Cluster centres, metres.
        centers: Vec<Point>,
        /// Standard deviation, metres (> 0).
        sigma_m: f64,
    },
    /// A sector drawn with the given weights (one per sector), then uniform inside it.
    SectorWeights {
        /// Non-negative weights, one per sector, not all zero.
        weights: Vec<f64>,
    },
}

/// When generated customers appear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Arrivals {
    /// All present at time zero.
    AtStart,
    /// A Poisson process of `rate_per_s` over `[start_s, end_s)`.
    Poisson {
        /// Arrivals per second (> 0).
        rate_per_s: f64,
        /// Window start, seconds.
        start_s: f64,
        /// Window end, seconds (> start).
        end_s: f64,
    },
}

/// When the episode stops (it also stops early once every customer is served).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Horizon {
    /// Length of one decision step, seconds (> 0): a drone that idles waits this long before it
    /// is asked again. Paper: 300 steps of a few seconds; 10 s chosen.
    pub step_s: f64,
    /// Episode length, seconds (> 0).
    pub duration_s: f64,
    /// What ends the episode before the horizon once every customer is served.
    #[serde(default, skip_serializing_if = "EpisodeEnd::is_default")]
    pub end: EpisodeEnd,
    /// When drones in flight are asked for a decision.
    #[serde(default, skip_serializing_if = "Cadence::is_default")]
    pub cadence: Cadence,
}

/// When the policy is asked about a drone that is flying somewhere.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cadence {
    /// At events only: a drone decides when it is ready on the ground, reaches a stop, or has
    /// finished a step of idling or hovering; a leg, once chosen, is flown to its end.
    #[default]
    AtEvents,
    /// Also at every step boundary while it flies to a customer or home (the paper's
    /// set-up: every active drone queries the planner at every time step). It may keep its
    /// course (the same stop again) or change it, from where it is then.
    EveryStep,
}

impl Cadence {
    /// Its name in scenarios and reports: `at_events` or `every_step`.
    pub fn name(self) -> &'static str {
        match self {
            Cadence::AtEvents => "at_events",
            Cadence::EveryStep => "every_step",
        }
    }

    /// Whether this is the default, [`Cadence::AtEvents`].
    pub fn is_default(&self) -> bool {
        *self == Cadence::AtEvents
    }
}

impl Horizon {
    /// `steps` decision steps of `step_s` seconds, ending at the last delivery.
    pub fn steps(steps: u64, step_s: f64) -> Horizon {
        Horizon {
            step_s,
            duration_s: steps as f64 * step_s,
            end: EpisodeEnd::default(),
            cadence: Cadence::default(),
        }
    }
}

/// When an episode whose customers are all served stops (the horizon stops it regardless).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeEnd {
    /// At the last delivery; drones still flying home are cut short (the paper's episode).
    #[default]
    LastDelivery,
    /// Once, after the last delivery, every drone still in service is back on the ground.
    AllHome,
}

impl EpisodeEnd {
    /// Its name in scenarios and reports: `last_delivery` or `all_home`.
    pub fn name(self) -> &'static str {
        match self {
            EpisodeEnd::LastDelivery => "last_delivery",
            EpisodeEnd::AllHome => "all_home",
        }
    }

    /// Whether this is the default, [`EpisodeEnd::LastDelivery`].
    pub fn is_default(&self) -> bool {
        *self == EpisodeEnd::LastDelivery
    }
}

/// The policy named by a scenario, with its parameters. The engine does not interpret it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySpec {
    /// Policy name, e.g. `greedy`, `gpt_only`, `safegpt`.
    pub name: String,
    /// Named parameters in a stable (sorted) order.
    pub params: BTreeMap<String, serde_json::Value>,
}

impl PolicySpec {
    /// The policy of a scenario that names none: the nearest-customer baseline, which needs
    /// no LLM and no checkpoint. The one place below the policy registry that names a policy
    /// (the registry's tests check that it is a baseline there).
    pub const DEFAULT_NAME: &'static str = "greedy";

    /// [`PolicySpec::DEFAULT_NAME`] without parameters.
    pub fn default_policy() -> PolicySpec {
        PolicySpec {
            name: PolicySpec::DEFAULT_NAME.to_string(),
            params: BTreeMap::new(),
        }
    }
}

impl AircraftSpec {
    /// The paper's aircraft with a rotor parameter set: 73.762 m/s, 4 packages, 150 kWh,
    /// 30 kWh per visit, reserve 20 %, hover 15 s for take-off and landing and 30 s per drop.
    pub fn paper(name: &str, rotor: RotorParams) -> AircraftSpec {
        AircraftSpec {
            name: name.to_string(),
            rotor,
            cruise_speed_m_s: 73.762,
            capacity_packages: 4,
            battery: BatterySpec {
                capacity_j: 150.0 * JOULES_PER_KWH,
                initial_fraction: 1.0,
                // Untuned: the paper gives no reserve.
                reserve_fraction: 0.2,
                charge_cap_per_visit_j: 30.0 * JOULES_PER_KWH,
            },
            // Untuned: the paper does not say how long take-off, landing and drops hover.
            phases: FlightPhases {
                takeoff_s: 15.0,
                landing_s: 15.0,
                drop_s: 30.0,
            },
        }
    }

    /// A small delivery quadrotor (Zeng-Xu-Zhang 2019 Table I rotor): 15 m/s cruise, 1 package,
    /// a 0.1 kWh battery charged up to full per visit, 5 s take-off and landing, 10 s drops.
    pub fn small_quadrotor(name: &str) -> AircraftSpec {
        AircraftSpec {
            name: name.to_string(),
            rotor: RotorParams::zeng_quadrotor(),
            cruise_speed_m_s: 15.0,
            capacity_packages: 1,
            battery: BatterySpec {
                capacity_j: 0.1 * JOULES_PER_KWH,
                initial_fraction: 1.0,
                reserve_fraction: 0.2,
                charge_cap_per_visit_j: 0.1 * JOULES_PER_KWH,
            },
            phases: FlightPhases {
                takeoff_s: 5.0,
                landing_s: 5.0,
                drop_s: 10.0,
            },
        }
    }

    /// The preset named `name` (`paper_table`, `derived` or `small_quadrotor`), if known.
    pub fn preset(name: &str) -> Option<AircraftSpec> {
        match name {
            "paper_table" => Some(AircraftSpec::paper(name, RotorParams::paper_table())),
            "derived" => Some(AircraftSpec::paper(name, RotorParams::derived())),
            "small_quadrotor" => Some(AircraftSpec::small_quadrotor(name)),
            _ => None,
        }
    }

    /// Names accepted by [`AircraftSpec::preset`].
    pub const PRESETS: [&'static str; 3] = ["paper_table", "derived", "small_quadrotor"];
}

impl WorldSpec {
    /// A square of half-width `half_m` around a warehouse at the origin, with the four compass
    /// sectors and no no-fly zone.
    pub fn compass_square(half_m: f64) -> WorldSpec {
        WorldSpec {
            bounds: Bounds::square(half_m),
            warehouse: point(0.0, 0.0),
            sectors: Compass::ALL
                .iter()
                .map(|&direction| SectorSpec {
                    name: direction.name().to_string(),
                    shape: SectorShape::Compass { direction },
                })
                .collect(),
            no_fly_zones: Vec::new(),
            origin: None,
        }
    }

    /// The index of the first sector covering `p` (its interior or its boundary), if any.
    pub fn sector_of(&self, p: &Point) -> Option<usize> {
        self.sectors
            .iter()
            .position(|s| s.shape.covers(&self.warehouse, p))
    }
}

impl Scenario {
    /// The paper's set-up: [-500, 500] m², warehouse at the origin, four compass sectors,
    /// 10 drones of the `paper_table` aircraft, ten 360 kW chargers (one pad per drone), 100 customers uniform over
    /// the area at the start, 300 decision steps of 10 s, seed 1, policy `greedy`.
    ///
    /// The paper does not give the customer count or the number of chargers; 100 and 10 are
    /// chosen here (see `scenarios/paper.scn`).
    pub fn paper() -> Scenario {
        Scenario {
            name: "paper".to_string(),
            world: WorldSpec::compass_square(500.0),
            aircraft: vec![AircraftSpec::paper(
                "paper_table",
                RotorParams::paper_table(),
            )],
            fleet: vec![FleetGroup {
                count: 10,
                aircraft: 0,
            }],
            chargers: ChargerSpec {
                count: 10,
                power_w: 360_000.0,
            },
            customers: CustomerPlan {
                explicit: Vec::new(),
                generated: vec![CustomerGroup {
                    count: Some(100),
                    placement: Placement::Uniform { sector: None },
                    arrivals: Arrivals::AtStart,
                }],
                deadline_s: None,
            },
            horizon: Horizon::steps(300, 10.0),
            seed: 1,
            policy: PolicySpec::default_policy(),
        }
    }

    /// The total number of drones.
    pub fn fleet_size(&self) -> u64 {
        self.fleet.iter().map(|g| g.count as u64).sum()
    }
}
