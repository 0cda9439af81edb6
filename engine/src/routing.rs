//! Routing: stop graphs, TSP solvers, obstacle-aware paths and trip building.
