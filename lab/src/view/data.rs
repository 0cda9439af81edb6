//! The data the viewer page animates: one [`EpisodeView`] per trace, serialised as JSON and
//! embedded in the page.
//!
//! Everything is in world units (metres, seconds, kWh) so the page never needs the engine's
//! models: between two consecutive samples of a drone its position, battery and distance
//! change linearly, and the page interpolates.

use serde::ser::SerializeTuple;
use serde::{Serialize, Serializer};

/// Version of the data layout the page's script reads.
pub const FORMAT_VERSION: u32 = 1;

/// Everything one page shows: one or more episodes on a shared clock.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewData {
    /// [`FORMAT_VERSION`].
    pub format: u32,
    /// Names of the drone states, indexed by [`Sample::state`].
    pub states: Vec<&'static str>,
    /// The episodes, shown side by side.
    pub episodes: Vec<EpisodeView>,
}

/// One episode: its world, its drones' tracks, its customers and the marked events.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeView {
    /// Heading shown above the map, e.g. `paper · safegpt · seed 1`.
    pub title: String,
    /// Scenario name.
    pub scenario: String,
    /// Policy name.
    pub policy: String,
    /// Root seed the episode ran with.
    pub seed: u64,
    /// When the episode ended, seconds.
    pub end_s: f64,
    /// `all_served` or `horizon`.
    pub end_reason: String,
    /// The static map.
    pub world: WorldView,
    /// One track per drone, in id order.
    pub drones: Vec<DroneView>,
    /// One entry per customer, in id order.
    pub customers: Vec<CustomerView>,
    /// Overrides, hallucinations and incidents, in time order.
    pub markers: Vec<Marker>,
    /// The engine's safety ledger of the episode, from the run's `report.json`, as
    /// `[name, count]` pairs in [`SafetyLedger::NAMES`] order; empty when no report was
    /// given (the viewer does not recount it from the trace).
    ///
    /// [`SafetyLedger::NAMES`]: safegpt_engine::report::SafetyLedger::NAMES
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub safety: Vec<(&'static str, u32)>,
}

impl EpisodeView {
    /// This view with the engine's safety `ledger` shown above the map.
    pub fn with_ledger(mut self, ledger: &safegpt_engine::report::SafetyLedger) -> EpisodeView {
        use safegpt_engine::report::SafetyLedger;
        self.safety = SafetyLedger::NAMES
            .into_iter()
            .zip(ledger.counts())
            .collect();
        self
    }
}

/// The map: area, warehouse, sectors, no-fly zones and chargers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WorldView {
    /// `[min x, min y, max x, max y]` of the area, metres.
    pub bounds_m: [f64; 4],
    /// Warehouse position, metres.
    pub warehouse_m: [f64; 2],
    /// Sectors as polygons clipped to the area.
    pub sectors: Vec<SectorView>,
    /// No-fly zones.
    pub no_fly: Vec<ZoneView>,
    /// Number of charging pads at the warehouse.
    pub chargers: u32,
    /// Power of each pad, kW.
    pub charger_kw: f64,
    /// The geographic origin, when the scenario sets one: the map's `(0 m, 0 m)`, with x
    /// east and y north; the page then labels its axes as metres from it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<OriginView>,
}

/// The geographic origin of the map, degrees (rounded to 1e-7°, about 1 cm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OriginView {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
}

/// A sector of the map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SectorView {
    /// Name from the scenario (`east`, ...).
    pub name: String,
    /// The region inside the area, vertices in order, metres.
    pub polygon_m: Vec<[f64; 2]>,
}

/// A no-fly zone: a circle or a polygon.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZoneView {
    /// Name from the scenario.
    pub name: String,
    /// `[centre x, centre y, radius]`, metres, for a circle.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub circle_m: Option<[f64; 3]>,
    /// Vertices in order, metres, for a polygon.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub polygon_m: Option<Vec<[f64; 2]>>,
}

/// One drone's track.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DroneView {
    /// Display name, e.g. `D3`.
    pub name: String,
    /// Battery capacity, kWh.
    pub capacity_kwh: f64,
    /// Samples in time order; the last one is at the episode's end.
    pub samples: Vec<Sample>,
}

/// The state of a drone at one instant. Serialised as the array
/// `[t_s, x_m, y_m, battery_kwh, distance_m, state, target]` to keep pages small.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Position, metres east.
    pub x_m: f64,
    /// Position, metres north.
    pub y_m: f64,
    /// State of charge, kWh.
    pub battery_kwh: f64,
    /// Distance flown since the start, metres.
    pub distance_m: f64,
    /// What the drone does from this sample to the next (index into [`ViewData::states`]).
    pub state: u8,
    /// Customer index it is flying to or serving, or −1 (−2: flying home).
    pub target: i64,
}

impl Serialize for Sample {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(7)?;
        t.serialize_element(&self.t_s)?;
        t.serialize_element(&self.x_m)?;
        t.serialize_element(&self.y_m)?;
        t.serialize_element(&self.battery_kwh)?;
        t.serialize_element(&self.distance_m)?;
        t.serialize_element(&self.state)?;
        t.serialize_element(&self.target)?;
        t.end()
    }
}

/// One customer's order over the episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CustomerView {
    /// Delivery point, metres east.
    pub x_m: f64,
    /// Delivery point, metres north.
    pub y_m: f64,
    /// Label from the scenario, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// When the order arrived, seconds; absent if it never did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ordered_s: Option<f64>,
    /// When the package was delivered, seconds; absent if never.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub served_s: Option<f64>,
    /// Index of the drone that delivered it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub served_by: Option<u32>,
    /// Intervals `[from_s, to_s, drone]` during which a drone had claimed it.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<(f64, f64, u32)>,
}

/// What a marker stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerKind {
    /// The shield replaced the GPT's proposal.
    Override,
    /// The GPT's own answer went wrong: a malformed reply, or an executed proposal that led
    /// to an incident.
    Hallucination,
    /// Something went wrong that no GPT proposal caused directly.
    Incident,
}

/// An event marked on the map and the timeline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Marker {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Drone index.
    pub drone: u32,
    /// Where the drone was, metres east.
    pub x_m: f64,
    /// Where the drone was, metres north.
    pub y_m: f64,
    /// Category.
    pub kind: MarkerKind,
    /// One line saying what happened.
    pub what: String,
    /// `global` or `on_device`, for decisions of the LLM tiers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tier: Option<String>,
    /// What the GPT proposed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub proposal: Option<String>,
    /// What was carried out instead (or as well).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub executed: Option<String>,
    /// The shield layer that overrode (`rule`, `actor`, `critic`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layer: Option<String>,
    /// Constraints the proposal broke, as the shield saw them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<String>,
    /// The model's reply, shortened.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
}
