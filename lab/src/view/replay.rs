//! Replays a trace against its world: each drone's position, battery and distance at every
//! phase boundary, each customer's order, claims and delivery, and the markers.
//!
//! The trace records decisions and phase starts but not every phase end (arriving at a
//! customer or over the warehouse has no record of its own), so the replay runs the same
//! phase arithmetic as the engine: durations from the aircraft model rounded to ticks by
//! [`SimDuration::from_secs_f64`], energy and distance pro rata of elapsed ticks. Every battery
//! recorded in the trace must agree with the replay's own (else the trace belongs to other
//! settings) and then replaces it. Positions follow the shortest path around no-fly zones
//! (the path whose length the engine charges); the engine itself keeps only the end points,
//! which differs only for a drone lost mid-leg.

use super::ViewError;
use super::data::{CustomerView, DroneView, Marker};
use super::notes::{Decision, Spot};
use super::round;
use super::scene::metres;
use super::track::{DroneState, Phase, Then, Track};
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::CustomerId;
use safegpt_engine::time::SimTime;
use safegpt_engine::trace::{TraceKind, TraceRecord};
use safegpt_engine::world::World;

/// Relative tolerance when checking a recorded leg length against the world, metres per metre.
const LEG_TOLERANCE: f64 = 1e-6;

/// Largest gap allowed between a recorded battery and the replay's, share of capacity.
const BATTERY_TOLERANCE: f64 = 1e-6;

/// Who holds a claim on a customer since when.
#[derive(Clone, Copy, Debug)]
struct Claim {
    drone: u32,
    since: SimTime,
}

/// The moving parts of one episode, rebuilt from its trace.
pub(crate) struct Replayed {
    pub drones: Vec<DroneView>,
    pub customers: Vec<CustomerView>,
    pub markers: Vec<Marker>,
    pub end_s: f64,
    pub end_reason: String,
}

/// Replays `trace` in `world`; `customers` are the delivery points and labels in id order,
/// `aircraft_of` the aircraft index of each drone, `charger_power_w` the pad power.
pub(crate) fn replay(
    world: &World,
    customers: &[(Point, Option<String>)],
    aircraft_of: &[usize],
    charger_power_w: f64,
    trace: &[TraceRecord],
) -> Result<Replayed, ViewError> {
    let points: Vec<Point> = customers.iter().map(|c| c.0).collect();
    let home = world.warehouse();
    let mut tracks: Vec<Track> = aircraft_of
        .iter()
        .map(|&a| {
            let model = world.aircraft[a].clone();
            let battery_j = model.spec.battery.initial_fraction * model.capacity_j();
            Track {
                model,
                state: DroneState::Ready,
                battery_j,
                distance_m: 0.0,
                phase: Phase::still(SimTime::ZERO, home),
                target: -1,
                last_decision: None,
                samples: Vec::new(),
            }
        })
        .collect();
    for t in &mut tracks {
        t.sample(SimTime::ZERO);
    }
    let mut views: Vec<CustomerView> = customers
        .iter()
        .map(|(p, label)| CustomerView {
            x_m: metres(p.x),
            y_m: metres(p.y),
            label: label.clone(),
            ordered_s: None,
            served_s: None,
            served_by: None,
            claims: Vec::new(),
        })
        .collect();
    let mut claims: Vec<Option<Claim>> = vec![None; customers.len()];
    let mut markers = Vec::new();
    let mut end: Option<(SimTime, String)> = None;
    let mut last_t = SimTime::ZERO;

    for (i, rec) in trace.iter().enumerate() {
        let line = i + 1;
        let now = SimTime(rec.t_us);
        if now < last_t {
            return Err(ViewError::OutOfOrder { line });
        }
        last_t = now;
        let customer = |c: CustomerId| -> Result<usize, ViewError> {
            (c.index() < points.len())
                .then_some(c.index())
                .ok_or(ViewError::UnknownCustomer {
                    line,
                    customer: c.0,
                })
        };
        let release =
            |claims: &mut Vec<Option<Claim>>, views: &mut [CustomerView], c: usize, d: u32| {
                if let Some(cl) = claims[c].filter(|cl| cl.drone == d) {
                    views[c]
                        .claims
                        .push((cl.since.as_secs_f64(), now.as_secs_f64(), d));
                    claims[c] = None;
                }
            };
        let Some(d) = rec.drone else {
            match &rec.kind {
                TraceKind::OrderArrived { customer: c } => {
                    let c = customer(*c)?;
                    views[c].ordered_s.get_or_insert(now.as_secs_f64());
                }
                TraceKind::EpisodeEnd { reason } => {
                    end = Some((now, reason.clone()));
                    break;
                }
                _ => {}
            }
            continue;
        };
        let di = d.index();
        if di >= tracks.len() {
            return Err(ViewError::UnknownDrone { line, drone: d.0 });
        }
        let track = &mut tracks[di];
        track.settle(now, world, &points);
        if let Some(b) = rec.battery_j {
            // The replay's own figure must agree: another aircraft, charger or step length
            // shows up here even when every leg length fits.
            let tolerance_j = BATTERY_TOLERANCE * track.model.capacity_j();
            if (track.battery_j - b).abs() > tolerance_j {
                return Err(ViewError::BatteryMismatch {
                    line,
                    drone: d.0,
                    recorded_kwh: b / JOULES_PER_KWH,
                    replayed_kwh: track.battery_j / JOULES_PER_KWH,
                });
            }
            track.battery_j = b;
        }
        let spot = Spot {
            t_s: now.as_secs_f64(),
            drone: d.0,
            x_m: metres(track.position().x),
            y_m: metres(track.position().y),
        };
        match &rec.kind {
            TraceKind::SectorDecision { decision, note } => {
                let dec = Decision::read(decision.to_string(), note.as_ref());
                markers.extend(dec.marker(spot));
                track.last_decision = Some(dec);
            }
            TraceKind::StopDecision { decision, note } => {
                let dec = Decision::read(decision.to_string(), note.as_ref());
                markers.extend(dec.marker(spot));
                track.last_decision = Some(dec);
            }
            TraceKind::InvalidAction { reason } => {
                let what = format!("invalid action ({reason:?})").to_lowercase();
                markers.push(Decision::incident(track.last_decision.as_ref(), spot, what));
            }
            TraceKind::TakeOff { .. } => {
                let (s, e) = (
                    track.model.spec.phases.takeoff_s,
                    track.model.takeoff_energy_j(),
                );
                track.start(
                    now,
                    DroneState::TakingOff,
                    s,
                    e,
                    0.0,
                    vec![home],
                    Then::Nothing,
                );
            }
            TraceKind::Depart {
                customer: c,
                distance_m,
            } => {
                let ci = customer(*c)?;
                let to = points[ci];
                check_leg(world, line, d.0, &track.position(), &to, *distance_m)?;
                let path = leg_path(world, &track.position(), &to);
                let (s, e) = (
                    track.model.leg_time_s(*distance_m),
                    track.model.leg_energy_j(*distance_m),
                );
                track.start(
                    now,
                    DroneState::Flying,
                    s,
                    e,
                    *distance_m,
                    path,
                    Then::Drop(*c),
                );
                track.target = ci as i64;
                let waiting = views[ci].ordered_s.is_some() && views[ci].served_s.is_none();
                if waiting && claims[ci].is_none() {
                    claims[ci] = Some(Claim {
                        drone: d.0,
                        since: now,
                    });
                }
            }
            TraceKind::ReturnHome { distance_m } => {
                check_leg(world, line, d.0, &track.position(), &home, *distance_m)?;
                let path = leg_path(world, &track.position(), &home);
                let (s, e) = (
                    track.model.leg_time_s(*distance_m),
                    track.model.leg_energy_j(*distance_m),
                );
                track.start(
                    now,
                    DroneState::Returning,
                    s,
                    e,
                    *distance_m,
                    path,
                    Then::Land,
                );
                track.target = -2;
            }
            TraceKind::Delivered { customer: c } => {
                let ci = customer(*c)?;
                release(&mut claims, &mut views, ci, d.0);
                views[ci].served_s = Some(now.as_secs_f64());
                views[ci].served_by = Some(d.0);
                track.hold(now, DroneState::Hovering);
                track.target = -1;
            }
            TraceKind::DuplicateVisit { customer: c } | TraceKind::NoPackage { customer: c } => {
                let ci = customer(*c)?;
                release(&mut claims, &mut views, ci, d.0);
                let what = match rec.kind {
                    TraceKind::DuplicateVisit { .. } => format!("duplicate visit to {c}"),
                    _ => format!("visit to {c} with no package on board"),
                };
                markers.push(Decision::incident(track.last_decision.as_ref(), spot, what));
                track.target = -1;
                if track.state == DroneState::Dropping && track.phase_start() < now {
                    // Another drone delivered first while this one was dropping.
                    track.hold(now, DroneState::Hovering);
                } else {
                    // A wasted visit costs one hover step (the engine's progress rule).
                    track.hover_step(now, world.step_s);
                }
            }
            TraceKind::HoverIdle => track.hover_step(now, world.step_s),
            TraceKind::GroundIdle => track.hold(now, DroneState::GroundIdle),
            TraceKind::Landed => {
                track.hold(now, DroneState::Ready);
                track.target = -1;
            }
            TraceKind::ChargeQueued => track.hold(now, DroneState::Queued),
            TraceKind::ChargeStart { energy_j } => {
                let s = energy_j / charger_power_w;
                track.start(
                    now,
                    DroneState::Charging,
                    s,
                    -energy_j,
                    0.0,
                    Vec::new(),
                    Then::Nothing,
                );
            }
            TraceKind::ChargeDone => track.hold(now, DroneState::Ready),
            TraceKind::Lost | TraceKind::Inactive => {
                if let Ok(ci) = usize::try_from(track.target) {
                    release(&mut claims, &mut views, ci, d.0);
                }
                let (state, what) = match rec.kind {
                    TraceKind::Lost => (DroneState::Lost, "battery empty in flight: drone lost"),
                    _ => (
                        DroneState::Inactive,
                        "battery empty on landing: drone grounded",
                    ),
                };
                markers.push(Decision::incident(
                    track.last_decision.as_ref(),
                    spot,
                    what.to_string(),
                ));
                track.battery_j = 0.0;
                track.hold(now, state);
                track.target = -1;
            }
            TraceKind::OrderArrived { .. } | TraceKind::EpisodeEnd { .. } => {}
        }
        track.sample(now);
    }

    let (end_t, end_reason) = end.ok_or(ViewError::Unfinished)?;
    for track in &mut tracks {
        track.settle(end_t, world, &points);
        track.sample(end_t);
    }
    for (c, claim) in claims.iter().enumerate() {
        if let Some(cl) = claim {
            views[c]
                .claims
                .push((cl.since.as_secs_f64(), end_t.as_secs_f64(), cl.drone));
        }
    }
    Ok(Replayed {
        drones: tracks
            .into_iter()
            .enumerate()
            .map(|(i, t)| DroneView {
                name: format!("D{i}"),
                capacity_kwh: round(t.model.capacity_kwh(), 4),
                samples: t.samples,
            })
            .collect(),
        customers: views,
        markers,
        end_s: end_t.as_secs_f64(),
        end_reason,
    })
}

/// The corners and end of the flight from `a` to `b` (without `a`).
fn leg_path(world: &World, a: &Point, b: &Point) -> Vec<Point> {
    let mut way = world
        .paths
        .as_ref()
        .and_then(|p| p.path(a, b).ok())
        .map(|p| p.waypoints)
        .unwrap_or_else(|| vec![*a, *b]);
    way.remove(0);
    way
}

/// Checks that a recorded leg has the length this world gives it: the cheapest test that
/// the trace and the scenario (and its seed) belong together.
fn check_leg(
    world: &World,
    line: usize,
    drone: u32,
    a: &Point,
    b: &Point,
    recorded_m: f64,
) -> Result<(), ViewError> {
    let expected_m = world.leg_length_m(a, b);
    if (expected_m - recorded_m).abs() > LEG_TOLERANCE * expected_m.max(1.0) {
        return Err(ViewError::Mismatch {
            line,
            drone,
            recorded_m,
            expected_m,
        });
    }
    Ok(())
}
