//! The first plan: Clarke and Wright's parallel savings, over the near pairs only.
//!
//! Every customer starts on a trip of its own. Joining the trips that end at `i` and start at
//! `j` saves `c(0, i) + c(0, j) − c(i, j)`; the pairs are taken in falling order of saving and
//! joined when both are trip ends, the trips differ, and the joined trip is feasible. Only
//! pairs in each other's neighbour lists are considered, so the list has `O(n k)` entries and
//! the construction scales to tens of thousands of customers.

use super::plan::{NONE, Plan};
use super::problem::VrpProblem;
use crate::routing::costs::Costs;
use crate::routing::neighbours::Neighbours;

/// The savings plan over the servable customers.
pub(crate) fn savings<C: Costs + ?Sized>(p: &VrpProblem<'_, C>, near: &Neighbours) -> Plan {
    let n = p.costs.len();
    let mut plan = Plan::empty(n);
    for c in 1..n as u32 {
        if p.servable(c as usize) {
            plan.add_trip(p, &[c]);
        }
    }
    let mut pairs: Vec<(f64, u32, u32)> = Vec::new();
    for i in 1..n as u32 {
        for &j in near.of(i as usize) {
            if j > i && plan.trip_of[i as usize] != NONE && plan.trip_of[j as usize] != NONE {
                let s = p.cost(0, i) + p.cost(0, j) - p.cost(i, j);
                if s > 0.0 {
                    pairs.push((s, i, j));
                }
            }
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut joined = Vec::new();
    for (_, i, j) in pairs {
        let (ti, tj) = (
            plan.trip_of[i as usize] as usize,
            plan.trip_of[j as usize] as usize,
        );
        if ti == tj || plan.loads[ti] + plan.loads[tj] > p.capacity {
            continue;
        }
        let (a, b) = (&plan.trips[ti], &plan.trips[tj]);
        let (i_first, i_last) = (a[0] == i, a[a.len() - 1] == i);
        let (j_first, j_last) = (b[0] == j, b[b.len() - 1] == j);
        joined.clear();
        if i_last && j_first {
            joined.extend(a.iter().chain(b));
        } else if i_first && j_last {
            joined.extend(b.iter().chain(a));
        } else if i_last && j_last {
            joined.extend(a.iter().chain(b.iter().rev()));
        } else if i_first && j_first {
            joined.extend(a.iter().rev().chain(b));
        } else {
            continue;
        }
        let length = p.trip_length(&joined);
        if !p.fits(joined.len(), plan.loads[ti] + plan.loads[tj], length) {
            continue;
        }
        plan.set_trip(p, tj, &[]);
        plan.set_trip(p, ti, &joined);
    }
    plan.compact();
    plan
}
