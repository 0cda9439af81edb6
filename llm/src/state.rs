//! The state a tier is shown, built from an [`Observation`]: the data behind both the prompt
//! templates and the synthetic model.

use super::memory::MemoryEntry;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::fleet::{Activity, AircraftModel};
use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::observation::{CustomerView, DroneView};
use safegpt_engine::policy::Observation;
use safegpt_engine::smallest::keep_smallest;
use safegpt_engine::time::SimTime;
use serde::Serialize;

/// One sector as the Global GPT sees it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SectorLine {
    /// Index of the sector.
    pub index: usize,
    /// Name (`east`, ...).
    pub name: String,
    /// Orders waiting.
    pub waiting: u32,
    /// Orders waiting that no drone has claimed.
    pub unclaimed: u32,
    /// Drones currently on a sortie there.
    pub drones: usize,
    /// Seconds until the most urgent waiting order of the sector is due (negative: it is
    /// already late); absent without a deadline or without waiting orders, so prompts of
    /// scenarios without deadlines keep their bytes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub soonest_due_s: Option<i64>,
}

/// Another drone, as context.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OtherDrone {
    /// Id.
    pub id: u32,
    /// What it does (`returning`, `charging`, ...).
    pub activity: String,
    /// Sector of its sortie.
    pub sector: Option<String>,
    /// State of charge, percent.
    pub battery_pct: f64,
}

/// The deciding drone.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelfLine {
    /// Id.
    pub id: u32,
    /// State of charge, percent of capacity (one decimal).
    pub battery_pct: f64,
    /// State of charge, kWh (two decimals).
    pub battery_kwh: f64,
    /// Reserve to keep, kWh.
    pub reserve_kwh: f64,
    /// Package slots / packages on board.
    pub packages: u32,
    /// Position x, metres (rounded).
    pub x: i64,
    /// Position y, metres (rounded).
    pub y: i64,
    /// Sector of the current sortie.
    pub sector: Option<String>,
    /// Energy to fly home from here and land, kWh.
    pub home_kwh: f64,
}

/// One customer in the On-Device GPT's list.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CustomerLine {
    /// Id (what `move_to_customer` takes).
    pub id: u32,
    /// x, metres (rounded).
    pub x: i64,
    /// y, metres (rounded).
    pub y: i64,
    /// Distance from the drone, metres (rounded).
    pub distance_m: i64,
    /// Another drone is already flying there.
    pub claimed: bool,
    /// Energy to fly there, drop, fly home and land, kWh.
    pub round_trip_kwh: f64,
    /// The straight line from the drone crosses a no-fly zone.
    pub crosses_no_fly: bool,
    /// Seconds until the order is due (negative: it is already late); absent without a
    /// deadline.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left_s: Option<i64>,
}

/// Most other drones a Global prompt lists; the rest are counted (`more_others`), and every
/// drone is counted in its sector's line. A prompt listing all of a 1,000-drone fleet would
/// run to tens of thousands of tokens, and building it was most of a `gpt_only` episode of
/// `metro_scale.scn`. No shipped cassette has more than this many drones.
pub const MAX_OTHER_DRONES: usize = 32;

/// What the Global GPT is shown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GlobalState {
    /// Simulated time, seconds (integer).
    pub time_s: u64,
    /// The drone to dispatch.
    pub drone: SelfLine,
    /// Every sector.
    pub sectors: Vec<SectorLine>,
    /// The other drones, by id, at most [`MAX_OTHER_DRONES`].
    pub others: Vec<OtherDrone>,
    /// Other drones not listed in `others` (the sector lines count them).
    pub more_others: usize,
    /// The allowed answers, e.g. `go_to_sector_east`, ..., `idle`.
    pub actions: Vec<String>,
    /// Recent proposals and what became of them.
    pub memory: Vec<MemoryEntry>,
}

/// What the On-Device GPT is shown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OnDeviceState {
    /// Simulated time, seconds (integer).
    pub time_s: u64,
    /// The drone.
    pub drone: SelfLine,
    /// Warehouse x, metres.
    pub warehouse_x: i64,
    /// Warehouse y, metres.
    pub warehouse_y: i64,
    /// Waiting orders of the drone's sector, nearest first (capped).
    pub customers: Vec<CustomerLine>,
    /// How many waiting orders of the sector were left out of the list.
    pub more_customers: usize,
    /// Ids of the sector's orders already delivered (most recent last, capped).
    pub served: Vec<u32>,
    /// The allowed answers.
    pub actions: Vec<String>,
    /// Recent proposals and what became of them.
    pub memory: Vec<MemoryEntry>,
    /// The next stop of the drone's planned route, when the fleet plan is on and the stop
    /// keeps the reserve (what `follow_route()` flies to). Absent otherwise, and then the
    /// prompt is the same as without a plan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route_next: Option<CustomerLine>,
}

impl OnDeviceState {
    /// Offers `follow_route()` to customer `c`, the next stop of the drone's planned route:
    /// the stop's line goes into [`OnDeviceState::route_next`] and the command first into
    /// the allowed answers. Does nothing if `c` is unknown.
    pub fn offer_route(&mut self, obs: &Observation<'_>, drone: DroneId, c: CustomerId) {
        let (Some(me), Some(model), Some(target)) =
            (obs.drone(drone), obs.aircraft(drone), obs.customer(c))
        else {
            return;
        };
        self.route_next = Some(customer_line(obs, drone, &me, model, &target));
        self.actions.insert(0, FOLLOW_ROUTE.into());
    }
}

/// The command that flies to the next stop of the planned route.
pub const FOLLOW_ROUTE: &str = "follow_route()";

/// One customer as the On-Device GPT of airborne `drone` (`me`, flying `model`) sees it.
fn customer_line(
    obs: &Observation<'_>,
    drone: DroneId,
    me: &DroneView,
    model: &AircraftModel,
    c: &CustomerView,
) -> CustomerLine {
    let world = obs.world();
    let home = world.warehouse();
    let d = distance(&me.position, &c.position);
    let trip_j = model.leg_energy_j(world.leg_length_m(&me.position, &c.position))
        + model.drop_energy_j()
        + model.leg_energy_j(world.leg_length_m(&c.position, &home))
        + model.landing_energy_j();
    CustomerLine {
        id: c.id.0,
        x: c.position.x.round() as i64,
        y: c.position.y.round() as i64,
        distance_m: d.round() as i64,
        claimed: c.claimed_by.is_some_and(|o| o != drone),
        round_trip_kwh: round2(trip_j / JOULES_PER_KWH),
        crosses_no_fly: world
            .spec
            .no_fly_zones
            .iter()
            .any(|z| z.zone.blocks_segment(&me.position, &c.position)),
        left_s: c.due.map(|due| seconds_between(obs.now(), due)),
    }
}

/// `to − from`, whole seconds rounded to nearest (negative when `to` is earlier).
fn seconds_between(from: SimTime, to: SimTime) -> i64 {
    (to.as_secs_f64() - from.as_secs_f64()).round() as i64
}

fn round1(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

fn activity_name(a: Activity) -> &'static str {
    match a {
        Activity::Ready => "ready",
        Activity::GroundIdle => "idle_on_ground",
        Activity::TakingOff => "taking_off",
        Activity::FlyingToCustomer(_) => "flying_to_customer",
        Activity::Returning => "returning",
        Activity::Dropping(_) => "dropping",
        Activity::Hovering => "hovering",
        Activity::Landing => "landing",
        Activity::QueuedForCharger => "waiting_for_charger",
        Activity::Charging => "charging",
        Activity::Lost => "lost",
        Activity::Inactive => "inactive",
    }
}

fn self_line(obs: &Observation<'_>, drone: DroneId) -> Option<SelfLine> {
    let me = obs.drone(drone)?;
    let model = obs.aircraft(drone)?;
    let home = obs.world().warehouse();
    let home_j = model.leg_energy_j(obs.world().leg_length_m(&me.position, &home))
        + model.landing_energy_j();
    Some(SelfLine {
        id: drone.0,
        battery_pct: round1(100.0 * me.battery_fraction),
        battery_kwh: round2(me.battery_j / JOULES_PER_KWH),
        reserve_kwh: round2(model.reserve_j() / JOULES_PER_KWH),
        packages: if me.sector.is_some() {
            me.packages
        } else {
            model.spec.capacity_packages
        },
        x: me.position.x.round() as i64,
        y: me.position.y.round() as i64,
        sector: me.sector.map(|s| obs.world().sector_name(s).to_string()),
        home_kwh: round2(home_j / JOULES_PER_KWH),
    })
}

/// Sector names in index order.
pub fn sector_names<'a>(obs: &Observation<'a>) -> Vec<&'a str> {
    obs.world()
        .spec
        .sectors
        .iter()
        .map(|s| s.name.as_str())
        .collect()
}

/// The Global GPT's state for `drone`.
pub fn global_state(
    obs: &Observation<'_>,
    drone: DroneId,
    memory: Vec<MemoryEntry>,
) -> Option<GlobalState> {
    let world = obs.world();
    let sectors = (0..obs.sector_count())
        .map(|i| {
            let s = SectorId(i as u32);
            SectorLine {
                index: i,
                name: world.sector_name(s).to_string(),
                waiting: obs.waiting_count(s),
                unclaimed: obs.unclaimed_count(s),
                drones: obs.drones_assigned(s),
                soonest_due_s: obs
                    .deadline()
                    .and_then(|_| obs.waiting_in_sector(s).filter_map(|c| c.due).min())
                    .map(|due| seconds_between(obs.now(), due)),
            }
        })
        .collect::<Vec<_>>();
    let mut actions: Vec<String> = sectors
        .iter()
        .map(|s| format!("go_to_sector_{}", s.name))
        .collect();
    actions.push("idle".into());
    Some(GlobalState {
        time_s: obs.now().0 / 1_000_000,
        drone: self_line(obs, drone)?,
        others: obs
            .drones()
            .filter(|d| d.id != drone)
            .take(MAX_OTHER_DRONES)
            .map(|d| OtherDrone {
                id: d.id.0,
                activity: activity_name(d.activity).to_string(),
                sector: d.sector.map(|s| world.sector_name(s).to_string()),
                battery_pct: round1(100.0 * d.battery_fraction),
            })
            .collect(),
        more_others: obs.drone_count().saturating_sub(1 + MAX_OTHER_DRONES),
        sectors,
        actions,
        memory,
    })
}

/// The On-Device GPT's state for `drone`, listing at most `max_customers` orders.
pub fn on_device_state(
    obs: &Observation<'_>,
    drone: DroneId,
    max_customers: usize,
    memory: Vec<MemoryEntry>,
) -> Option<OnDeviceState> {
    let me = obs.drone(drone)?;
    let model = obs.aircraft(drone)?;
    let home = obs.world().warehouse();
    // The nearest `max_customers` by (rounded distance, id), the key the lines are sorted
    // by, chosen before the lines are built: a sector may hold thousands.
    let mut nearest: Vec<((i64, u32), CustomerView)> = match me.sector {
        Some(s) => obs
            .waiting_in_sector(s)
            .map(|c| {
                (
                    (distance(&me.position, &c.position).round() as i64, c.id.0),
                    c,
                )
            })
            .collect(),
        None => Vec::new(),
    };
    let more = nearest.len().saturating_sub(max_customers);
    keep_smallest(&mut nearest, max_customers, |a, b| a.0.cmp(&b.0));
    nearest.sort_unstable_by_key(|x| x.0);
    let all: Vec<CustomerLine> = nearest
        .iter()
        .map(|(_, c)| customer_line(obs, drone, &me, model, c))
        .collect();
    let mut served: Vec<u32> = match me.sector {
        Some(s) => obs.served_in_sector(s).map(|c| c.id.0).collect(),
        None => Vec::new(),
    };
    let keep_from = served.len().saturating_sub(max_customers);
    served.drain(..keep_from);
    Some(OnDeviceState {
        time_s: obs.now().0 / 1_000_000,
        drone: self_line(obs, drone)?,
        warehouse_x: home.x.round() as i64,
        warehouse_y: home.y.round() as i64,
        customers: all,
        more_customers: more,
        served,
        actions: vec![
            "move_to_customer(ID)".into(),
            "return_to_base()".into(),
            "idle()".into(),
        ],
        memory,
        route_next: None,
    })
}
