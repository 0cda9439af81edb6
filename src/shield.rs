//! Safety checks on proposed actions. The constraint functions here are shared by the
//! hallucination classifier (`safegpt calibrate`) and, later, the SafeGPT shield.

pub mod constraints;
pub mod hard;

pub use constraints::{Violation, check_sector, check_stop};
