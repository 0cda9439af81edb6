//! Iterated local search: kick the local optimum with a local double bridge, repair it with
//! the Or-2opt local search, keep the result if it is no longer, undo it otherwise.
//!
//! The kick swaps two adjacent tour segments `B` and `C` of 1 to [`MAX_KICK_SEGMENT`] nodes
//! (at most a third of the tour)
//! (`a B C d` becomes `a C B d`, the double-bridge move restricted to a stretch of the tour), so
//! only its six endpoints are re-queued and the repair stays local. Every change to the array
//! is a reversal, so a rejected trial is undone from the reversal journal in time proportional
//! to its size, never `O(n)`.
//!
//! The kicks come from a `Pcg64Mcg` seeded with the caller's seed, so for a fixed iteration
//! count the result is deterministic; under a time limit it depends on how many trials fit.

use super::costs::Costs;
use super::local_search::LocalSearch;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::time::Instant;

/// The longest segment a kick moves, nodes.
pub(crate) const MAX_KICK_SEGMENT: usize = 100;

/// When an iterated search stops: whichever limit comes first.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Budget {
    pub(crate) deadline: Option<Instant>,
    pub(crate) iterations: Option<u64>,
}

/// What an iterated search did.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct IlsStats {
    pub(crate) trials: u64,
    pub(crate) accepted: u64,
}

/// Runs the iterated search on a tour that is already a local optimum.
pub(crate) fn iterate<C: Costs + ?Sized>(
    ls: &mut LocalSearch<'_, C>,
    budget: Budget,
    seed: u64,
) -> IlsStats {
    let n = ls.tour.len();
    let mut stats = IlsStats::default();
    if n < 8 || (budget.deadline.is_none() && budget.iterations.is_none()) {
        return stats;
    }
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let max_seg = MAX_KICK_SEGMENT.min((n - 2) / 3).max(1);
    let mut best = ls.length;
    loop {
        if budget.iterations.is_some_and(|it| stats.trials >= it) {
            break;
        }
        if let Some(deadline) = budget.deadline
            && Instant::now() >= deadline
        {
            break;
        }
        stats.trials += 1;
        ls.tour.start_journal();
        let p0 = rng.random_range(0..n);
        let l1 = rng.random_range(1..=max_seg);
        let l2 = rng.random_range(1..=max_seg);
        kick(ls, p0, l1, l2);
        ls.run();
        if ls.length <= best {
            best = ls.length;
            stats.accepted += 1;
        } else {
            ls.tour.undo_journal();
            ls.length = best;
        }
    }
    stats
}

/// Swaps the segments of `l1` and `l2` nodes that follow position `p0`, and queues the ends.
fn kick<C: Costs + ?Sized>(ls: &mut LocalSearch<'_, C>, p0: usize, l1: usize, l2: usize) {
    let n = ls.tour.len();
    let at = |ls: &LocalSearch<'_, C>, off: usize| ls.tour.at((p0 + off) % n);
    let a = at(ls, 0);
    let b1 = at(ls, 1);
    let b2 = at(ls, l1);
    let c1 = at(ls, l1 + 1);
    let c2 = at(ls, l1 + l2);
    let d = at(ls, l1 + l2 + 1);
    let delta = ls.d(a, c1) + ls.d(c2, b1) + ls.d(b2, d) - ls.d(a, b1) - ls.d(b2, c1) - ls.d(c2, d);
    let first = (p0 + 1) % n;
    // a B C d -> a C^r B^r d -> a C B d
    ls.tour.reverse_range(first, l1 + l2);
    ls.tour.reverse_range(first, l2);
    ls.tour.reverse_range((first + l2) % n, l1);
    ls.length += delta;
    for v in [a, b1, b2, c1, c2, d] {
        ls.push(v);
    }
}
