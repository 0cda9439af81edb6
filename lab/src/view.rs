//! The episode viewer: one self-contained HTML page that animates an episode (or two, on a
//! shared clock) from its trace.
//!
//! The trace names customers and drones by id only, so the page's data are rebuilt from the
//! scenario the episode ran (with the seed it ran with) plus the trace: the map and the
//! customers' positions come from the scenario, every drone's track from replaying the trace
//! (`view/replay.rs`), and the markers from the decision notes (`view/notes.rs`). The page itself
//! (`viewer.html`, `viewer.css`, `viewer.js`, compiled in) loads nothing from anywhere.
//!
//! ```
//! use safegpt_policies::Greedy;
//! use safegpt_engine::scenario::Scenario;
//! use safegpt_engine::sim::{SimOptions, Simulation};
//!
//! let mut scenario = Scenario::paper();
//! scenario.fleet[0].count = 2;
//! scenario.customers.generated[0].count = Some(6);
//! let outcome = Simulation::new(&scenario, SimOptions { trace: true })
//!     .unwrap()
//!     .run_to_end(&mut Greedy);
//! let episode = safegpt_lab::view::episode_view(&scenario, &outcome.trace, "greedy").unwrap();
//! assert_eq!(episode.drones.len(), 2);
//! let html = safegpt_lab::view::render_html(&[episode]).unwrap();
//! assert!(html.starts_with("<!DOCTYPE html>"));
//! ```

mod data;
mod html;
mod notes;
mod replay;
mod scene;
mod track;

pub use data::{
    CustomerView, DroneView, EpisodeView, FORMAT_VERSION, Marker, MarkerKind, OriginView, Sample,
    SectorView, ViewData, WorldView, ZoneView,
};

use safegpt_engine::demand;
use safegpt_engine::scenario::{Scenario, ScenarioError};
use safegpt_engine::trace::TraceRecord;
use safegpt_engine::world::World;
use thiserror::Error;

/// Why a page could not be built.
#[derive(Debug, Error)]
pub enum ViewError {
    /// The scenario is invalid.
    #[error("invalid scenario: {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Scenario(Vec<ScenarioError>),
    /// A line of the trace is not a trace record.
    #[error("trace line {line}: {message}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What the JSON parser said.
        message: String,
    },
    /// Records go back in time.
    #[error("trace line {line}: time goes backwards")]
    OutOfOrder {
        /// 1-based record number.
        line: usize,
    },
    /// A record names a drone the scenario does not have.
    #[error("trace line {line}: drone D{drone} is not in the scenario's fleet")]
    UnknownDrone {
        /// 1-based record number.
        line: usize,
        /// The drone's index.
        drone: u32,
    },
    /// A record names a customer the scenario does not have.
    #[error("trace line {line}: customer C{customer} is not in the scenario")]
    UnknownCustomer {
        /// 1-based record number.
        line: usize,
        /// The customer's index.
        customer: u32,
    },
    /// A leg's recorded length does not fit the scenario's geometry: the trace comes from
    /// another scenario, another seed or other `--set` overrides.
    #[error(
        "trace line {line}: drone D{drone} flew {recorded_m:.3} m where this scenario gives \
         {expected_m:.3} m; the trace was recorded with another scenario, seed or --set"
    )]
    Mismatch {
        /// 1-based record number.
        line: usize,
        /// The drone's index.
        drone: u32,
        /// Leg length in the trace, metres.
        recorded_m: f64,
        /// Leg length in this scenario, metres.
        expected_m: f64,
    },
    /// A recorded battery does not follow from the scenario's aircraft, chargers and step
    /// length: the trace was recorded with other settings.
    #[error(
        "trace line {line}: drone D{drone} has {recorded_kwh:.4} kWh where this scenario gives \
         {replayed_kwh:.4} kWh; the trace was recorded with another aircraft, charger or --set"
    )]
    BatteryMismatch {
        /// 1-based record number.
        line: usize,
        /// The drone's index.
        drone: u32,
        /// Battery in the trace, kWh.
        recorded_kwh: f64,
        /// Battery the replay reached, kWh.
        replayed_kwh: f64,
    },
    /// The trace stops before its `episode_end` record.
    #[error("the trace has no episode_end record (is it cut short?)")]
    Unfinished,
    /// Nothing to show.
    #[error("no episode to show")]
    NoEpisodes,
}

/// Parses a trace in JSON lines (blank lines are skipped).
pub fn parse_trace(text: &str) -> Result<Vec<TraceRecord>, ViewError> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| ViewError::Parse {
                line: i + 1,
                message: e.to_string(),
            })
        })
        .collect()
}

/// Builds the page data of one episode: `scenario` must be the one it ran, with the seed it
/// ran with; `policy` is the name shown.
pub fn episode_view(
    scenario: &Scenario,
    trace: &[TraceRecord],
    policy: &str,
) -> Result<EpisodeView, ViewError> {
    scenario.validate().map_err(ViewError::Scenario)?;
    let world = World::new(scenario);
    let customers: Vec<_> = demand::generate(scenario)
        .into_iter()
        .map(|c| (c.position, c.label))
        .collect();
    let aircraft_of: Vec<usize> = scenario
        .fleet
        .iter()
        .flat_map(|g| std::iter::repeat_n(g.aircraft, g.count as usize))
        .collect();
    let moving = replay::replay(
        &world,
        &customers,
        &aircraft_of,
        scenario.chargers.power_w,
        trace,
    )?;
    Ok(EpisodeView {
        title: format!("{} · {} · seed {}", scenario.name, policy, scenario.seed),
        scenario: scenario.name.clone(),
        policy: policy.to_string(),
        seed: scenario.seed,
        end_s: moving.end_s,
        end_reason: moving.end_reason,
        world: scene::world_view(scenario),
        drones: moving.drones,
        customers: moving.customers,
        markers: moving.markers,
        safety: Vec::new(),
    })
}

/// The page showing `episodes` side by side on one clock. The same episodes always give the
/// same bytes.
pub fn render_html(episodes: &[EpisodeView]) -> Result<String, ViewError> {
    if episodes.is_empty() {
        return Err(ViewError::NoEpisodes);
    }
    let data = ViewData {
        format: FORMAT_VERSION,
        states: track::DroneState::ALL.iter().map(|s| s.name()).collect(),
        episodes: episodes.to_vec(),
    };
    Ok(html::page(&data))
}

/// `v` rounded to `decimals` places (for compact pages; never used in the simulation).
pub(crate) fn round(v: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    let r = (v * scale).round() / scale;
    if r == 0.0 { 0.0 } else { r }
}
