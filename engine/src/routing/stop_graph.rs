//! The stop graph: the warehouse and a drone's customers as a complete petgraph graph.
//!
//! Node 0 is the warehouse and node `i + 1` is customer `i`. Every leg's length is the straight
//! distance, or the shortest zone-free path when [`ObstaclePaths`] are given, so a leg's length
//! and energy include its detour and no leg crosses a zone. The edge weights are the chosen
//! [`StopMetric`]; the solvers read them through [`StopGraph::costs`].

use super::costs::{Costs, MatrixCosts};
use super::tour::Tour;
use super::visibility::{ObstaclePaths, PathError};
use super::{SolverOptions, solve_closed};
use crate::geometry::{Point, distance};
use crate::scenario::AircraftSpec;
use petgraph::graph::{NodeIndex, UnGraph};

/// What a node of the stop graph stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The warehouse (node 0).
    Warehouse,
    /// The customer at this index of the list given to [`StopGraph::new`].
    Customer(usize),
}

/// How legs are costed.
#[derive(Clone, Copy, Debug)]
pub enum StopMetric<'a> {
    /// Leg length, metres.
    Distance,
    /// Cruise energy of the leg at the aircraft's cruise speed, joules:
    /// `RotorParams::energy_per_metre_j(cruise_speed_m_s) * length`.
    CruiseEnergy(&'a AircraftSpec),
}

/// The warehouse and customers with all legs costed.
#[derive(Clone, Debug)]
pub struct StopGraph {
    points: Vec<Point>,
    graph: UnGraph<Stop, f64>,
    lengths: MatrixCosts,
    costs: MatrixCosts,
}

impl StopGraph {
    /// The complete graph over `warehouse` and `customers` (metres), legs costed by `metric`.
    ///
    /// Fails only when `paths` is given and a stop lies in a zone or cannot be reached.
    pub fn new(
        warehouse: Point,
        customers: &[Point],
        metric: StopMetric<'_>,
        paths: Option<&ObstaclePaths>,
    ) -> Result<StopGraph, PathError> {
        let mut points = Vec::with_capacity(customers.len() + 1);
        points.push(warehouse);
        points.extend_from_slice(customers);
        let n = points.len();
        let lengths = match paths {
            Some(p) => p.distance_matrix(&points)?,
            None => MatrixCosts::from_fn(n, |i, j| distance(&points[i], &points[j])),
        };
        let scale = match metric {
            StopMetric::Distance => 1.0,
            StopMetric::CruiseEnergy(a) => a.rotor.energy_per_metre_j(a.cruise_speed_m_s),
        };
        let costs = MatrixCosts::from_fn(n, |i, j| scale * lengths.cost(i, j));
        let mut graph = UnGraph::with_capacity(n, n * n.saturating_sub(1) / 2);
        graph.add_node(Stop::Warehouse);
        for i in 0..customers.len() {
            graph.add_node(Stop::Customer(i));
        }
        for i in 0..n {
            for j in i + 1..n {
                graph.add_edge(NodeIndex::new(i), NodeIndex::new(j), costs.cost(i, j));
            }
        }
        Ok(StopGraph {
            points,
            graph,
            lengths,
            costs,
        })
    }

    /// The petgraph graph; node indices are the solver's node numbers.
    pub fn graph(&self) -> &UnGraph<Stop, f64> {
        &self.graph
    }

    /// The positions of the nodes, metres (warehouse first).
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Leg costs in the metric's unit, for the solvers.
    pub fn costs(&self) -> &MatrixCosts {
        &self.costs
    }

    /// Leg lengths, metres, whatever the metric.
    pub fn lengths_m(&self) -> &MatrixCosts {
        &self.lengths
    }

    /// The best closed tour from the warehouse under `options`.
    pub fn solve(&self, options: &SolverOptions) -> Tour {
        solve_closed(&self.costs, options)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::RotorParams;
    use crate::geometry::{Zone, point};

    #[test]
    fn energy_metric_scales_lengths_and_detours_are_included() {
        let a = AircraftSpec::paper("p", RotorParams::paper_table());
        let customers = [point(100.0, 0.0), point(-100.0, 0.0)];
        let g = StopGraph::new(
            point(0.0, 0.0),
            &customers,
            StopMetric::CruiseEnergy(&a),
            None,
        )
        .unwrap();
        assert_eq!(g.graph().node_count(), 3);
        assert_eq!(g.graph().edge_count(), 3);
        let per_m = a.rotor.energy_per_metre_j(a.cruise_speed_m_s);
        assert!((g.costs().cost(1, 2) - 200.0 * per_m).abs() < 1e-6);
        let zone = Zone::Circle {
            center: point(50.0, 0.0),
            radius_m: 10.0,
        };
        let paths = ObstaclePaths::new(&[zone]);
        let g = StopGraph::new(
            point(0.0, 0.0),
            &customers,
            StopMetric::Distance,
            Some(&paths),
        )
        .unwrap();
        assert!(g.lengths_m().cost(0, 1) > 100.0);
        assert!((g.lengths_m().cost(0, 2) - 100.0).abs() < 1e-12);
        assert_eq!(g.solve(&SolverOptions::default()).order()[0], 0);
    }
}
