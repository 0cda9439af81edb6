//! The engine's integration tests: observable deadlines, routing (exact and local-search TSP, trips, TSPLIB
//! instances, paths around no-fly zones) and the fleet planner.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-engine --test it MODULE::`.

mod deadlines;
mod routing_exact;
mod routing_local_search;
mod routing_trips;
mod routing_tsplib;
mod routing_visibility;
mod vrp;
