//! The scale scenario, shared by `benches/scale.rs` (which measures it) and
//! `tests/it/scale.rs` (which checks it), so both speak of the same episodes.

use safegpt_engine::scenario::{Horizon, Scenario};

/// The paper world and aircraft with `drones` drones and as many chargers, `customers`
/// customers placed uniformly and all ordered at the start, over 3,000 steps of 10 s.
pub(crate) fn scale_scenario(customers: u32, drones: u32) -> Scenario {
    let mut s = Scenario::paper();
    s.name = format!("scale_{customers}c_{drones}d");
    s.fleet[0].count = drones;
    s.chargers.count = drones;
    s.customers.generated[0].count = Some(customers.into());
    s.horizon = Horizon::steps(3000, 10.0);
    s
}
