//! Start tours: greedy edge (the default) and nearest neighbour.
//!
//! Greedy edge takes the candidate edges cheapest first and keeps each one that leaves every
//! node with degree at most two and closes no cycle (union-find). The resulting paths
//! ("fragments") are then chained by nearest free endpoint. Johnson and McGeoch found greedy
//! starts give better and faster 2-opt than nearest-neighbour or random starts.

use super::costs::Costs;
use super::neighbours::Neighbours;

/// A greedy-edge tour over the candidate edges in `nb`, starting at node 0.
pub(crate) fn greedy_edge<C: Costs + ?Sized>(costs: &C, nb: &Neighbours) -> Vec<usize> {
    let n = costs.len();
    if n <= 3 {
        return (0..n).collect();
    }
    // Costs are non-negative floats, whose bit patterns sort like the values.
    let mut edges: Vec<(u64, u32, u32)> = Vec::with_capacity(n * 8);
    for i in 0..n {
        for (&j, &c) in nb.of(i).iter().zip(nb.costs_of(i)) {
            let key = c.max(0.0).to_bits();
            if (i as u32) < j {
                edges.push((key, i as u32, j));
            } else if !nb.of(j as usize).contains(&(i as u32)) {
                // Only in one direction's list: keep it once.
                edges.push((key, j, i as u32));
            }
        }
    }
    edges.sort_unstable();
    let mut adj = vec![[u32::MAX; 2]; n];
    let mut deg = vec![0u8; n];
    let mut uf = UnionFind::new(n);
    let mut added = 0;
    for &(_, i, j) in &edges {
        let (iu, ju) = (i as usize, j as usize);
        if deg[iu] < 2 && deg[ju] < 2 && uf.union(iu, ju) {
            adj[iu][deg[iu] as usize] = j;
            adj[ju][deg[ju] as usize] = i;
            deg[iu] += 1;
            deg[ju] += 1;
            added += 1;
            if added == n - 1 {
                break;
            }
        }
    }
    // Collect the fragments as paths: (first endpoint, last endpoint, nodes in order).
    let mut seen = vec![false; n];
    let mut fragments: Vec<Vec<u32>> = Vec::new();
    for s in 0..n {
        if seen[s] || deg[s] == 2 {
            continue;
        }
        let mut path = vec![s as u32];
        seen[s] = true;
        let (mut prev, mut cur) = (u32::MAX, s as u32);
        loop {
            let nexts = adj[cur as usize];
            let next = if nexts[0] != prev && nexts[0] != u32::MAX && !seen[nexts[0] as usize] {
                nexts[0]
            } else if nexts[1] != prev && nexts[1] != u32::MAX && !seen[nexts[1] as usize] {
                nexts[1]
            } else {
                break;
            };
            seen[next as usize] = true;
            path.push(next);
            prev = cur;
            cur = next;
        }
        fragments.push(path);
    }
    chain_fragments(costs, fragments)
}

/// Joins paths into one tour: from the current end, go to the nearest free endpoint of another
/// fragment (brute force over the fragments, which are few after greedy matching).
fn chain_fragments<C: Costs + ?Sized>(costs: &C, mut fragments: Vec<Vec<u32>>) -> Vec<usize> {
    let n = costs.len();
    let mut order: Vec<usize> = Vec::with_capacity(n);
    // Start with the fragment holding node 0 so the tour starts there.
    let first = fragments.iter().position(|f| f.contains(&0)).unwrap_or(0);
    let mut current = fragments.swap_remove(first);
    if current.last() == Some(&0) {
        current.reverse();
    }
    order.extend(current.iter().map(|&c| c as usize));
    let mut alive: Vec<Vec<u32>> = fragments;
    while !alive.is_empty() {
        let end = *order.last().expect("non-empty");
        let mut best = (f64::INFINITY, 0usize, false);
        for (fi, f) in alive.iter().enumerate() {
            let head = f[0] as usize;
            let tail = f[f.len() - 1] as usize;
            let ch = costs.cost(end, head);
            if ch < best.0 {
                best = (ch, fi, false);
            }
            let ct = costs.cost(end, tail);
            if ct < best.0 {
                best = (ct, fi, true);
            }
        }
        let mut f = alive.swap_remove(best.1);
        if best.2 {
            f.reverse();
        }
        order.extend(f.iter().map(|&c| c as usize));
    }
    // Rotate so node 0 comes first.
    if let Some(p) = order.iter().position(|&c| c == 0) {
        order.rotate_left(p);
    }
    order
}

/// A nearest-neighbour tour from node 0 (`O(n²)`; for tests and comparisons).
#[cfg(test)]
pub(crate) fn nearest_neighbour<C: Costs + ?Sized>(costs: &C) -> Vec<usize> {
    let n = costs.len();
    let mut order = Vec::with_capacity(n);
    if n == 0 {
        return order;
    }
    let mut free = vec![true; n];
    let mut cur = 0;
    free[0] = false;
    order.push(0);
    for _ in 1..n {
        let next = (0..n)
            .filter(|&j| free[j])
            .min_by(|&a, &b| costs.cost(cur, a).total_cmp(&costs.cost(cur, b)))
            .expect("a free node remains");
        free[next] = false;
        order.push(next);
        cur = next;
    }
    order
}

struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] as usize != x {
            let p = self.parent[x] as usize;
            self.parent[x] = self.parent[p];
            x = p;
        }
        x
    }

    /// Joins the sets of `a` and `b`; false if they were already one set.
    fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.parent[ra.max(rb)] = ra.min(rb) as u32;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::routing::costs::{EuclideanCosts, Rounding};
    use crate::routing::tour::is_permutation;

    #[test]
    fn greedy_edge_is_a_permutation_starting_at_zero() {
        let mut s = 99u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for &n in &[4usize, 5, 9, 40, 500] {
            let xs: Vec<f64> = (0..n).map(|_| next()).collect();
            let ys: Vec<f64> = (0..n).map(|_| next()).collect();
            let c = EuclideanCosts::new(xs, ys, Rounding::None).unwrap();
            for k in [1, 3, 10] {
                let t = greedy_edge(&c, &c.neighbours(k));
                assert!(is_permutation(&t, n), "n={n} k={k}");
                assert_eq!(t[0], 0);
            }
            assert!(is_permutation(&nearest_neighbour(&c), n));
        }
    }
}
