//! One drone during a replay: its current phase, mirroring the engine's arithmetic, and the
//! samples it leaves behind.

use super::data::Sample;
use super::notes::Decision;
use super::round;
use super::scene::metres;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::{Point, distance};
use safegpt_engine::ids::CustomerId;
use safegpt_engine::time::{SimDuration, SimTime};
use safegpt_engine::world::World;

/// What a drone does between two samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum DroneState {
    /// On the ground at the warehouse, waiting for a sector.
    Ready,
    /// On the ground after an `idle` answer.
    GroundIdle,
    /// Take-off hover.
    TakingOff,
    /// Flying to a customer.
    Flying,
    /// Drop hover over a customer.
    Dropping,
    /// Hovering in place (an `idle` answer, or between a drop and the next leg).
    Hovering,
    /// Flying back to the warehouse.
    Returning,
    /// Landing hover.
    Landing,
    /// Waiting for a free charging pad.
    Queued,
    /// On a charging pad.
    Charging,
    /// Battery empty in flight.
    Lost,
    /// Battery empty on landing.
    Inactive,
}

impl DroneState {
    /// Every state, in code order.
    pub(super) const ALL: [DroneState; 12] = [
        DroneState::Ready,
        DroneState::GroundIdle,
        DroneState::TakingOff,
        DroneState::Flying,
        DroneState::Dropping,
        DroneState::Hovering,
        DroneState::Returning,
        DroneState::Landing,
        DroneState::Queued,
        DroneState::Charging,
        DroneState::Lost,
        DroneState::Inactive,
    ];

    /// The name the page shows.
    pub(super) fn name(self) -> &'static str {
        match self {
            DroneState::Ready => "ready",
            DroneState::GroundIdle => "ground idle",
            DroneState::TakingOff => "taking off",
            DroneState::Flying => "flying",
            DroneState::Dropping => "dropping",
            DroneState::Hovering => "hovering",
            DroneState::Returning => "returning",
            DroneState::Landing => "landing",
            DroneState::Queued => "queued",
            DroneState::Charging => "charging",
            DroneState::Lost => "lost",
            DroneState::Inactive => "grounded",
        }
    }

    pub(super) fn code(self) -> u8 {
        self as u8
    }
}

/// What follows a phase when it ends without a record of its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Then {
    Nothing,
    /// Arrived at the customer: the drop hover starts.
    Drop(CustomerId),
    /// Arrived over the warehouse: the landing hover starts.
    Land,
}

/// A drone's current phase, mirroring the engine's: linear in time from `start` to `end`.
#[derive(Clone, Debug)]
pub(super) struct Phase {
    start: SimTime,
    end: SimTime,
    /// Energy drawn over the whole phase, joules (negative when charging).
    energy_j: f64,
    /// Distance charged over the whole phase, metres.
    distance_m: f64,
    /// The way flown: start point, corners around no-fly zones, end point.
    path: Vec<Point>,
    then: Then,
}

impl Phase {
    pub(super) fn still(at: SimTime, p: Point) -> Phase {
        Phase {
            start: at,
            end: at,
            energy_j: 0.0,
            distance_m: 0.0,
            path: vec![p],
            then: Then::Nothing,
        }
    }

    fn fraction_at(&self, t: SimTime) -> f64 {
        if self.end <= self.start {
            return 1.0;
        }
        let done = t.0.clamp(self.start.0, self.end.0) - self.start.0;
        done as f64 / (self.end.0 - self.start.0) as f64
    }

    /// Cumulative lengths along the path, metres (first 0, last the path length).
    fn cumulative(&self) -> Vec<f64> {
        let mut acc = vec![0.0];
        for w in self.path.windows(2) {
            acc.push(acc[acc.len() - 1] + distance(&w[0], &w[1]));
        }
        acc
    }

    /// The point a share `f` of the way along the path.
    fn point_at(&self, f: f64) -> Point {
        let cum = self.cumulative();
        let total = cum[cum.len() - 1];
        if total <= 0.0 || f >= 1.0 {
            return self.path[self.path.len() - 1];
        }
        let want = total * f;
        for i in 1..self.path.len() {
            if cum[i] >= want {
                let seg = cum[i] - cum[i - 1];
                let g = if seg > 0.0 {
                    (want - cum[i - 1]) / seg
                } else {
                    1.0
                };
                return self.path[i - 1] + (self.path[i] - self.path[i - 1]) * g;
            }
        }
        self.path[self.path.len() - 1]
    }
}

/// A drone during the replay.
pub(super) struct Track {
    pub(super) model: AircraftModel,
    pub(super) state: DroneState,
    /// Battery at the start of the current phase, joules.
    pub(super) battery_j: f64,
    /// Distance flown up to the start of the current phase, metres.
    pub(super) distance_m: f64,
    pub(super) phase: Phase,
    /// Customer index flown to or served, −1 for none, −2 for home.
    pub(super) target: i64,
    /// The last decision, to blame incidents on.
    pub(super) last_decision: Option<Decision>,
    pub(super) samples: Vec<Sample>,
}

impl Track {
    pub(super) fn position(&self) -> Point {
        self.phase.path[0]
    }

    /// Records the drone's state now; a sample at the same instant as the last replaces it.
    pub(super) fn sample(&mut self, t: SimTime) {
        self.sample_at(t, self.position());
    }

    fn sample_at(&mut self, t: SimTime, p: Point) {
        let s = Sample {
            t_s: t.as_secs_f64(),
            x_m: metres(p.x),
            y_m: metres(p.y),
            battery_kwh: round(self.battery_j / JOULES_PER_KWH, 4),
            distance_m: round(self.distance_m, 2),
            state: self.state.code(),
            target: self.target,
        };
        match self.samples.last_mut() {
            Some(last) if last.t_s == s.t_s => *last = s,
            _ => self.samples.push(s),
        }
    }

    /// Brings the phase up to `t`: first completes phases that end by `t` and have a
    /// follow-up, then settles the current one pro rata, leaving a sample at every corner.
    pub(super) fn settle(&mut self, t: SimTime, world: &World, customers: &[Point]) {
        while self.phase.then != Then::Nothing && self.phase.end <= t {
            let end = self.phase.end;
            self.settle_within(end);
            match self.phase.then {
                Then::Drop(c) => {
                    let at = customers[c.index()];
                    let (s, e) = (self.model.spec.phases.drop_s, self.model.drop_energy_j());
                    self.start(
                        end,
                        DroneState::Dropping,
                        s,
                        e,
                        0.0,
                        vec![at],
                        Then::Nothing,
                    );
                }
                Then::Land => {
                    let home = world.warehouse();
                    let (s, e) = (
                        self.model.spec.phases.landing_s,
                        self.model.landing_energy_j(),
                    );
                    self.start(
                        end,
                        DroneState::Landing,
                        s,
                        e,
                        0.0,
                        vec![home],
                        Then::Nothing,
                    );
                }
                Then::Nothing => {}
            }
            self.sample(end);
        }
        self.settle_within(t);
    }

    fn settle_within(&mut self, t: SimTime) {
        let ph = &self.phase;
        if t <= ph.start {
            return;
        }
        let f = ph.fraction_at(t);
        let cum = ph.cumulative();
        let total = cum[cum.len() - 1];
        let span = (ph.end.0 - ph.start.0) as f64;
        // The inner corners passed by `t`, with the share of the way at each.
        let inner = ph.path.len().saturating_sub(2);
        let corners: Vec<(SimTime, Point, f64)> = ph
            .path
            .iter()
            .zip(&cum)
            .skip(1)
            .take(inner)
            .map(|(p, c)| (*p, c / total))
            .filter(|(_, g)| *g < f)
            .map(|(p, g)| (SimTime(ph.start.0 + (span * g).round() as u64), p, g))
            .collect();
        let (b0, d0, e, dist) = (self.battery_j, self.distance_m, ph.energy_j, ph.distance_m);
        for (at, p, g) in corners {
            self.battery_j = (b0 - e * g).max(0.0);
            self.distance_m = d0 + dist * g;
            self.sample_at(at, p);
        }
        let ph = &self.phase;
        let here = ph.point_at(f);
        let rest: Vec<Point> = std::iter::once(here)
            .chain(
                ph.path
                    .iter()
                    .zip(&cum)
                    .skip(1)
                    .filter(|(_, c)| **c / total.max(f64::MIN_POSITIVE) > f)
                    .map(|(p, _)| *p),
            )
            .collect();
        self.battery_j = (b0 - e * f).max(0.0);
        self.distance_m = d0 + dist * f;
        self.phase = Phase {
            start: t,
            end: ph.end.max(t),
            energy_j: e * (1.0 - f),
            distance_m: dist * (1.0 - f),
            path: rest,
            then: ph.then,
        };
    }

    /// One decision step of hovering in place from `now`, `step_s` seconds (the engine's
    /// hover step after an idle decision or a wasted visit).
    pub(super) fn hover_step(&mut self, now: SimTime, step_s: f64) {
        let e = self.model.hover_energy_j(step_s);
        self.start(
            now,
            DroneState::Hovering,
            step_s,
            e,
            0.0,
            Vec::new(),
            Then::Nothing,
        );
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn start(
        &mut self,
        now: SimTime,
        state: DroneState,
        duration_s: f64,
        energy_j: f64,
        distance_m: f64,
        path_after_start: Vec<Point>,
        then: Then,
    ) {
        let from = self.position();
        let mut path = vec![from];
        path.extend(path_after_start);
        if path.len() == 2 && path[0] == path[1] {
            path.pop();
        }
        self.state = state;
        self.phase = Phase {
            start: now,
            end: now + SimDuration::from_secs_f64(duration_s),
            energy_j,
            distance_m,
            path,
            then,
        };
    }

    /// When the current phase began.
    pub(super) fn phase_start(&self) -> SimTime {
        self.phase.start
    }

    pub(super) fn hold(&mut self, now: SimTime, state: DroneState) {
        self.state = state;
        self.phase = Phase::still(now, self.position());
    }
}
