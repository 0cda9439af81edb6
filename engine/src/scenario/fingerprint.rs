//! A fingerprint of what a learned layer was trained on: the parts of a scenario that shape
//! what it sees (world, aircraft, fleet, chargers, customers, horizon), each hashed apart so
//! a mismatch can say which part differs. Names, seeds and the policy are left out.

use super::Scenario;
use crate::rng::fnv1a64;
use serde::{Deserialize, Serialize};

/// One 64-bit FNV-1a digest (16 hex digits) of the canonical JSON of each part.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// Bounds, warehouse, sectors and no-fly zones.
    pub world: String,
    /// Aircraft types.
    pub aircraft: String,
    /// Fleet groups and chargers.
    pub fleet: String,
    /// The customer plan.
    pub customers: String,
    /// Step length, duration and end rule.
    pub horizon: String,
}

fn digest<T: Serialize>(part: &T) -> String {
    let text = serde_json::to_string(part).unwrap_or_default();
    format!("{:016x}", fnv1a64(text.as_bytes()))
}

impl Fingerprint {
    /// The fingerprint of `scenario`.
    pub fn of(scenario: &Scenario) -> Fingerprint {
        Fingerprint {
            world: digest(&scenario.world),
            aircraft: digest(&scenario.aircraft),
            fleet: digest(&(&scenario.fleet, &scenario.chargers)),
            customers: digest(&scenario.customers),
            horizon: digest(&scenario.horizon),
        }
    }

    /// The names of the parts that differ from `other`, in field order (empty: same).
    pub fn differences(&self, other: &Fingerprint) -> Vec<&'static str> {
        [
            ("world", self.world == other.world),
            ("aircraft", self.aircraft == other.aircraft),
            ("fleet", self.fleet == other.fleet),
            ("customers", self.customers == other.customers),
            ("horizon", self.horizon == other.horizon),
        ]
        .into_iter()
        .filter(|(_, same)| !same)
        .map(|(name, _)| name)
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_differ_one_at_a_time() {
        let a = Scenario::paper();
        let mut b = a.clone();
        b.seed = 99;
        b.name = "other".into();
        assert!(
            Fingerprint::of(&a)
                .differences(&Fingerprint::of(&b))
                .is_empty()
        );
        b.fleet[0].count += 1;
        assert_eq!(
            Fingerprint::of(&a).differences(&Fingerprint::of(&b)),
            ["fleet"]
        );
        b.customers.generated[0].count = Some(7);
        assert_eq!(
            Fingerprint::of(&a).differences(&Fingerprint::of(&b)),
            ["fleet", "customers"]
        );
    }
}
