//! The SafeGPT shield: it checks what a planner proposes and overrides what is unsafe.
//!
//! - [`proposal`]: the planner's output as the shield receives it;
//! - [`constraints`]: one function per constraint, shared with `safegpt calibrate`;
//! - [`hard`]: the hard layer, rules with safe fallbacks;
//! - [`fleet_plan`]: the fleet's multi-trip route plan, kept up to date as orders arrive;
//! - [`learned`]: the learned layer, a Lagrangian actor-critic with its features, networks,
//!   multipliers, replay buffer and checkpoint format.
//!
//! Invariant: this crate does no IO (no files, no network, no clock); checkpoints enter and
//! leave it as JSON text.

pub mod constraints;
pub mod fleet_plan;
pub mod hard;
pub mod learned;
pub mod proposal;
pub mod route;

pub use constraints::{Violation, check_sector, check_stop};
pub use proposal::Proposal;
