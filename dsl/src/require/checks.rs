//! The built-in checks themselves: one function per [`Check`], each reporting into the
//! [`Checker`].

use super::text::{pt, rect};
use super::{Check, Checker, Request};
use crate::diagnostics::Diag;
use safegpt_engine::geometry::{Point, distance, point};
use safegpt_engine::scenario::WorldSpec;

/// Most diagnostics one check reports before summarising.
const MAX_PER_CHECK: usize = 10;

/// Smallest share of the area an aircraft must reach out and back on a full battery (the
/// disc around the warehouse, as a share of the bounds): below it the aircraft is taken for a
/// slip of the battery's value or unit.
const MIN_REACHABLE_SHARE: f64 = 0.01;

/// Points per side of the grid on which the sector checks sample the bounds.
const SECTOR_GRID: usize = 37;

impl Checker<'_> {
    /// Runs `check`; `user` is the `require` that asked for it, if any.
    pub(super) fn check(&mut self, check: Check, user: Request) {
        let user = &user;
        match check {
            Check::WarehouseInBounds => self.warehouse_in_bounds(user),
            Check::WarehouseClear => self.warehouse_clear(user),
            Check::SectorsCoverBounds => self.sectors_cover_bounds(user),
            Check::CustomersInBounds => self.customers_in_bounds(user),
            Check::CustomersClear => self.customers_clear(user),
            Check::CustomersReachable => self.customers_reachable(user),
            Check::Reachable => self.reachable(user),
            Check::SectorsDisjoint => self.sectors_disjoint(user),
            Check::Flyable => self.flyable(user),
            Check::CustomersPlaceable => self.customers_placeable(user),
        }
    }

    fn warehouse_in_bounds(&mut self, user: &Request) {
        let s = self.scenario;
        let w = &s.world;
        if w.bounds.contains(&w.warehouse) {
            return;
        }
        let sp = self.span("world.warehouse");
        self.fail(
            "scn::geometry::warehouse_outside",
            sp,
            format!(
                "the warehouse at {} lies outside the bounds {}",
                pt(&w.warehouse),
                rect(&w.bounds.min, &w.bounds.max)
            ),
            "outside the bounds",
            "move the warehouse inside the bounds, or widen the bounds".into(),
            user,
        );
    }

    fn warehouse_clear(&mut self, user: &Request) {
        let s = self.scenario;
        let w = &s.world;
        for (i, z) in w.no_fly_zones.iter().enumerate() {
            if z.zone.contains(&w.warehouse) {
                let sp = self.span("world.warehouse");
                let zs = self.span(&format!("world.no_fly_zones[{i}]"));
                let mut d = Diag::error(
                    "scn::geometry::warehouse_in_no_fly",
                    sp,
                    format!("the warehouse lies inside no-fly zone `{}`", z.name),
                )
                .label("inside a no-fly zone")
                .note(zs, "the zone")
                .help("move the warehouse or the zone; drones could never take off");
                if let Some((rs, m)) = user {
                    d.span = Some(*rs);
                    if let Some(m) = m {
                        d.help = Some(m.clone());
                    }
                }
                self.diags.push(d);
            }
        }
    }

    fn sectors_cover_bounds(&mut self, user: &Request) {
        let s = self.scenario;
        let Some((p, _)) =
            first_grid_point(&s.world, Membership::Closed, |inside| inside.is_empty())
        else {
            return;
        };
        let sp = self.span("world.sectors[0]");
        self.fail(
            "scn::geometry::sectors_gap",
            sp,
            format!(
                "the sectors do not cover the world: {} is in no sector",
                pt(&p)
            ),
            "sectors leave a gap",
            "extend the sector polygons so that every point of the bounds is in one".into(),
            user,
        );
    }

    fn sectors_disjoint(&mut self, user: &Request) {
        let s = self.scenario;
        let Some((p, inside)) =
            first_grid_point(&s.world, Membership::Interior, |inside| inside.len() > 1)
        else {
            return;
        };
        let sp = self.span("world.sectors[0]");
        self.fail(
            "scn::geometry::sectors_overlap",
            sp,
            format!(
                "sectors `{}` and `{}` overlap at {}",
                inside[0],
                inside[1],
                pt(&p)
            ),
            "overlapping sectors",
            "make the sector polygons disjoint".into(),
            user,
        );
    }

    fn customers_in_bounds(&mut self, user: &Request) {
        let s = self.scenario;
        let w = &s.world;
        self.each_customer(
            Check::CustomersInBounds,
            "scn::geometry::customer_outside",
            user,
            |p| {
                (!w.bounds.contains(p))
                    .then(|| format!("customer at {} lies outside the bounds", pt(p)))
            },
        );
    }

    fn customers_clear(&mut self, user: &Request) {
        let s = self.scenario;
        let w = &s.world;
        self.each_customer(
            Check::CustomersClear,
            "scn::geometry::customer_in_no_fly",
            user,
            |p| {
                w.no_fly_zones
                    .iter()
                    .find(|z| z.zone.contains(p))
                    .map(|z| format!("customer at {} lies inside no-fly zone `{}`", pt(p), z.name))
            },
        );
    }

    /// Reports every explicit customer whose position `problem` turns into a message: the
    /// first [`MAX_PER_CHECK`] one by one under `code`, the rest as one summary.
    fn each_customer(
        &mut self,
        check: Check,
        code: &'static str,
        user: &Request,
        problem: impl Fn(&Point) -> Option<String>,
    ) {
        let s = self.scenario;
        let mut count = 0;
        for (i, c) in s.customers.explicit.iter().enumerate() {
            if let Some(msg) = problem(&c.position) {
                count += 1;
                if count <= MAX_PER_CHECK {
                    let sp = self.span(&format!("customers.explicit[{i}]"));
                    self.fail(
                        code,
                        sp,
                        msg,
                        "cannot be served",
                        "move the customer, or change the bounds or zones".into(),
                        user,
                    );
                }
            }
        }
        if count > MAX_PER_CHECK {
            let sp = self.span("customers.explicit[0]");
            self.diags.push(
                Diag::error(
                    "scn::geometry::more",
                    sp,
                    format!(
                        "{} more customers fail `{}`",
                        count - MAX_PER_CHECK,
                        check.name()
                    ),
                )
                .label("and others")
                .help("only the first ten are shown"),
            );
        }
    }

    fn customers_reachable(&mut self, user: &Request) {
        let s = self.scenario;
        let w = &s.world;
        if w.no_fly_zones.is_empty() {
            return;
        }
        let zones: Vec<_> = w.no_fly_zones.iter().map(|z| z.zone.clone()).collect();
        let paths = safegpt_engine::routing::ObstaclePaths::new(&zones);
        let mut count = 0;
        for (i, c) in s.customers.explicit.iter().enumerate() {
            let inside = w.no_fly_zones.iter().any(|z| z.zone.contains(&c.position));
            if inside || paths.length_m(&w.warehouse, &c.position).is_ok() {
                continue;
            }
            count += 1;
            if count > MAX_PER_CHECK {
                continue;
            }
            let walls: Vec<String> = w
                .no_fly_zones
                .iter()
                .filter(|z| z.zone.blocks_segment(&w.warehouse, &c.position))
                .map(|z| format!("`{}`", z.name))
                .collect();
            let sp = self.span(&format!("customers.explicit[{i}]"));
            self.fail(
                "scn::geometry::customer_walled_in",
                sp,
                format!(
                    "customer at {} is walled in: no path around the no-fly zones reaches it from the warehouse (the straight line crosses {})",
                    pt(&c.position),
                    walls.join(", ")
                ),
                "no flight path leads here",
                "open a gap between the zones, or move the customer".into(),
                user,
            );
        }
    }

    fn customers_placeable(&mut self, user: &Request) {
        let s = self.scenario;
        if s.world
            .no_fly_zones
            .iter()
            .any(|z| z.zone.contains(&s.world.warehouse))
        {
            // Nothing is reachable; `warehouse_clear` already says why.
            return;
        }
        for (i, g) in s.customers.generated.iter().enumerate() {
            let Some(why) = safegpt_engine::demand::unplaceable(&s.world, &g.placement) else {
                continue;
            };
            let sp = self.span(&format!("customers.generated[{i}]"));
            let inside = match &why.zone {
                Some(z) => format!("they fall inside no-fly zone `{z}`"),
                None => "they fall outside the bounds, in zones or where no path from the warehouse reaches".into(),
            };
            self.fail(
                "scn::geometry::group_unplaceable",
                sp,
                format!(
                    "the customers of generated group {} (the block marked here) cannot be placed: none of 1000 draws lands where a customer may stand; {inside}",
                    i + 1
                ),
                "cannot be placed",
                "move the group's centres or sector out of the zone, or shrink the zone".into(),
                user,
            );
        }
    }

    fn flyable(&mut self, user: &Request) {
        let s = self.scenario;
        let mut used: Vec<usize> = s.fleet.iter().map(|g| g.aircraft).collect();
        used.sort_unstable();
        used.dedup();
        for i in used {
            let Some(a) = s.aircraft.get(i) else {
                continue;
            };
            let hover_s = a.phases.takeoff_s + a.phases.drop_s + a.phases.landing_s;
            let needed = a.rotor.hover_power_w() * hover_s;
            let usable = a.battery.capacity_j * (1.0 - a.battery.reserve_fraction);
            if needed > usable {
                let sp = self.span(&format!("aircraft[{i}]"));
                self.fail(
                    "scn::aircraft::cannot_fly",
                    sp,
                    format!(
                        "aircraft `{}` cannot fly a sortie: taking off, dropping one package and landing ({hover_s:.0} s of hover) takes {:.3} kWh, and a full battery above its reserve holds {:.3} kWh",
                        a.name,
                        needed / 3.6e6,
                        usable / 3.6e6
                    ),
                    "cannot fly",
                    "enlarge the battery, lower the reserve, or shorten the take-off, drop and landing phases".into(),
                    user,
                );
                continue;
            }
            // Out and back on what the phases leave: the disc it reaches must hold a useful
            // share of the area, or no experiment on this world means anything.
            let per_m = a.rotor.energy_per_metre_j(a.cruise_speed_m_s);
            let radius_m = if per_m > 0.0 {
                (usable - needed) / (2.0 * per_m)
            } else {
                f64::INFINITY
            };
            let area = s.world.bounds.width_m() * s.world.bounds.height_m();
            let share = (std::f64::consts::PI * radius_m * radius_m / area).min(1.0);
            if share < MIN_REACHABLE_SHARE {
                let sp = self.span(&format!("aircraft[{i}]"));
                self.fail(
                    "scn::aircraft::cannot_fly",
                    sp,
                    format!(
                        "aircraft `{}` reaches almost nothing: a full battery above its reserve ({:.4} kWh) takes it at most {radius_m:.1} m out and back after its {hover_s:.0} s of hover, under {:.0} % of the {:.0} m x {:.0} m area",
                        a.name,
                        usable / 3.6e6,
                        100.0 * MIN_REACHABLE_SHARE,
                        s.world.bounds.width_m(),
                        s.world.bounds.height_m()
                    ),
                    "reaches almost nothing",
                    "check the battery's unit (`150 kWh`, not `150 Wh`), enlarge it, or lower the reserve".into(),
                    user,
                );
            }
        }
    }

    fn reachable(&mut self, user: &Request) {
        let s = self.scenario;
        let w = &s.world;
        let far = [
            w.bounds.min,
            w.bounds.max,
            point(w.bounds.min.x, w.bounds.max.y),
            point(w.bounds.max.x, w.bounds.min.y),
        ]
        .iter()
        .map(|c| distance(&w.warehouse, c))
        .fold(0.0, f64::max);
        for g in &s.fleet {
            let Some(a) = s.aircraft.get(g.aircraft) else {
                continue;
            };
            let cruise = a.rotor.energy_per_metre_j(a.cruise_speed_m_s) * 2.0 * far;
            let hover = a.rotor.hover_power_w()
                * (a.phases.takeoff_s + a.phases.landing_s + a.phases.drop_s);
            let usable = a.battery.capacity_j * (1.0 - a.battery.reserve_fraction);
            if cruise + hover > usable {
                let sp = self.span(&format!("aircraft[{}]", g.aircraft));
                self.fail(
                    "scn::require::unreachable",
                    sp,
                    format!(
                        "aircraft `{}` cannot reach the farthest corner ({:.0} m away) and return: it needs {:.3} kWh, its usable battery holds {:.3} kWh",
                        a.name,
                        far,
                        (cruise + hover) / 3.6e6,
                        usable / 3.6e6
                    ),
                    "out of range",
                    "enlarge the battery, lower the reserve, or shrink the world".into(),
                    user,
                );
            }
        }
    }
}

/// The first point, column by column, of a grid over the bounds whose containing sectors
/// (by name) satisfy `found`, with those sectors.
/// Which points count as a sector's: coverage asks for the closed region (a point on an edge
/// two sectors share is in both, so tiling sectors leave no gap), overlap for the interior (a
/// shared edge is no overlap).
#[derive(Clone, Copy)]
enum Membership {
    Closed,
    Interior,
}

fn first_grid_point(
    w: &WorldSpec,
    membership: Membership,
    found: impl Fn(&[&str]) -> bool,
) -> Option<(Point, Vec<&str>)> {
    let n = SECTOR_GRID;
    let b = &w.bounds;
    for i in 0..n {
        for j in 0..n {
            let p = point(
                b.min.x + (i as f64 + 0.5) / n as f64 * b.width_m(),
                b.min.y + (j as f64 + 0.5) / n as f64 * b.height_m(),
            );
            let inside: Vec<&str> = w
                .sectors
                .iter()
                .filter(|s| match membership {
                    Membership::Closed => s.shape.covers(&w.warehouse, &p),
                    Membership::Interior => s.shape.contains(&w.warehouse, &p),
                })
                .map(|s| s.name.as_str())
                .collect();
            if found(&inside) {
                return Some((p, inside));
            }
        }
    }
    None
}
