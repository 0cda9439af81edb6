//! Local search over a plan's trips: moves between trips and inside one, each tried on the
//! customers near each customer (granular neighbourhoods), first improvement, until no move
//! shortens the plan.
//!
//! For a customer `u` and a near customer `v`:
//! - *relocate* (Or-opt): a string of 1 to 3 customers starting at `u` moves next to `v`,
//!   before or after it, kept or reversed, in `v`'s trip or in its own;
//! - *swap* and *cross-exchange*: strings of 1 or 2 customers at `u` and at `v` trade places
//!   between their trips;
//! - *2-opt\**: the trips of `u` and `v` exchange their tails after `u` and `v` (or `u` is
//!   joined to `v` and the two heads and tails are reconnected reversed);
//! - *2-opt* inside a trip: the stretch between `u` and `v` is reversed.
//!
//! Every candidate is measured exactly on the trips it rebuilds and kept only if it is
//! feasible (capacity and trip limit) and shorter, so the search never lengthens a plan.
//! Afterwards each trip of at most [`EXACT_STOPS`] stops is ordered optimally.

use super::plan::{NONE, Plan};
use super::problem::VrpProblem;
use crate::routing::costs::Costs;
use crate::routing::exact::exact_closed;
use crate::routing::neighbours::Neighbours;

/// Trips of at most this many stops are reordered with the exact solver.
pub const EXACT_STOPS: usize = 12;

/// Improvements smaller than this are not moves (they would let rounding cycle).
const EPS: f64 = 1e-7;

/// Where two customers are: their trips and positions.
struct Places {
    tu: usize,
    tv: usize,
    pu: usize,
    pv: usize,
}

impl Places {
    fn of(plan: &Plan, u: u32, v: u32) -> Places {
        Places {
            tu: plan.trip_of[u as usize] as usize,
            tv: plan.trip_of[v as usize] as usize,
            pu: plan.pos_of[u as usize] as usize,
            pv: plan.pos_of[v as usize] as usize,
        }
    }
}

/// A candidate: the new stop lists of one or two trips.
struct Scratch {
    a: Vec<u32>,
    b: Vec<u32>,
}

/// Improves `plan` until no move applies; returns how many moves were made.
pub(crate) fn improve<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    near: &Neighbours,
    plan: &mut Plan,
) -> u64 {
    let all: Vec<u32> = (1..p.costs.len() as u32).collect();
    improve_around(p, near, plan, &all)
}

/// Improves `plan` starting from the customers `focus`: each is examined against its near
/// customers, and the customers of every trip a move changes are examined again, until none
/// has a move (don't-look bits). With every customer in `focus` this is a full local search;
/// with a few, a repair that stays local. Returns how many moves were made.
pub(crate) fn improve_around<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    near: &Neighbours,
    plan: &mut Plan,
    focus: &[u32],
) -> u64 {
    let mut s = Scratch {
        a: Vec::new(),
        b: Vec::new(),
    };
    let mut queued = vec![false; p.costs.len()];
    let mut queue = std::collections::VecDeque::new();
    for &u in focus {
        if !queued[u as usize] {
            queued[u as usize] = true;
            queue.push_back(u);
        }
    }
    let mut moves = 0;
    let mut changed: Vec<usize> = Vec::new();
    // Every move shortens the plan by more than EPS, so the search ends; the cap only guards
    // against a cycle should that ever fail.
    let cap = 1000 * p.costs.len() as u64;
    while let Some(u) = queue.pop_front() {
        if moves >= cap {
            break;
        }
        queued[u as usize] = false;
        if plan.trip_of[u as usize] == NONE {
            continue;
        }
        for &v in near.of(u as usize) {
            if v == 0 || v == u || plan.trip_of[v as usize] == NONE {
                continue;
            }
            changed.clear();
            changed.push(plan.trip_of[u as usize] as usize);
            changed.push(plan.trip_of[v as usize] as usize);
            if try_pair(p, plan, &mut s, u, v) {
                moves += 1;
                for &t in &changed {
                    for &c in &plan.trips[t] {
                        if !queued[c as usize] {
                            queued[c as usize] = true;
                            queue.push_back(c);
                        }
                    }
                }
                if !queued[u as usize] {
                    queued[u as usize] = true;
                    queue.push_back(u);
                }
                break;
            }
        }
    }
    let mut trips: Vec<usize> = focus
        .iter()
        .filter_map(|&c| {
            let t = plan.trip_of[c as usize];
            (t != NONE).then_some(t as usize)
        })
        .collect();
    if focus.len() + 1 >= p.costs.len() {
        trips = (0..plan.trips.len()).collect();
    }
    trips.sort_unstable();
    trips.dedup();
    for t in trips {
        order_exactly(p, plan, t);
    }
    moves
}

/// Tries every move between `u` and `v`; applies the first that shortens the plan.
fn try_pair<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    plan: &mut Plan,
    s: &mut Scratch,
    u: u32,
    v: u32,
) -> bool {
    let Places { tu, tv, .. } = Places::of(plan, u, v);
    for len in 1..=3 {
        for before in [false, true] {
            for reversed in [false, true] {
                if reversed && len == 1 {
                    continue;
                }
                if relocate(p, plan, s, u, v, len, before, reversed) {
                    return true;
                }
            }
        }
    }
    if tu != tv {
        for la in 1..=2 {
            for lb in 1..=2 {
                if exchange(p, plan, s, u, v, la, lb) {
                    return true;
                }
            }
        }
        for crossed in [false, true] {
            if two_opt_star(p, plan, s, u, v, crossed) {
                return true;
            }
        }
    } else if two_opt(p, plan, s, u, v) {
        return true;
    }
    false
}

/// Keeps the candidate in `s` (new trips `ta` ← `s.a`, `tb` ← `s.b` when `tb` is given) if it
/// is feasible and better than the trips it replaces (shorter, or with fewer trips when a
/// trip cost is set).
fn accept<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    plan: &mut Plan,
    s: &Scratch,
    ta: usize,
    tb: Option<usize>,
) -> bool {
    let la = p.trip_length(&s.a);
    let mut old = p.trip_objective(plan.trips[ta].len(), plan.lengths[ta]);
    let mut new = p.trip_objective(s.a.len(), la);
    if !p.fits(s.a.len(), p.load(&s.a), la) {
        return false;
    }
    if let Some(tb) = tb {
        let lb = p.trip_length(&s.b);
        if !p.fits(s.b.len(), p.load(&s.b), lb) {
            return false;
        }
        old += p.trip_objective(plan.trips[tb].len(), plan.lengths[tb]);
        new += p.trip_objective(s.b.len(), lb);
    }
    if new >= old - EPS {
        return false;
    }
    plan.set_trip(p, ta, &s.a);
    if let Some(tb) = tb {
        plan.set_trip(p, tb, &s.b);
    }
    true
}

#[allow(clippy::too_many_arguments)]
fn relocate<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    plan: &mut Plan,
    s: &mut Scratch,
    u: u32,
    v: u32,
    len: usize,
    before: bool,
    reversed: bool,
) -> bool {
    let Places { tu, tv, pu, .. } = Places::of(plan, u, v);
    let trip_u = &plan.trips[tu];
    if pu + len > trip_u.len() {
        return false;
    }
    let seg = &trip_u[pu..pu + len];
    if seg.contains(&v) {
        return false;
    }
    if tu != tv {
        let load: u32 = seg.iter().map(|&c| p.demands[c as usize]).sum();
        if plan.loads[tv] + load > p.capacity {
            return false;
        }
    }
    s.a.clear();
    s.a.extend(trip_u[..pu].iter().chain(&trip_u[pu + len..]));
    let mut moved: Vec<u32> = seg.to_vec();
    if reversed {
        moved.reverse();
    }
    let target = if tu == tv { &mut s.a } else { &mut s.b };
    if tu != tv {
        target.clear();
        target.extend_from_slice(&plan.trips[tv]);
    }
    let Some(pv) = target.iter().position(|&c| c == v) else {
        return false;
    };
    let at = if before { pv } else { pv + 1 };
    target.splice(at..at, moved);
    if tu == tv {
        accept(p, plan, s, tu, None)
    } else {
        accept(p, plan, s, tu, Some(tv))
    }
}

fn exchange<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    plan: &mut Plan,
    s: &mut Scratch,
    u: u32,
    v: u32,
    la: usize,
    lb: usize,
) -> bool {
    let Places { tu, tv, pu, pv } = Places::of(plan, u, v);
    let (a, b) = (&plan.trips[tu], &plan.trips[tv]);
    if pu + la > a.len() || pv + lb > b.len() {
        return false;
    }
    let (sa, sb) = (&a[pu..pu + la], &b[pv..pv + lb]);
    let (qa, qb) = (p.load(sa), p.load(sb));
    if plan.loads[tu] - qa + qb > p.capacity || plan.loads[tv] - qb + qa > p.capacity {
        return false;
    }
    s.a.clear();
    s.a.extend(a[..pu].iter().chain(sb).chain(&a[pu + la..]));
    s.b.clear();
    s.b.extend(b[..pv].iter().chain(sa).chain(&b[pv + lb..]));
    accept(p, plan, s, tu, Some(tv))
}

fn two_opt_star<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    plan: &mut Plan,
    s: &mut Scratch,
    u: u32,
    v: u32,
    crossed: bool,
) -> bool {
    let Places { tu, tv, pu, pv } = Places::of(plan, u, v);
    let (a, b) = (&plan.trips[tu], &plan.trips[tv]);
    s.a.clear();
    s.b.clear();
    if crossed {
        // u joined to v: head(a) + reversed head(b); reversed tail(a) + tail(b).
        s.a.extend(a[..=pu].iter().chain(b[..=pv].iter().rev()));
        s.b.extend(a[pu + 1..].iter().rev().chain(&b[pv + 1..]));
    } else {
        // Tails exchanged: head(a) + tail(b); head(b) + tail(a).
        s.a.extend(a[..=pu].iter().chain(&b[pv + 1..]));
        s.b.extend(b[..=pv].iter().chain(&a[pu + 1..]));
    }
    if p.load(&s.a) > p.capacity || p.load(&s.b) > p.capacity {
        return false;
    }
    accept(p, plan, s, tu, Some(tv))
}

fn two_opt<C: Costs + ?Sized>(
    p: &VrpProblem<'_, C>,
    plan: &mut Plan,
    s: &mut Scratch,
    u: u32,
    v: u32,
) -> bool {
    let Places { tu: t, pu, pv, .. } = Places::of(plan, u, v);
    let (i, j) = (pu.min(pv), pu.max(pv));
    if j <= i + 1 {
        return false;
    }
    s.a.clear();
    s.a.extend_from_slice(&plan.trips[t]);
    s.a[i + 1..=j].reverse();
    accept(p, plan, s, t, None)
}

/// The costs between a trip's nodes, the depot first.
struct TripCosts<'p, 'a, C: Costs + ?Sized> {
    p: &'p VrpProblem<'a, C>,
    nodes: Vec<u32>,
}

impl<C: Costs + ?Sized> Costs for TripCosts<'_, '_, C> {
    fn len(&self) -> usize {
        self.nodes.len()
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        self.p.cost(self.nodes[i], self.nodes[j])
    }
}

/// Orders trip `t` optimally when it has at most [`EXACT_STOPS`] stops and that is shorter.
pub(crate) fn order_exactly<C: Costs + ?Sized>(p: &VrpProblem<'_, C>, plan: &mut Plan, t: usize) {
    let stops = plan.trips[t].len();
    if !(3..=EXACT_STOPS).contains(&stops) {
        return;
    }
    let nodes: Vec<u32> = std::iter::once(0)
        .chain(plan.trips[t].iter().copied())
        .collect();
    let sub = TripCosts { p, nodes };
    let Ok(tour) = exact_closed(&sub) else {
        return;
    };
    let order: Vec<u32> = tour.order()[1..].iter().map(|&i| sub.nodes[i]).collect();
    let length = p.trip_length(&order);
    if length < plan.lengths[t] - EPS {
        plan.set_trip(p, t, &order);
    }
}
