//! SafeGPT above the engine: the policies that fly the fleet and the run helpers the CLI uses.
//!
//! ```
//! use safegpt::policy::Greedy;
//! use safegpt_engine::scenario::Scenario;
//! use safegpt_engine::sim::{SimOptions, Simulation};
//!
//! let scenario = Scenario::paper();
//! let sim = Simulation::new(&scenario, SimOptions::default()).unwrap();
//! let outcome = sim.run_to_end(&mut Greedy);
//! assert_eq!(outcome.report.incidents.duplicate_visits, 0);
//! assert!(outcome.report.success_rate > 0.9);
//! ```

pub mod compare;
#[doc(hidden)]
pub mod fuzzing;
pub mod io;
pub mod llm;
pub mod plot;
pub mod policy;
pub mod rl;
pub mod run;
pub mod shield;
pub mod sweep;
pub mod tables;
pub mod view;
