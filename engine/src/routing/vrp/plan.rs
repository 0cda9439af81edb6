//! The search's working solution: trips as stop lists, with each trip's load and length and
//! each customer's trip and position kept in step.

use super::problem::VrpProblem;
use crate::routing::costs::Costs;

/// Marks a customer that is on no trip.
pub(crate) const NONE: u32 = u32::MAX;

/// A set of trips over one problem. Empty trips may stay in the list until [`Plan::compact`].
#[derive(Clone, Debug, Default)]
pub(crate) struct Plan {
    pub(crate) trips: Vec<Vec<u32>>,
    pub(crate) loads: Vec<u32>,
    pub(crate) lengths: Vec<f64>,
    /// Per node: its trip, or [`NONE`].
    pub(crate) trip_of: Vec<u32>,
    /// Per node: its position in its trip.
    pub(crate) pos_of: Vec<u32>,
}

impl Plan {
    /// A plan with no trips for a problem of `nodes` nodes.
    pub(crate) fn empty(nodes: usize) -> Plan {
        Plan {
            trips: Vec::new(),
            loads: Vec::new(),
            lengths: Vec::new(),
            trip_of: vec![NONE; nodes],
            pos_of: vec![0; nodes],
        }
    }

    /// The trips as customer node indices, for a [`super::VrpSolution`].
    pub(crate) fn node_trips(&self) -> Vec<Vec<usize>> {
        self.trips
            .iter()
            .map(|t| t.iter().map(|&c| c as usize).collect())
            .collect()
    }

    /// The plan's objective: its length and the trip cost of every trip with stops.
    pub(crate) fn objective<C: Costs + ?Sized>(&self, p: &VrpProblem<'_, C>) -> f64 {
        self.trips
            .iter()
            .zip(&self.lengths)
            .map(|(t, &l)| p.trip_objective(t.len(), l))
            .sum()
    }

    /// Replaces trip `t` with `stops`, updating its load, length and the customers' places.
    pub(crate) fn set_trip<C: Costs + ?Sized>(
        &mut self,
        p: &VrpProblem<'_, C>,
        t: usize,
        stops: &[u32],
    ) {
        for &s in &self.trips[t] {
            if self.trip_of[s as usize] == t as u32 {
                self.trip_of[s as usize] = NONE;
            }
        }
        self.trips[t].clear();
        self.trips[t].extend_from_slice(stops);
        self.refresh(p, t);
    }

    /// Recomputes trip `t`'s load, length and positions from its stop list.
    pub(crate) fn refresh<C: Costs + ?Sized>(&mut self, p: &VrpProblem<'_, C>, t: usize) {
        self.loads[t] = p.load(&self.trips[t]);
        self.lengths[t] = p.trip_length(&self.trips[t]);
        for (i, &s) in self.trips[t].iter().enumerate() {
            self.trip_of[s as usize] = t as u32;
            self.pos_of[s as usize] = i as u32;
        }
    }

    /// Adds a trip and returns its index (reusing an empty slot when there is one).
    pub(crate) fn add_trip<C: Costs + ?Sized>(
        &mut self,
        p: &VrpProblem<'_, C>,
        stops: &[u32],
    ) -> usize {
        let t = match self.trips.iter().position(Vec::is_empty) {
            Some(t) => t,
            None => {
                self.trips.push(Vec::new());
                self.loads.push(0);
                self.lengths.push(0.0);
                self.trips.len() - 1
            }
        };
        self.set_trip(p, t, stops);
        t
    }

    /// Puts `customer` into trip `t` at position `at`.
    pub(crate) fn insert<C: Costs + ?Sized>(
        &mut self,
        p: &VrpProblem<'_, C>,
        t: usize,
        at: usize,
        customer: u32,
    ) {
        self.trips[t].insert(at, customer);
        self.refresh(p, t);
    }

    /// Drops empty trips and renumbers the rest, keeping their order.
    pub(crate) fn compact(&mut self) {
        let keep: Vec<usize> = (0..self.trips.len())
            .filter(|&t| !self.trips[t].is_empty())
            .collect();
        let trips: Vec<Vec<u32>> = keep
            .iter()
            .map(|&t| std::mem::take(&mut self.trips[t]))
            .collect();
        self.loads = keep.iter().map(|&t| self.loads[t]).collect();
        self.lengths = keep.iter().map(|&t| self.lengths[t]).collect();
        self.trips = trips;
        for (t, trip) in self.trips.iter().enumerate() {
            for (i, &s) in trip.iter().enumerate() {
                self.trip_of[s as usize] = t as u32;
                self.pos_of[s as usize] = i as u32;
            }
        }
    }

    /// Recomputes every length from scratch (the running sums drift by rounding).
    pub(crate) fn exact_length<C: Costs + ?Sized>(&self, p: &VrpProblem<'_, C>) -> f64 {
        self.trips.iter().map(|t| p.trip_length(t)).sum()
    }
}
