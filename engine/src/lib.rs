//! The SafeGPT world: an integer-time discrete-event simulator of UAV last-mile delivery.
//!
//! The engine owns time, geometry, energy, the fleet, charging, routing and metrics. It knows
//! nothing about LLMs, shields or learning: those are [`policy::Policy`] implementations that
//! live above it and are asked for decisions at two kinds of decision point.
//!
//! # A first episode
//!
//! Build a scenario (here the built-in paper set-up, shrunk), give it a policy, run it:
//!
//! ```
//! use safegpt_engine::geometry::distance;
//! use safegpt_engine::ids::{DroneId, SectorId};
//! use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
//! use safegpt_engine::scenario::Scenario;
//! use safegpt_engine::sim::{SimOptions, Simulation};
//!
//! /// Every drone serves the east sector, nearest order first, until its packages run out.
//! struct EastOnly;
//!
//! impl Policy for EastOnly {
//!     fn name(&self) -> &str { "east_only" }
//!     fn assign_sector(&mut self, obs: &Observation<'_>, _: DroneId) -> SectorDecision {
//!         if obs.unclaimed_count(SectorId(0)) > 0 { SectorDecision::Sector(SectorId(0)) }
//!         else { SectorDecision::Idle }
//!     }
//!     fn next_stop(&mut self, obs: &Observation<'_>, d: DroneId) -> StopDecision {
//!         let me = obs.drone(d).unwrap();
//!         let nearest = obs.waiting_in_sector(SectorId(0))
//!             .filter(|c| c.claimed_by.is_none())
//!             .min_by(|a, b| distance(&me.position, &a.position)
//!                 .total_cmp(&distance(&me.position, &b.position)));
//!         match nearest {
//!             Some(c) if me.packages > 0 => StopDecision::MoveToCustomer(c.id),
//!             _ => StopDecision::ReturnToBase,
//!         }
//!     }
//! }
//!
//! let mut scenario = Scenario::paper();
//! scenario.fleet[0].count = 3;
//! let sim = Simulation::new(&scenario, SimOptions { trace: true }).unwrap();
//! let outcome = sim.run_to_end(&mut EastOnly);
//! let report = &outcome.report;
//! // Only the east sector is served; nothing is wasted and no drone is lost.
//! assert!(report.delivered > 0 && report.delivered < report.ordered);
//! assert_eq!(report.incidents.duplicate_visits, 0);
//! assert_eq!(report.incidents.lost_drones, 0);
//! // Every joule is accounted for.
//! for d in &report.drones {
//!     assert!((d.start_kwh + d.charged_kwh - d.energy_used_kwh - d.end_kwh).abs() < 1e-9);
//! }
//! ```
//!
//! # Determinism contract
//!
//! The same scenario (including its seed) and the same policy decisions give a byte-identical
//! trace and report, on any machine and at any thread count. The engine guarantees this by:
//!
//! - **Integer time.** [`time::SimTime`] counts microseconds in a `u64`. Float physics
//!   (flight, hover and charging durations) is converted once, when an event is scheduled, by
//!   [`time::SimDuration::from_secs_f64`]: round to the nearest microsecond, at least one tick
//!   for any positive duration. The instant a phase runs out of battery part-way is
//!   [`time::SimDuration::fraction_floor`], rounded down. Both rules live in [`time`].
//! - **Total event order.** Events are taken in order of `(time, class, insertion sequence)`
//!   ([`queue::EventQueue`]). Classes at one instant: battery depletion first, then order
//!   arrivals, then drone events, then the horizon. Within a class, first scheduled runs first,
//!   and scheduling order follows drone and customer id order wherever several are scheduled
//!   together. Cancelled events are skipped by generation check and never reordered.
//! - **Named RNG streams.** Every random draw comes from [`rng::stream`]`(seed, name, index)`.
//!   The engine draws only `("demand", g)`: the customers of generated group `g` and their
//!   arrival times. Above it: `("gpt_global", i << 32 | k)` and `("gpt_on_device", …)` for
//!   drone `i`'s `k`-th call to the synthetic GPT (paired across policies), `("gpt", 0)` its
//!   state before the first call, `("adversary", 0)` the adversarial backend,
//!   `("rl_init", 0)`, `("rl_explore", e)` and `("rl_minibatch", k)` for training, and
//!   [`rng::stream_seed`]`(s, "compare_episode", j)` / `"train_episode"` for the seeds of
//!   episodes. Customers therefore never depend on the policy (common random numbers), and
//!   adding a drone or a customer group leaves the other streams' draws unchanged.
//! - **No hash-map order.** Entities live in `Vec`s indexed by id newtypes ([`ids`]); maps that
//!   reach output are `BTreeMap`s.
//! - **No wall clock in results.** [`report::EpisodeReport`] and the trace hold simulated
//!   quantities only; wall time is measured and printed by the CLI.

pub mod demand;
pub mod energy;
pub mod fleet;
pub mod geometry;
pub mod ids;
pub mod leg_memo;
pub mod observation;
pub mod policy;
pub mod queue;
pub mod report;
pub mod rng;
pub mod routing;
pub mod scenario;
pub mod sim;
pub mod smallest;
mod spatial;
pub mod time;
pub mod trace;
pub mod world;
