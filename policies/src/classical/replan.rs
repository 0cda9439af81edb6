//! Mid-sortie selection of the `classical` policy.
//!
//! After a replan trigger the drone picks which candidates to carry on with by cheapest
//! insertion into the open path drone → warehouse, then best-improvement swaps (one planned
//! customer out, one candidate in at its cheapest place) while they shorten the path.

use super::ordering::path_length;
use safegpt_engine::routing::{Costs, MatrixCosts};

/// Relative gain below which a swap does not count as shortening a path.
const GAIN_EPS: f64 = 1e-9;

/// Picks `k` of the `m` candidate nodes (`1..=m` of `legs`; node 0 is the drone, `m + 1` the
/// warehouse) for a short open path: cheapest insertion, then best-improvement swaps for at
/// most `passes` rounds. Returns the nodes in path order.
pub(super) fn select_by_insertion(
    legs: &MatrixCosts,
    m: usize,
    k: usize,
    passes: usize,
) -> Vec<usize> {
    let end = m + 1;
    let c = |a: usize, b: usize| legs.cost(a, b);
    let mut path = vec![0, end];
    let mut in_path = vec![false; m + 2];
    // Cheapest place for `node` in `path`: (added length, index to insert at).
    let best_place = |path: &[usize], node: usize| -> (f64, usize) {
        let mut best = (f64::INFINITY, 1);
        for i in 1..path.len() {
            let delta = c(path[i - 1], node) + c(node, path[i]) - c(path[i - 1], path[i]);
            if delta < best.0 {
                best = (delta, i);
            }
        }
        best
    };
    for _ in 0..k {
        let mut best = (f64::INFINITY, 0, 1);
        for node in (1..=m).filter(|&n| !in_path[n]) {
            let (delta, at) = best_place(&path, node);
            if delta < best.0 {
                best = (delta, node, at);
            }
        }
        if best.1 == 0 {
            break;
        }
        path.insert(best.2, best.1);
        in_path[best.1] = true;
    }
    for _ in 0..passes {
        let length = path_length(legs, &path[1..path.len() - 1]);
        let mut best: Option<(f64, usize, usize, usize)> = None;
        let mut threshold = GAIN_EPS * length.max(1.0);
        for i in 1..path.len() - 1 {
            let out = path[i];
            let removed = c(path[i - 1], out) + c(out, path[i + 1]) - c(path[i - 1], path[i + 1]);
            let mut reduced = path.clone();
            reduced.remove(i);
            for node in (1..=m).filter(|&n| !in_path[n]) {
                let (added, at) = best_place(&reduced, node);
                let gain = removed - added;
                if gain > threshold {
                    threshold = gain;
                    best = Some((gain, i, node, at));
                }
            }
        }
        let Some((_, i, node, at)) = best else {
            break;
        };
        in_path[path[i]] = false;
        path.remove(i);
        path.insert(at, node);
        in_path[node] = true;
    }
    path[1..path.len() - 1].to_vec()
}
