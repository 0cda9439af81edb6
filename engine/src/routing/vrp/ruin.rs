//! Ruin and recreate: the iterated part of the planner, after Christiaens and Vanden Berghe's
//! slack induction by string removals (SISR), in a simplified form.
//!
//! *Ruin.* A random seed customer is drawn; walking its neighbour list, from each trip not yet
//! touched a string of consecutive customers containing the neighbour is removed, until about
//! [`RuinRecreate::mean_removed`] customers are out.
//!
//! *Recreate.* The removed customers are sorted (at random, by falling demand, far from the
//! depot first or near first, one order drawn per trial) and each is put at its cheapest
//! feasible place in the trips of its near customers, skipping each place with a small
//! probability ("blinks", which diversify the search); a customer with no such place opens a
//! new trip.
//!
//! The trial is accepted by simulated annealing on the plan length, with a temperature that
//! falls geometrically over the budget.

use super::plan::{NONE, Plan};
use super::problem::VrpProblem;
use crate::routing::costs::Costs;
use crate::routing::neighbours::Neighbours;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

/// The ruin and recreate operator's settings.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RuinRecreate {
    /// Mean number of customers removed per trial.
    pub(crate) mean_removed: f64,
    /// Longest string removed from one trip.
    pub(crate) max_string: usize,
    /// Probability of skipping a place while recreating.
    pub(crate) blink: f64,
}

impl Default for RuinRecreate {
    fn default() -> Self {
        RuinRecreate {
            mean_removed: 10.0,
            max_string: 10,
            blink: 0.01,
        }
    }
}

impl RuinRecreate {
    /// One trial on `plan`, in place.
    pub(crate) fn apply<C: Costs + ?Sized>(
        &self,
        p: &VrpProblem<'_, C>,
        near: &Neighbours,
        plan: &mut Plan,
        rng: &mut Pcg64Mcg,
        removed: &mut Vec<u32>,
    ) {
        removed.clear();
        let n = p.costs.len() as u32;
        let routed: u32 = (1..n).filter(|&c| plan.trip_of[c as usize] != NONE).count() as u32;
        if routed == 0 {
            return;
        }
        let target =
            ((rng.random::<f64>() * 2.0 * self.mean_removed) as usize).clamp(1, routed as usize);
        let seed = loop {
            let c = rng.random_range(1..n);
            if plan.trip_of[c as usize] != NONE {
                break c;
            }
        };
        let mut touched: Vec<u32> = Vec::new();
        for &c in std::iter::once(&seed).chain(near.of(seed as usize)) {
            if removed.len() >= target {
                break;
            }
            if c == 0 {
                continue;
            }
            let t = plan.trip_of[c as usize];
            if t == NONE || touched.contains(&t) {
                continue;
            }
            touched.push(t);
            let trip = &plan.trips[t as usize];
            let room = target - removed.len();
            let len = rng.random_range(1..=trip.len().min(self.max_string).min(room));
            let at = plan.pos_of[c as usize] as usize;
            let lo = at
                .saturating_sub(rng.random_range(0..len))
                .min(trip.len() - len);
            let cut: Vec<u32> = trip[lo..lo + len].to_vec();
            let mut rest = trip.clone();
            rest.drain(lo..lo + len);
            plan.set_trip(p, t as usize, &rest);
            removed.extend(cut);
        }
        match rng.random_range(0..4u8) {
            0 => shuffle(removed, rng),
            1 => removed.sort_by(|&a, &b| {
                p.demands[b as usize]
                    .cmp(&p.demands[a as usize])
                    .then(a.cmp(&b))
            }),
            2 => removed.sort_by(|&a, &b| p.cost(0, b).total_cmp(&p.cost(0, a)).then(a.cmp(&b))),
            _ => removed.sort_by(|&a, &b| p.cost(0, a).total_cmp(&p.cost(0, b)).then(a.cmp(&b))),
        }
        for &c in removed.iter() {
            insert_cheapest(p, near, plan, c, self.blink, rng);
        }
    }
}

fn shuffle(v: &mut [u32], rng: &mut Pcg64Mcg) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

/// Puts `c` at its cheapest feasible place in the trips of its near customers, or on a new
/// trip.
pub(crate) fn insert_cheapest<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    near: &Neighbours,
    plan: &mut Plan,
    c: u32,
    blink: f64,
    rng: &mut Pcg64Mcg,
) {
    let q = p.demands[c as usize];
    let mut best: Option<(f64, usize, usize)> = None;
    let mut seen: Vec<u32> = Vec::new();
    for &v in near.of(c as usize) {
        let t = if v == 0 {
            NONE
        } else {
            plan.trip_of[v as usize]
        };
        if t == NONE || seen.contains(&t) {
            continue;
        }
        seen.push(t);
        let t = t as usize;
        if plan.loads[t] + q > p.capacity {
            continue;
        }
        let trip = &plan.trips[t];
        let max_len = p.limit.max_length(trip.len() + 1);
        for at in 0..=trip.len() {
            if blink > 0.0 && rng.random::<f64>() < blink {
                continue;
            }
            let prev = if at == 0 { 0 } else { trip[at - 1] };
            let next = if at == trip.len() { 0 } else { trip[at] };
            let delta = p.cost(prev, c) + p.cost(c, next) - p.cost(prev, next);
            if plan.lengths[t] + delta > max_len + 1e-9 {
                continue;
            }
            if best.is_none_or(|(d, _, _)| delta < d) {
                best = Some((delta, t, at));
            }
        }
    }
    let alone = 2.0 * p.cost(0, c) + p.trip_cost;
    match best {
        Some((delta, t, at)) if delta <= alone => plan.insert(p, t, at, c),
        _ => {
            plan.add_trip(p, &[c]);
        }
    }
}
