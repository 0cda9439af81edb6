//! Edge costs between stops: the one abstraction every solver works on.
//!
//! A solver sees nodes `0..len()` and a symmetric cost `cost(i, j)`. Two concrete kinds cover the
//! module's uses: [`EuclideanCosts`] keeps flat coordinate arrays and computes distances on the
//! fly (no `n²` memory, so it scales to large instances), and [`MatrixCosts`] stores a dense
//! matrix (energy, obstacle detours or any other metric, for small `n`).

use super::RoutingError;
use super::neighbours::Neighbours;

/// Symmetric edge costs over the nodes `0..len()`.
///
/// Costs must be finite, non-negative and symmetric (`cost(i, j) == cost(j, i)`), and
/// `cost(i, i)` is never asked for by the solvers. The unit is whatever the metric measures
/// (metres, joules, TSPLIB integer lengths); tour lengths come back in the same unit.
pub trait Costs {
    /// The number of nodes.
    fn len(&self) -> usize;

    /// Whether there are no nodes.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cost of travelling between nodes `i` and `j` (both `< len()`).
    fn cost(&self, i: usize, j: usize) -> f64;

    /// The `k` cheapest other nodes of every node, cheapest first.
    ///
    /// The default sorts every row, `O(n² log n)`; geometric costs override it with a grid.
    fn neighbours(&self, k: usize) -> Neighbours {
        Neighbours::brute_force(self, k)
    }
}

/// How a Euclidean distance is turned into a cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rounding {
    /// The exact distance as a float.
    #[default]
    None,
    /// TSPLIB `EUC_2D`: the distance rounded to the nearest integer, `(d + 0.5).floor()`.
    Nint,
}

/// Euclidean distances between points held in flat coordinate arrays.
///
/// Distances are computed on demand, so memory is `O(n)`; neighbour lists come from a uniform
/// grid in about `O(n k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct EuclideanCosts {
    xs: Vec<f64>,
    ys: Vec<f64>,
    rounding: Rounding,
}

impl EuclideanCosts {
    /// Costs between the points `(xs[i], ys[i])`, in the coordinates' unit (metres in the
    /// world frame). Fails if the arrays differ in length or a coordinate is not finite.
    pub fn new(xs: Vec<f64>, ys: Vec<f64>, rounding: Rounding) -> Result<Self, RoutingError> {
        if xs.len() != ys.len() {
            return Err(RoutingError::CoordinateLengths {
                xs: xs.len(),
                ys: ys.len(),
            });
        }
        if let Some(index) = xs
            .iter()
            .zip(&ys)
            .position(|(x, y)| !x.is_finite() || !y.is_finite())
        {
            return Err(RoutingError::NonFiniteCoordinate { index });
        }
        Ok(EuclideanCosts { xs, ys, rounding })
    }

    /// Costs between world points, metres, without rounding.
    pub fn from_points(points: &[crate::geometry::Point]) -> Result<Self, RoutingError> {
        Self::new(
            points.iter().map(|p| p.x).collect(),
            points.iter().map(|p| p.y).collect(),
            Rounding::None,
        )
    }

    /// The x coordinates.
    pub fn xs(&self) -> &[f64] {
        &self.xs
    }

    /// The y coordinates.
    pub fn ys(&self) -> &[f64] {
        &self.ys
    }

    /// The rounding rule.
    pub fn rounding(&self) -> Rounding {
        self.rounding
    }
}

impl Costs for EuclideanCosts {
    #[inline]
    fn len(&self) -> usize {
        self.xs.len()
    }

    #[inline]
    fn cost(&self, i: usize, j: usize) -> f64 {
        let dx = self.xs[i] - self.xs[j];
        let dy = self.ys[i] - self.ys[j];
        let d = (dx * dx + dy * dy).sqrt();
        match self.rounding {
            Rounding::None => d,
            Rounding::Nint => (d + 0.5).floor(),
        }
    }

    fn neighbours(&self, k: usize) -> Neighbours {
        Neighbours::from_grid(&self.xs, &self.ys, k, |i, j| self.cost(i, j))
    }
}

/// A dense symmetric cost matrix, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct MatrixCosts {
    n: usize,
    cells: Vec<f64>,
}

impl MatrixCosts {
    /// A matrix from its `n * n` row-major cells. Fails unless the length is a square, every cell
    /// is finite and non-negative, and the matrix is symmetric (to within `1e-9` relative).
    pub fn new(cells: Vec<f64>) -> Result<Self, RoutingError> {
        let n = (cells.len() as f64).sqrt().round() as usize;
        if n * n != cells.len() {
            return Err(RoutingError::MatrixNotSquare { cells: cells.len() });
        }
        for i in 0..n {
            for j in 0..n {
                let c = cells[i * n + j];
                if !c.is_finite() || c < 0.0 {
                    return Err(RoutingError::BadCost { i, j, cost: c });
                }
                let t = cells[j * n + i];
                if (c - t).abs() > 1e-9 * c.abs().max(t.abs()).max(1.0) {
                    return Err(RoutingError::Asymmetric { i, j });
                }
            }
        }
        Ok(MatrixCosts { n, cells })
    }

    /// The matrix of `costs`, evaluated once per pair (`cost(i, i)` is 0).
    pub fn from_costs<C: Costs + ?Sized>(costs: &C) -> MatrixCosts {
        let n = costs.len();
        let mut cells = vec![0.0; n * n];
        for i in 0..n {
            for j in i + 1..n {
                let c = costs.cost(i, j);
                cells[i * n + j] = c;
                cells[j * n + i] = c;
            }
        }
        MatrixCosts { n, cells }
    }

    /// A matrix from `n * n` row-major cells the caller filled symmetrically with finite,
    /// non-negative costs (no checks: for builders inside the engine).
    pub(crate) fn from_cells_unchecked(n: usize, cells: Vec<f64>) -> MatrixCosts {
        debug_assert_eq!(cells.len(), n * n);
        MatrixCosts { n, cells }
    }

    /// Builds a matrix from a symmetric cost function evaluated once per unordered pair.
    pub(crate) fn from_fn(n: usize, mut f: impl FnMut(usize, usize) -> f64) -> MatrixCosts {
        let mut cells = vec![0.0; n * n];
        for i in 0..n {
            for j in i + 1..n {
                let c = f(i, j);
                cells[i * n + j] = c;
                cells[j * n + i] = c;
            }
        }
        MatrixCosts { n, cells }
    }

    /// The row-major cells.
    pub fn cells(&self) -> &[f64] {
        &self.cells
    }
}

impl Costs for MatrixCosts {
    #[inline]
    fn len(&self) -> usize {
        self.n
    }

    #[inline]
    fn cost(&self, i: usize, j: usize) -> f64 {
        self.cells[i * self.n + j]
    }
}

impl<C: Costs + ?Sized> Costs for &C {
    #[inline]
    fn len(&self) -> usize {
        (**self).len()
    }

    #[inline]
    fn cost(&self, i: usize, j: usize) -> f64 {
        (**self).cost(i, j)
    }

    fn neighbours(&self, k: usize) -> Neighbours {
        (**self).neighbours(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nint_rounds_half_up() {
        let c =
            EuclideanCosts::new(vec![0.0, 2.5, 0.0], vec![0.0, 0.0, 1.4], Rounding::Nint).unwrap();
        assert_eq!(c.cost(0, 1), 3.0);
        assert_eq!(c.cost(0, 2), 1.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(matches!(
            EuclideanCosts::new(vec![0.0], vec![], Rounding::None),
            Err(RoutingError::CoordinateLengths { .. })
        ));
        assert!(matches!(
            EuclideanCosts::new(vec![0.0, f64::NAN], vec![0.0, 0.0], Rounding::None),
            Err(RoutingError::NonFiniteCoordinate { index: 1 })
        ));
        assert!(matches!(
            MatrixCosts::new(vec![0.0; 3]),
            Err(RoutingError::MatrixNotSquare { cells: 3 })
        ));
        assert!(matches!(
            MatrixCosts::new(vec![0.0, 1.0, 2.0, 0.0]),
            Err(RoutingError::Asymmetric { .. })
        ));
        assert!(matches!(
            MatrixCosts::new(vec![0.0, -1.0, -1.0, 0.0]),
            Err(RoutingError::BadCost { .. })
        ));
    }
}
