//! What a policy says about its decisions and its episode, kept typed across `dyn Policy`.

use serde::Serialize;
use std::any::Any;
use std::fmt;
use std::sync::Arc;

/// A policy's own data (a decision's trace note, an episode's statistics), kept as the type
/// the policy wrote: a reader in the policy's crate (or above it) gets the value back with
/// [`PolicyData::downcast_ref`], and the engine turns it into JSON only where it writes the
/// trace or the report ([`PolicyData::to_json`]). Cheap to clone.
#[derive(Clone)]
pub struct PolicyData(Arc<dyn Data>);

/// What [`PolicyData`] needs of a value: it can be written and it can be read back as itself.
trait Data: Any + fmt::Debug + Send + Sync {
    fn to_json(&self) -> Result<serde_json::Value, serde_json::Error>;
    fn as_any(&self) -> &dyn Any;
}

impl<T: Serialize + Any + fmt::Debug + Send + Sync> Data for T {
    fn to_json(&self) -> Result<serde_json::Value, serde_json::Error> {
        serde_json::to_value(self)
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

impl PolicyData {
    /// Wraps a policy's value.
    pub fn new<T: Serialize + Any + fmt::Debug + Send + Sync>(value: T) -> PolicyData {
        PolicyData(Arc::new(value))
    }

    /// The value, if it is a `T`.
    pub fn downcast_ref<T: Any>(&self) -> Option<&T> {
        self.0.as_any().downcast_ref::<T>()
    }

    /// The value as JSON, for the trace and the report. Object keys come out sorted, so the
    /// bytes do not depend on the order of a struct's fields. A value that serde cannot write
    /// as JSON (a map with keys that are not strings) is written as an object naming the
    /// error, so a report is never lost to it.
    pub fn to_json(&self) -> serde_json::Value {
        self.0
            .to_json()
            .unwrap_or_else(|e| serde_json::json!({ "unwritable_policy_data": e.to_string() }))
    }
}

impl fmt::Debug for PolicyData {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(Debug, PartialEq, Serialize)]
    struct Counts {
        zeta: u64,
        alpha: u64,
    }

    #[test]
    fn the_value_comes_back_as_its_own_type() {
        let d = PolicyData::new(Counts { zeta: 2, alpha: 1 });
        assert_eq!(
            d.downcast_ref::<Counts>(),
            Some(&Counts { zeta: 2, alpha: 1 })
        );
        assert_eq!(d.downcast_ref::<u64>(), None);
    }

    #[test]
    fn json_has_sorted_keys_whatever_the_field_order() {
        let d = PolicyData::new(Counts { zeta: 2, alpha: 1 });
        assert_eq!(d.to_json().to_string(), r#"{"alpha":1,"zeta":2}"#);
    }

    #[test]
    fn an_unwritable_value_is_named_not_lost() {
        let mut m = BTreeMap::new();
        m.insert((1u8, 2u8), 3u8);
        let j = PolicyData::new(m).to_json();
        assert!(j["unwritable_policy_data"].is_string(), "{j}");
    }
}
