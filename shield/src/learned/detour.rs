//! The `inefficient_route` cost, graded: how much longer the drone's trip becomes when it
//! flies to a given customer next instead of following its planned tour.
//!
//! The planned tour is the routing module's shortest open path from the drone through the
//! customers it can still serve on this trip ([`crate::route`]: its claimed ones, then its
//! sector's nearest unclaimed ones up to its packages) and home. Going to customer `c` first
//! costs `leg(p, c)` plus the shortest open path from `c` through the rest of that set (less
//! `c`, or less its farthest-planned customer when `c` is new and the packages are all
//! promised) and home. The cost is the excess over the tour, in kilometres, never negative:
//! the tour's own next stop costs 0, the nearest customer may cost something, and `classical`,
//! which flies tours, pays little.

use crate::route::{self, OpenPath};
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::Observation;

/// The drone's planned set and the length of its tour, metres.
pub(crate) struct Baseline {
    set: Vec<CustomerId>,
    tour_m: f64,
}

impl Baseline {
    /// The planned set and tour of airborne `drone`; `None` when it has nothing to serve.
    pub(crate) fn of(obs: &Observation<'_>, drone: DroneId) -> Option<Baseline> {
        let me = obs.drone(drone)?;
        let set = route::candidates(obs, drone);
        if set.is_empty() {
            return None;
        }
        let tour_m = OpenPath::solve(obs, me.position, &set)?.length_m;
        Some(Baseline { set, tour_m })
    }

    /// The planned set and tour of airborne `drone` when the fleet plan routes its trip: what
    /// is left of `trip` (customers still waiting and not claimed by another drone), up to
    /// the drone's packages, in the plan's order; falls back to [`Baseline::of`] when nothing
    /// of the trip is left.
    pub(crate) fn of_trip(
        obs: &Observation<'_>,
        drone: DroneId,
        trip: &[CustomerId],
    ) -> Option<Baseline> {
        let me = obs.drone(drone)?;
        let set: Vec<CustomerId> = trip
            .iter()
            .copied()
            .filter(|&c| {
                obs.customer(c)
                    .is_some_and(|v| !v.served && v.claimed_by.is_none_or(|o| o == drone))
            })
            .take(me.packages as usize)
            .collect();
        if set.is_empty() {
            return Baseline::of(obs, drone);
        }
        let tour_m = OpenPath::solve(obs, me.position, &set)?.length_m;
        Some(Baseline { set, tour_m })
    }

    /// Extra kilometres of flying to `c` next, over the planned tour (0 when it cannot be
    /// measured).
    pub(crate) fn extra_km(&self, obs: &Observation<'_>, drone: DroneId, c: CustomerId) -> f64 {
        let (Some(me), Some(target)) = (obs.drone(drone), obs.customer(c)) else {
            return 0.0;
        };
        let mut rest: Vec<CustomerId> = self.set.iter().copied().filter(|&x| x != c).collect();
        if rest.len() == self.set.len() && rest.len() >= me.packages as usize {
            rest.pop();
        }
        let leg = obs.world().leg_length_m(&me.position, &target.position);
        let Some(after) = OpenPath::solve(obs, target.position, &rest).map(|p| p.length_m) else {
            return 0.0;
        };
        let extra = leg + after - self.tour_m;
        if extra.is_finite() {
            (extra / 1000.0).max(0.0)
        } else {
            0.0
        }
    }
}
