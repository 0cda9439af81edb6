//! The SafeGPT laboratory: everything a researcher runs on top of the policies. One episode
//! ([`run`]), every policy on the same customers ([`compare`]), a scenario's sweep block in
//! parallel ([`sweep`]), training the learned layer ([`train`]), hallucination rates of a
//! recorded model ([`calibrate`]), figures ([`plot`]), Markdown tables ([`tables`]) and the
//! episode viewer ([`view`]).
//!
//! ```
//! use safegpt_engine::scenario::Scenario;
//! use safegpt_engine::sim::SimOptions;
//! use safegpt_lab::run::run_episode;
//! use safegpt_policies::PolicyContext;
//!
//! let scenario = Scenario::paper();
//! let outcome = run_episode(&scenario, SimOptions::default(), &PolicyContext::default()).unwrap();
//! assert_eq!(outcome.report.incidents.duplicate_visits, 0);
//! assert!(outcome.report.success_rate > 0.9);
//! ```
//!
//! Invariant: this crate writes result files (run folders, sweeps, checkpoints, figures) only
//! through [`io::write_atomic`], so an interrupted job never leaves half a file.

#[cfg(feature = "calibrate")]
pub mod calibrate;
pub mod compare;
#[doc(hidden)]
pub mod fuzzing;
pub mod load;
pub mod plot;
pub mod run;
pub mod sweep;
pub mod tables;
pub mod train;
pub mod view;

pub use safegpt_llm::io;
