//! Typed handles for the entities of a world.
//!
//! Entities live in `Vec`s indexed by these `Copy + Ord` newtypes, so iteration order is the
//! index order and never depends on a hash map.

use serde::{Deserialize, Serialize};
use std::fmt;

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident, $prefix:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub u32);

        impl $name {
            /// The index of this entity in its set.
            #[inline]
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, concat!($prefix, "{}"), self.0)
            }
        }
    };
}

id_type!(
    /// A drone of the fleet, numbered from 0 in scenario order.
    DroneId,
    "D"
);
id_type!(
    /// A customer (one package to deliver), numbered from 0 in scenario order.
    CustomerId,
    "C"
);
id_type!(
    /// A sector of the world partition, numbered from 0 in scenario order.
    SectorId,
    "S"
);
