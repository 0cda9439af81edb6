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
//!
//! The planned tour and its legs come from [`Routes::planned`], the cache the hard layer's
//! fallback shares (one solve per drone and decision at most, often none). For sets of more
//! than [`crate::route::exact_stops`] customers the path after `c` is not solved again: it
//! is the planned tour with `c` (or the dropped customer) taken out, flown from `c`, an upper
//! bound on the shortest path found in `O(n)` per candidate.

use crate::route::{PlannedTour, Routes, candidates, exact_stops};
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::Observation;
use std::sync::Arc;

/// The drone's planned set, its legs and its tour: the shared solve of [`Routes::planned`].
pub(crate) struct Baseline {
    planned: Arc<PlannedTour>,
}

impl Baseline {
    /// The planned set and tour of airborne `drone`; `None` when it has nothing to serve.
    pub(crate) fn of(
        obs: &Observation<'_>,
        drone: DroneId,
        routes: &mut Routes,
    ) -> Option<Baseline> {
        Baseline::over(obs, drone, candidates(obs, drone), routes)
    }

    /// The planned set and tour of airborne `drone` when the fleet plan routes its trip: what
    /// is left of `trip` (customers still waiting and not claimed by another drone), up to
    /// the drone's packages, in the plan's order; falls back to [`Baseline::of`] when nothing
    /// of the trip is left.
    pub(crate) fn of_trip(
        obs: &Observation<'_>,
        drone: DroneId,
        trip: &[CustomerId],
        routes: &mut Routes,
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
            return Baseline::of(obs, drone, routes);
        }
        Baseline::over(obs, drone, set, routes)
    }

    fn over(
        obs: &Observation<'_>,
        drone: DroneId,
        set: Vec<CustomerId>,
        routes: &mut Routes,
    ) -> Option<Baseline> {
        let planned = routes.planned(obs, drone, set)?;
        Some(Baseline { planned })
    }

    /// Extra kilometres of flying to `c` next, over the planned tour (0 when it cannot be
    /// measured).
    pub(crate) fn extra_km(&self, obs: &Observation<'_>, drone: DroneId, c: CustomerId) -> f64 {
        let (Some(me), Some(target)) = (obs.drone(drone), obs.customer(c)) else {
            return 0.0;
        };
        let world = obs.world();
        let (set, legs) = (&self.planned.set, &self.planned.legs);
        // The nodes still to visit after `c`: the set less `c`, or less its last customer.
        let own = set.iter().position(|&x| x == c).map(|i| i + 1);
        let dropped = match own {
            Some(node) => Some(node),
            None if set.len() >= me.packages as usize => Some(set.len()),
            None => None,
        };
        let rest: Vec<usize> = (1..=set.len()).filter(|&n| Some(n) != dropped).collect();
        let leg = world.leg_length_m(&me.position, &target.position);
        let after = match own {
            Some(node) if set.len() <= exact_stops() => {
                legs.open_path(node, &rest, None).map(|p| p.length_m)
            }
            Some(node) => Some(self.along_tour(node, dropped, |n| legs.leg_m(node, n))),
            None => {
                let row: Vec<f64> = rest
                    .iter()
                    .chain(std::iter::once(&legs.home()))
                    .map(|&n| world.leg_length_m(&target.position, &legs.points[n]))
                    .collect();
                if row.iter().any(|x| !x.is_finite()) {
                    None
                } else if set.len() <= exact_stops() {
                    legs.open_path(0, &rest, Some(&row)).map(|p| p.length_m)
                } else {
                    let from_c = |n: usize| {
                        let at = rest.iter().position(|&r| r == n).unwrap_or(rest.len());
                        row[at]
                    };
                    Some(self.along_tour(0, dropped, from_c))
                }
            }
        };
        let Some(after) = after else {
            return 0.0;
        };
        let extra = leg + after - self.planned.length_m;
        if extra.is_finite() {
            (extra / 1000.0).max(0.0)
        } else {
            0.0
        }
    }

    /// The length of the planned tour less `skip`, flown from a start whose leg to a node is
    /// `first_leg`, metres.
    fn along_tour(
        &self,
        start: usize,
        skip: Option<usize>,
        first_leg: impl Fn(usize) -> f64,
    ) -> f64 {
        let mut order = self
            .planned
            .nodes
            .iter()
            .copied()
            .filter(|&n| Some(n) != skip && n != start);
        let legs = &self.planned.legs;
        let home = legs.home();
        let Some(first) = order.next() else {
            return first_leg(home);
        };
        let mut length = first_leg(first);
        let mut at = first;
        for n in order {
            length += legs.leg_m(at, n);
            at = n;
        }
        length + legs.leg_m(at, home)
    }
}
