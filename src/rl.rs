//! The learned layer of the SafeGPT shield: a Lagrangian actor-critic in a constrained MDP
//! (see `docs/rl.md`), its replay buffer, checkpoints and the training loop.

pub mod agent;
pub mod buffer;
pub mod checkpoint;
pub mod features;
pub mod lagrange;
pub mod mlp;
pub mod train;

pub use agent::{Agent, AgentConfig};
pub use checkpoint::Checkpoint;
