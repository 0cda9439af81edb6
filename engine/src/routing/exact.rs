//! Exact solvers for trips: a fixed enumeration for up to five nodes, Held-Karp above.
//!
//! A delivery trip has at most `capacity + 1` stops with the warehouse (five for the paper's
//! aircraft), so the common case is a table of the 12 distinct closed tours of five nodes: ten
//! cost evaluations and 12 sums. Held-Karp dynamic programming (`O(2^n n²)` time, `O(2^n n)`
//! memory) covers up to [`MAX_EXACT_NODES`] nodes, closed or open.

use super::RoutingError;
use super::costs::Costs;
use super::tour::Tour;

/// The most nodes the exact solvers accept (Held-Karp needs about 4.5 MB at 16).
pub const MAX_EXACT_NODES: usize = 16;

/// The distinct closed tours through nodes 1..=4 after node 0 (one of each mirror pair).
const TOURS_5: [[usize; 4]; 12] = [
    [1, 2, 3, 4],
    [1, 2, 4, 3],
    [1, 3, 2, 4],
    [1, 3, 4, 2],
    [1, 4, 2, 3],
    [1, 4, 3, 2],
    [2, 1, 3, 4],
    [2, 1, 4, 3],
    [2, 3, 1, 4],
    [2, 4, 1, 3],
    [3, 1, 2, 4],
    [3, 2, 1, 4],
];

/// The distinct closed tours through nodes 1..=3 after node 0.
const TOURS_4: [[usize; 3]; 3] = [[1, 2, 3], [1, 3, 2], [2, 1, 3]];

/// An optimal closed tour starting and ending at node 0, for up to [`MAX_EXACT_NODES`] nodes.
pub fn exact_closed<C: Costs + ?Sized>(costs: &C) -> Result<Tour, RoutingError> {
    let n = costs.len();
    check_size(n)?;
    let order = match n {
        0..=3 => (0..n).collect(),
        4 => small_closed::<4, 3>(costs, &TOURS_4),
        5 => small_closed::<5, 4>(costs, &TOURS_5),
        _ => held_karp(costs, 0, End::Return),
    };
    Ok(Tour::new(costs, order, true))
}

/// An optimal open path from `start`, ending at `end` if given (anywhere otherwise), for up to
/// [`MAX_EXACT_NODES`] nodes.
pub fn exact_open<C: Costs + ?Sized>(
    costs: &C,
    start: usize,
    end: Option<usize>,
) -> Result<Tour, RoutingError> {
    let n = costs.len();
    check_size(n)?;
    super::check_endpoints(n, start, end)?;
    let order = if n == 1 {
        vec![start]
    } else {
        held_karp(costs, start, end.map_or(End::Free, End::Fixed))
    };
    Ok(Tour::new(costs, order, false))
}

fn check_size(n: usize) -> Result<(), RoutingError> {
    if n > MAX_EXACT_NODES {
        return Err(RoutingError::TooLargeForExact {
            nodes: n,
            max: MAX_EXACT_NODES,
        });
    }
    Ok(())
}

/// Enumerates a table of tours of `N` nodes (`M = N - 1` after node 0).
#[inline]
fn small_closed<const N: usize, const M: usize>(
    costs: &(impl Costs + ?Sized),
    table: &[[usize; M]],
) -> Vec<usize> {
    let mut c = [[0.0f64; N]; N];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            if i != j {
                *cell = costs.cost(i, j);
            }
        }
    }
    let mut best = f64::INFINITY;
    let mut best_t = 0;
    for (t, tour) in table.iter().enumerate() {
        let mut len = c[0][tour[0]] + c[tour[M - 1]][0];
        for w in tour.windows(2) {
            len += c[w[0]][w[1]];
        }
        if len < best {
            best = len;
            best_t = t;
        }
    }
    let mut order = Vec::with_capacity(N);
    order.push(0);
    order.extend_from_slice(&table[best_t]);
    order
}

/// How a Held-Karp path ends.
#[derive(Clone, Copy)]
enum End {
    /// Back at the start (a closed tour).
    Return,
    /// Anywhere.
    Free,
    /// At this node.
    Fixed(usize),
}

/// Held-Karp over subsets of the nodes other than `start` (`n >= 2`).
///
/// `dp[mask][j]` is the cheapest path from `start` through exactly the nodes of `mask`, ending
/// at `j`; it is computed by pulling from `dp[mask - j][*]` (one contiguous row, `INFINITY`
/// outside the subset, so the inner loop has no branches). The path is rebuilt by recomputing
/// the same minima, so no parent table is stored.
fn held_karp<C: Costs + ?Sized>(costs: &C, start: usize, end: End) -> Vec<usize> {
    let n = costs.len();
    let others: Vec<usize> = (0..n).filter(|&v| v != start).collect();
    let m = others.len();
    // Local matrix over the relabelled nodes, row j holds the costs into j; index m is start.
    let w = m + 1;
    let mut c = vec![0.0f64; w * w];
    let label = |i: usize| if i == m { start } else { others[i] };
    for i in 0..w {
        for j in i + 1..w {
            let v = costs.cost(label(i), label(j));
            c[i * w + j] = v;
            c[j * w + i] = v;
        }
    }
    let full = (1usize << m) - 1;
    let mut dp = vec![f64::INFINITY; (full + 1) * m];
    let pull = |dp: &[f64], prev: usize, j: usize| -> (f64, usize) {
        let row = &dp[prev * m..prev * m + m];
        let cj = &c[j * w..j * w + m];
        let mut best = f64::INFINITY;
        let mut arg = 0;
        for k in 0..m {
            let v = row[k] + cj[k];
            if v < best {
                best = v;
                arg = k;
            }
        }
        (best, arg)
    };
    for mask in 1..=full {
        let mut bits = mask;
        while bits != 0 {
            let j = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let prev = mask & !(1 << j);
            dp[mask * m + j] = if prev == 0 {
                c[m * w + j]
            } else {
                min_sum(&dp[prev * m..prev * m + m], &c[j * w..j * w + m])
            };
        }
    }
    let row = full * m;
    let closing = |j: usize| match end {
        End::Return => c[j * w + m],
        _ => 0.0,
    };
    let last = match end {
        End::Fixed(e) => others
            .iter()
            .position(|&v| v == e)
            .expect("end differs from start"),
        End::Return | End::Free => (0..m)
            .min_by(|&a, &b| (dp[row + a] + closing(a)).total_cmp(&(dp[row + b] + closing(b))))
            .expect("at least one other node"),
    };
    let mut order = Vec::with_capacity(n);
    let (mut mask, mut j) = (full, last);
    loop {
        order.push(others[j]);
        let prev = mask & !(1 << j);
        if prev == 0 {
            break;
        }
        j = pull(&dp, prev, j).1;
        mask = prev;
    }
    order.push(start);
    order.reverse();
    order
}

/// `min_k (a[k] + b[k])`, with four independent accumulators so the loop pipelines.
#[inline]
fn min_sum(a: &[f64], b: &[f64]) -> f64 {
    let pick = |acc: f64, v: f64| if v < acc { v } else { acc };
    let mut acc = [f64::INFINITY; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] = pick(acc[l], x[l] + y[l]);
        }
    }
    let mut best = pick(pick(acc[0], acc[1]), pick(acc[2], acc[3]));
    for (x, y) in ra.iter().zip(rb) {
        best = pick(best, x + y);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::routing::costs::{EuclideanCosts, Rounding};

    fn random_costs(n: usize, seed: u64) -> EuclideanCosts {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 100.0
        };
        let xs = (0..n).map(|_| next()).collect();
        let ys = (0..n).map(|_| next()).collect();
        EuclideanCosts::new(xs, ys, Rounding::None).unwrap()
    }

    fn permutations(items: &mut Vec<usize>, k: usize, out: &mut dyn FnMut(&[usize])) {
        if k == items.len() {
            out(items);
            return;
        }
        for i in k..items.len() {
            items.swap(k, i);
            permutations(items, k + 1, out);
            items.swap(k, i);
        }
    }

    #[test]
    fn small_tables_and_held_karp_agree_with_enumeration() {
        for n in 2..=8 {
            for seed in 0..5 {
                let c = random_costs(n, seed * 31 + n as u64);
                let mut best = f64::INFINITY;
                let mut rest: Vec<usize> = (1..n).collect();
                permutations(&mut rest, 0, &mut |p| {
                    let mut o = vec![0];
                    o.extend_from_slice(p);
                    best = best.min(crate::routing::tour::tour_length(&c, &o, true));
                });
                let t = exact_closed(&c).unwrap();
                assert!((t.length() - best).abs() < 1e-9, "n={n}");
                assert_eq!(t.order()[0], 0);
                let hk = Tour::new(&c, held_karp(&c, 0, End::Return), true);
                assert!((hk.length() - best).abs() < 1e-9, "n={n}");
            }
        }
    }

    #[test]
    fn too_many_nodes_is_an_error() {
        let c = random_costs(MAX_EXACT_NODES + 1, 3);
        assert!(matches!(
            exact_closed(&c),
            Err(RoutingError::TooLargeForExact { .. })
        ));
    }
}
