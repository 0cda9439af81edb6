//! The `.scn` scenario language: a small, unit-checked, declarative file format that lowers to
//! [`safegpt_engine::scenario::Scenario`].
//!
//! # Tutorial
//!
//! A scenario names its world, aircraft, fleet, chargers, customers and horizon. Every
//! physical number carries a unit; values are stored in SI.
//!
//! ```
//! let source = r#"
//!     name = "tiny"
//!     world {
//!         bounds = square(2 km)              # 2 km x 2 km around the origin
//!         warehouse = (0 m, 0 m)
//!     }
//!     aircraft quad {
//!         preset = small_quadrotor
//!         cruise_speed = 54 km/h
//!     }
//!     fleet { size = 3; aircraft = quad }
//!     chargers { count = 1; power = 500 W }
//!     customers {
//!         customer alice = (100 m, 200 m)
//!         generate { count = 20; placement = uniform }
//!     }
//!     horizon = 300 steps of 10 s
//! "#;
//! let loaded = safegpt_dsl::load_str("tiny.scn", source, &[]).unwrap();
//! let s = &loaded.scenario;
//! assert_eq!(s.world.bounds.max.x, 1000.0);            // metres
//! assert!((s.aircraft[0].cruise_speed_m_s - 15.0).abs() < 1e-12); // 54 km/h in m/s
//! assert_eq!(s.fleet_size(), 3);
//! assert_eq!(s.horizon.duration_s, 3000.0);
//! assert_eq!(s.world.sectors.len(), 4);                 // the compass sectors by default
//! ```
//!
//! Parameters can be overridden from the command line with `--set`, which also reaches any
//! dotted path:
//!
//! ```
//! # let source = r#"
//! # param drones = 3
//! # world { bounds = square(2 km) }
//! # fleet { size = drones; aircraft = small_quadrotor }
//! # chargers { count = 1; power = 500 W }
//! # customers { generate { count = 20 } }
//! # horizon = 300 steps of 10 s
//! # "#;
//! let sets = ["drones=8".to_string(), "chargers.power=1 kW".to_string()];
//! let loaded = safegpt_dsl::load_str("tiny.scn", source, &sets).unwrap();
//! assert_eq!(loaded.scenario.fleet_size(), 8);
//! assert_eq!(loaded.scenario.chargers.power_w, 1000.0);
//! ```
//!
//! A wrong file gives every problem at once, each with a stable code, a position and a help
//! line:
//!
//! ```
//! let err = safegpt_dsl::load_str("bad.scn", "world { bounds = square(1000) }", &[]).unwrap_err();
//! assert!(err.has_code("scn::unit::missing"));
//! assert!(err.render_human().contains("add a unit, e.g. `1000 m`"));
//! assert!(err.to_json().contains("\"line\":1"));
//! ```
//!
//! Sweeps expand to runs, the first axis varying slowest:
//!
//! ```
//! # let source = r#"
//! # world { bounds = square(2 km) }
//! # fleet { size = 2; aircraft = small_quadrotor }
//! # chargers { count = 1; power = 500 W }
//! # customers { generate { count = 20 } }
//! # horizon = 300 steps of 10 s
//! sweep { fleet.size = [2, 4]; seed = 1..3 }
//! # "#;
//! let loaded = safegpt_dsl::load_str("sweep.scn", source, &[]).unwrap();
//! let runs = loaded.expand_sweep().unwrap();
//! assert_eq!(runs.len(), 6);
//! assert_eq!(runs[4].labels["fleet.size"], "4");
//! assert_eq!(runs[4].scenario.seed, 2);
//! ```
//!
//! The language reference is `docs/scn.md`.
//!
//! # Pipeline
//!
//! [`grammar`](crate) (pest, private) -> [`ast`] -> imports and parameters (`resolve`) ->
//! lowering to the engine types (`lower`) -> static checks (`require`) -> the engine's own
//! [`Scenario::validate`](safegpt_engine::scenario::Scenario::validate) -> sweep.
//!
//! Which keys, blocks and definitions each block accepts is one documented table per block,
//! [`schema`]; the lowering checks against it and the language server shows it on hover.
//!
//! *Invariant:* only `grammar.rs` names pest types; the engine never sees them.
//! *Invariant:* loading never panics on any input and never stops at the first problem.

pub mod ast;
pub mod diagnostics;
mod format;
mod grammar;
mod hash;
mod imports;
mod load;
mod lower;
mod require;
mod resolve;
pub mod schema;
pub mod source;
mod suggest;
mod sweep;
pub mod units;

pub use diagnostics::{Diagnostics, Problem, Severity};
pub use format::{format_named, format_source, parse_tree, print, value_text};
pub use imports::Overlay;
pub use load::{
    Loaded, load_file, load_file_checked, load_file_in, load_file_in_checked, load_file_sweeping,
    load_str, load_str_checked, load_str_with_files, load_text_checked,
};
pub use lower::{OutputFormat, OutputSpec};
pub use require::CHECKS;
pub use sweep::{MAX_RUNS, Sweep, SweepAxis, SweepRun};

/// Names of the grammar's rules and keywords, for the documentation test that keeps
/// `docs/scn.md` complete.
#[doc(hidden)]
pub const GRAMMAR: &str = include_str!("scn.pest");
