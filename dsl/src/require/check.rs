//! The built-in checks a `require NAME` may name: one enum, and the one list of their names.

/// A built-in check: a property of the lowered scenario that `require NAME` asks for, or that
/// runs unasked (see [`Check::always`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Check {
    /// The warehouse lies inside the bounds.
    WarehouseInBounds,
    /// The warehouse lies outside every no-fly zone.
    WarehouseClear,
    /// Every point of the bounds lies in some sector.
    SectorsCoverBounds,
    /// Every explicit customer lies inside the bounds.
    CustomersInBounds,
    /// No explicit customer lies inside a no-fly zone.
    CustomersClear,
    /// A flight path around the no-fly zones leads from the warehouse to every explicit
    /// customer.
    CustomersReachable,
    /// Every aircraft of the fleet can fly from the warehouse to the farthest corner of the
    /// bounds and back on its usable battery, hover phases included.
    Reachable,
    /// No point of the bounds lies in two sectors.
    SectorsDisjoint,
    /// Every aircraft of the fleet can take off, drop a package and land on a full battery
    /// without touching its reserve: the least any sortie uses (issue 31).
    Flyable,
    /// Every generated customer group can be placed where a customer may stand: inside the
    /// bounds, outside every no-fly zone, reachable from the warehouse (issue 31).
    CustomersPlaceable,
}

impl Check {
    /// Every check, in the order the always-on ones run and help text lists them.
    pub(crate) const ALL: [Check; 10] = [
        Check::WarehouseInBounds,
        Check::WarehouseClear,
        Check::SectorsCoverBounds,
        Check::CustomersInBounds,
        Check::CustomersClear,
        Check::CustomersReachable,
        Check::Reachable,
        Check::SectorsDisjoint,
        Check::Flyable,
        Check::CustomersPlaceable,
    ];

    /// The name a file writes after `require`.
    pub(crate) const fn name(self) -> &'static str {
        match self {
            Check::WarehouseInBounds => "warehouse_in_bounds",
            Check::WarehouseClear => "warehouse_clear",
            Check::SectorsCoverBounds => "sectors_cover_bounds",
            Check::CustomersInBounds => "customers_in_bounds",
            Check::CustomersClear => "customers_clear",
            Check::CustomersReachable => "customers_reachable",
            Check::Reachable => "reachable",
            Check::SectorsDisjoint => "sectors_disjoint",
            Check::Flyable => "flyable",
            Check::CustomersPlaceable => "customers_placeable",
        }
    }

    /// The check a file calls `name`, if any.
    pub(crate) fn from_name(name: &str) -> Option<Check> {
        Check::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Whether the check runs on every scenario, asked for or not. The other checks run only
    /// when a `require` names them.
    pub(crate) const fn always(self) -> bool {
        !matches!(self, Check::Reachable | Check::SectorsDisjoint)
    }
}

/// [`Check::ALL`]'s names, computed once at compile time.
const NAMES: [&str; Check::ALL.len()] = {
    let mut names = [""; Check::ALL.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = Check::ALL[i].name();
        i += 1;
    }
    names
};

/// The checks a `require NAME` may name, in the order of [`Check::ALL`].
pub const CHECKS: &[&str] = &NAMES;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_lead_back_to_their_check() {
        for c in Check::ALL {
            assert_eq!(Check::from_name(c.name()), Some(c));
        }
        assert_eq!(Check::from_name("warehouse_inside"), None);
    }
}
