//! Candidate (neighbour) lists: the few cheapest other nodes of every node.
//!
//! Local search only tries moves that create an edge to a candidate, which turns a sweep from
//! `O(n²)` into `O(n k)`. For planar points the lists come from a uniform grid (about two points
//! per cell, rings searched outwards until the `k`-th candidate is provably found), so building
//! them takes about `O(n k)`; for other costs every row is sorted.

use super::costs::Costs;

/// The candidate lists of all nodes, stored flat: node `i`'s list is cheapest first.
#[derive(Clone, Debug, PartialEq)]
pub struct Neighbours {
    start: Vec<u32>,
    ids: Vec<u32>,
    costs: Vec<f64>,
}

impl Neighbours {
    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The candidates of node `i`, cheapest first.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.ids[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// The costs from node `i` to its candidates, in the order of [`Neighbours::of`].
    #[inline]
    pub fn costs_of(&self, i: usize) -> &[f64] {
        &self.costs[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Lists from per-node `(cost, id)` rows, already sorted.
    pub(crate) fn from_rows(rows: Vec<Vec<(f64, u32)>>) -> Neighbours {
        let mut start = Vec::with_capacity(rows.len() + 1);
        let mut ids = Vec::new();
        let mut costs = Vec::new();
        start.push(0);
        for row in rows {
            for (c, j) in row {
                ids.push(j);
                costs.push(c);
            }
            start.push(ids.len() as u32);
        }
        Neighbours { start, ids, costs }
    }

    /// The rows, for adapters that patch a few lists.
    pub(crate) fn rows(&self) -> Vec<Vec<(f64, u32)>> {
        (0..self.len())
            .map(|i| {
                self.costs_of(i)
                    .iter()
                    .copied()
                    .zip(self.of(i).iter().copied())
                    .collect()
            })
            .collect()
    }

    /// The `k` cheapest of every row of `costs`: `O(n² + n k log k)`, for small or
    /// non-geometric instances.
    pub fn brute_force<C: Costs + ?Sized>(costs: &C, k: usize) -> Neighbours {
        let n = costs.len();
        let k = k.min(n.saturating_sub(1));
        let rows = (0..n)
            .map(|i| {
                let mut row: Vec<(f64, u32)> = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| (costs.cost(i, j), j as u32))
                    .collect();
                // A total order (cost, then index): selecting the k smallest and sorting
                // them gives the rows a full sort would, in O(n + k log k).
                let order =
                    |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
                crate::smallest::keep_smallest(&mut row, k, order);
                row.sort_by(order);
                row
            })
            .collect();
        Neighbours::from_rows(rows)
    }

    /// The `k` nearest points by Euclidean distance, found with a uniform grid; the stored costs
    /// are `cost(i, j)`, which must be a non-decreasing function of the distance. Coordinates
    /// must be finite (as [`EuclideanCosts`](super::EuclideanCosts) guarantees).
    pub(crate) fn from_grid(
        xs: &[f64],
        ys: &[f64],
        k: usize,
        cost: impl Fn(usize, usize) -> f64,
    ) -> Neighbours {
        let n = xs.len();
        let k = k.min(n.saturating_sub(1));
        if n == 0 {
            return Neighbours {
                start: vec![0],
                ids: Vec::new(),
                costs: Vec::new(),
            };
        }
        let grid = Grid::new(xs, ys, (k as f64 / 3.0).max(2.0));
        let mut start = Vec::with_capacity(n + 1);
        let mut ids = Vec::with_capacity(n * k);
        let mut costs = Vec::with_capacity(n * k);
        start.push(0u32);
        // The best `k` so far as (squared distance, id), sorted ascending.
        let mut best: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
        for i in 0..n {
            best.clear();
            if k > 0 {
                grid.k_nearest(xs, ys, i, k, &mut best);
            }
            for &(_, j) in &best {
                ids.push(j);
                costs.push(cost(i, j as usize));
            }
            start.push(ids.len() as u32);
        }
        Neighbours { start, ids, costs }
    }
}

/// Points bucketed into square cells, stored CSR-style.
struct Grid {
    min_x: f64,
    min_y: f64,
    inv_cell: f64,
    cell: f64,
    cols: usize,
    rows: usize,
    cell_start: Vec<u32>,
    members: Vec<u32>,
}

impl Grid {
    /// A grid with about `per_cell` points per cell.
    fn new(xs: &[f64], ys: &[f64], per_cell: f64) -> Grid {
        let n = xs.len();
        let (mut min_x, mut max_x, mut min_y, mut max_y) = (xs[0], xs[0], ys[0], ys[0]);
        for i in 1..n {
            min_x = min_x.min(xs[i]);
            max_x = max_x.max(xs[i]);
            min_y = min_y.min(ys[i]);
            max_y = max_y.max(ys[i]);
        }
        let (w, h) = ((max_x - min_x).max(0.0), (max_y - min_y).max(0.0));
        // About `per_cell` points per cell over the bounding box: with k / 3 of them the k-th
        // nearest point usually lies within the first ring of cells.
        let area = (w * h).max(w * w * 1e-6).max(h * h * 1e-6);
        let cell = if area > 0.0 {
            (per_cell * area / n as f64).sqrt()
        } else {
            1.0
        };
        // At most 2^16 cells per side, so the geometry of every cell stays exact.
        let cell = cell.max(w / 65_535.0).max(h / 65_535.0);
        let cell = if cell > 0.0 && cell.is_finite() {
            cell
        } else {
            1.0
        };
        let cols = (w / cell).floor() as usize + 1;
        let rows = (h / cell).floor() as usize + 1;
        let mut grid = Grid {
            min_x,
            min_y,
            inv_cell: 1.0 / cell,
            cell,
            cols,
            rows,
            cell_start: vec![0; cols * rows + 1],
            members: vec![0; n],
        };
        let cells: Vec<usize> = (0..n).map(|i| grid.cell_of(xs[i], ys[i])).collect();
        for &c in &cells {
            grid.cell_start[c + 1] += 1;
        }
        for c in 0..cols * rows {
            grid.cell_start[c + 1] += grid.cell_start[c];
        }
        let mut fill = grid.cell_start.clone();
        for (i, &c) in cells.iter().enumerate() {
            grid.members[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        grid
    }

    fn col_row(&self, x: f64, y: f64) -> (usize, usize) {
        let cx = (((x - self.min_x) * self.inv_cell) as usize).min(self.cols - 1);
        let cy = (((y - self.min_y) * self.inv_cell) as usize).min(self.rows - 1);
        (cx, cy)
    }

    fn cell_of(&self, x: f64, y: f64) -> usize {
        let (cx, cy) = self.col_row(x, y);
        cy * self.cols + cx
    }

    fn k_nearest(&self, xs: &[f64], ys: &[f64], i: usize, k: usize, best: &mut Vec<(f64, u32)>) {
        let (x, y) = (xs[i], ys[i]);
        let (cx, cy) = self.col_row(x, y);
        let max_ring = self.cols.max(self.rows);
        // Offsets of the point inside its cell, to bound the distance to unvisited cells.
        let left = x - (self.min_x + cx as f64 * self.cell);
        let below = y - (self.min_y + cy as f64 * self.cell);
        let (right, above) = (self.cell - left, self.cell - below);
        let visit = |cell: usize, best: &mut Vec<(f64, u32)>| {
            let members =
                &self.members[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize];
            for &j in members {
                let dx = xs[j as usize] - x;
                let dy = ys[j as usize] - y;
                let d2 = dx * dx + dy * dy;
                if best.len() == k {
                    let last = best[k - 1];
                    if d2 > last.0 || (d2 == last.0 && j > last.1) {
                        continue;
                    }
                }
                if j as usize == i {
                    continue;
                }
                // Insertion into the sorted list, ties broken by id.
                if best.len() < k {
                    best.push((d2, j));
                } else {
                    best[k - 1] = (d2, j);
                }
                let mut p = best.len() - 1;
                while p > 0 {
                    let q = best[p - 1];
                    if q.0 > d2 || (q.0 == d2 && q.1 > j) {
                        best[p] = q;
                        p -= 1;
                    } else {
                        break;
                    }
                }
                best[p] = (d2, j);
            }
        };
        for r in 0..=max_ring {
            let (x0, x1) = (cx as isize - r as isize, cx as isize + r as isize);
            let (y0, y1) = (cy as isize - r as isize, cy as isize + r as isize);
            for gy in y0.max(0)..=y1.min(self.rows as isize - 1) {
                let on_edge_row = gy == y0 || gy == y1;
                let mut gx = x0;
                while gx <= x1 {
                    if gx >= 0 && gx < self.cols as isize {
                        visit(gy as usize * self.cols + gx as usize, best);
                    }
                    // Inside the ring only the two side columns are new.
                    gx = if on_edge_row || gx == x1 { gx + 1 } else { x1 };
                }
            }
            if best.len() == k {
                // Unvisited cells lie beyond the searched block's sides (sides at the grid's
                // edge have nothing beyond them).
                let rf = r as f64 * self.cell;
                let mut reach = f64::INFINITY;
                if x0 > 0 {
                    reach = reach.min(rf + left);
                }
                if x1 < self.cols as isize - 1 {
                    reach = reach.min(rf + right);
                }
                if y0 > 0 {
                    reach = reach.min(rf + below);
                }
                if y1 < self.rows as isize - 1 {
                    reach = reach.min(rf + above);
                }
                if best[k - 1].0 <= reach * reach {
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::routing::costs::{EuclideanCosts, Rounding};

    #[test]
    fn grid_matches_brute_force() {
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for &n in &[1usize, 2, 3, 10, 57, 300] {
            let xs: Vec<f64> = (0..n).map(|_| next() * 1000.0).collect();
            // Include a degenerate column of equal x values.
            let ys: Vec<f64> = (0..n)
                .map(|i| if i % 7 == 0 { 5.0 } else { next() * 300.0 })
                .collect();
            let c = EuclideanCosts::new(xs, ys, Rounding::None).unwrap();
            for k in [1usize, 5, 10] {
                let g = c.neighbours(k);
                let b = Neighbours::brute_force(&c, k);
                for i in 0..n {
                    assert_eq!(g.costs_of(i), b.costs_of(i), "n={n} k={k} i={i}");
                }
            }
        }
    }

    #[test]
    fn identical_points_do_not_break_the_grid() {
        let c = EuclideanCosts::new(vec![3.0; 20], vec![4.0; 20], Rounding::None).unwrap();
        let g = c.neighbours(5);
        for i in 0..20 {
            assert_eq!(g.of(i).len(), 5);
            assert!(!g.of(i).contains(&(i as u32)));
        }
    }
}
