//! The SafeGPT world: integer-time event core, geometry, rotorcraft energy, fleet, routing and
//! metrics, behind a policy interface.

pub mod demand;
pub mod energy;
pub mod fleet;
pub mod geometry;
pub mod ids;
pub mod observation;
pub mod policy;
pub mod queue;
pub mod report;
pub mod rng;
pub mod routing;
pub mod scenario;
pub mod sim;
pub mod time;
pub mod trace;
pub mod world;
