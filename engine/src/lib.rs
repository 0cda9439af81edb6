//! The SafeGPT world: integer-time event core, geometry, rotorcraft energy, fleet, routing and
//! metrics, behind a policy interface.

pub mod energy;
pub mod geometry;
pub mod ids;
pub mod routing;
pub mod scenario;
pub mod time;
