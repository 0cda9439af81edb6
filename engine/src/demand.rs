//! Turning a [`CustomerPlan`] into concrete customers.
//!
//! Explicit customers come first, in file order; then each generated group in order, drawn
//! from its own stream `("demand", group index)`. The result depends only on the scenario (and
//! its seed), never on the policy: every policy sees the same customers.

use crate::geometry::{Bounds, Point, point};
use crate::rng::{self, StreamRng, unit_f64};
use crate::scenario::{Arrivals, Placement, Scenario, WorldSpec};
use rand_distr::{Distribution, StandardNormal};

/// A customer as generated, before the episode starts.
#[derive(Clone, Debug, PartialEq)]
pub struct CustomerSeed {
    /// Delivery point, metres.
    pub position: Point,
    /// When the order appears, seconds after the start.
    pub arrival_s: f64,
    /// Optional label from the scenario.
    pub label: Option<String>,
}

/// Redraws allowed for one point before giving up on avoiding no-fly zones.
const MAX_REDRAWS: u32 = 1000;

/// All customers of `scenario`, sorted by arrival time (stable: ties keep plan order).
pub fn generate(scenario: &Scenario) -> Vec<CustomerSeed> {
    let world = &scenario.world;
    let mut out: Vec<CustomerSeed> = scenario
        .customers
        .explicit
        .iter()
        .map(|c| CustomerSeed {
            position: c.position,
            arrival_s: c.arrival_s,
            label: c.label.clone(),
        })
        .collect();
    // Paths around the zones, built only when a generated point's straight line from the
    // warehouse is blocked (most worlds never need them).
    let mut paths: Option<std::sync::Arc<crate::routing::ObstaclePaths>> = None;
    for (gi, group) in scenario.customers.generated.iter().enumerate() {
        let mut rng = rng::stream(scenario.seed, "demand", gi as u64);
        let times = arrival_times(&mut rng, group.count, &group.arrivals);
        for arrival_s in times {
            let position = place(&mut rng, world, &group.placement, &mut paths);
            out.push(CustomerSeed {
                position,
                arrival_s,
                label: None,
            });
        }
    }
    out.sort_by(|a, b| a.arrival_s.total_cmp(&b.arrival_s));
    out
}

fn arrival_times(rng: &mut StreamRng, count: Option<u64>, arrivals: &Arrivals) -> Vec<f64> {
    match *arrivals {
        Arrivals::AtStart => vec![0.0; count.unwrap_or(0) as usize],
        Arrivals::Poisson {
            rate_per_s,
            start_s,
            end_s,
        } => {
            let mut times = Vec::new();
            let mut t = start_s;
            let cap = count.unwrap_or(u64::MAX);
            while (times.len() as u64) < cap {
                t += rng::exponential(rng, 1.0 / rate_per_s);
                if t >= end_s {
                    break;
                }
                times.push(t);
            }
            times
        }
    }
}

fn uniform_in(rng: &mut StreamRng, b: &Bounds) -> Point {
    point(
        b.min.x + unit_f64(rng) * b.width_m(),
        b.min.y + unit_f64(rng) * b.height_m(),
    )
}

/// Whether a generated customer may stand at `p`: inside the bounds, outside every zone, and
/// reachable from the warehouse around the zones (not walled in). A point that fails is drawn
/// again from the same stream, so the customers stay a function of the seed.
fn allowed(
    world: &WorldSpec,
    p: &Point,
    paths: &mut Option<std::sync::Arc<crate::routing::ObstaclePaths>>,
) -> bool {
    if !world.bounds.contains(p) || world.no_fly_zones.iter().any(|z| z.zone.contains(p)) {
        return false;
    }
    let blocked = world
        .no_fly_zones
        .iter()
        .any(|z| z.zone.blocks_segment(&world.warehouse, p));
    if !blocked {
        return true;
    }
    let paths = paths.get_or_insert_with(|| {
        let zones: Vec<_> = world.no_fly_zones.iter().map(|z| z.zone.clone()).collect();
        crate::routing::ObstaclePaths::shared(&zones)
    });
    paths.length_m(&world.warehouse, p).is_ok()
}

fn place(
    rng: &mut StreamRng,
    world: &WorldSpec,
    placement: &Placement,
    paths: &mut Option<std::sync::Arc<crate::routing::ObstaclePaths>>,
) -> Point {
    let mut last = world.warehouse;
    for _ in 0..MAX_REDRAWS {
        let p = draw(rng, world, placement);
        if allowed(world, &p, paths) {
            return p;
        }
        last = p;
    }
    last
}

/// Why a generated group cannot be placed (see [`unplaceable`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unplaceable {
    /// The no-fly zone holding most of the rejected draws, when it holds more than half of
    /// them; `None` when they were rejected mostly for another reason (outside the bounds,
    /// walled in).
    pub zone: Option<String>,
}

/// Whether `placement` can put a customer where one may stand (inside the bounds, outside
/// every zone, reachable from the warehouse): `None` when one of [`MAX_REDRAWS`] draws from a
/// fixed stream can, else which zone took the draws. The same test the generator's redraws
/// make, so a group that fails here would be placed at its last rejected point.
pub fn unplaceable(world: &WorldSpec, placement: &Placement) -> Option<Unplaceable> {
    let mut rng = rng::stream(0, "placement_check", 0);
    let mut paths = None;
    let mut hits = vec![0u32; world.no_fly_zones.len()];
    for _ in 0..MAX_REDRAWS {
        let p = draw(&mut rng, world, placement);
        if allowed(world, &p, &mut paths) {
            return None;
        }
        if let Some(i) = world.no_fly_zones.iter().position(|z| z.zone.contains(&p)) {
            hits[i] += 1;
        }
    }
    let busiest = (0..hits.len())
        .filter(|&i| 2 * hits[i] > MAX_REDRAWS)
        .max_by_key(|&i| (hits[i], std::cmp::Reverse(i)));
    Some(Unplaceable {
        zone: busiest.map(|i| world.no_fly_zones[i].name.clone()),
    })
}

/// One draw of `placement`, before any test of where it fell.
fn draw(rng: &mut StreamRng, world: &WorldSpec, placement: &Placement) -> Point {
    {
        match placement {
            Placement::Uniform { sector: None } => uniform_in(rng, &world.bounds),
            Placement::Uniform {
                sector: Some(sector),
            } => uniform_in_sector(rng, world, *sector),
            Placement::Clustered { centers, sigma_m } => {
                let c = centers[(unit_f64(rng) * centers.len() as f64) as usize % centers.len()];
                let dx: f64 = StandardNormal.sample(rng);
                let dy: f64 = StandardNormal.sample(rng);
                let b = &world.bounds;
                point(
                    (c.x + dx * sigma_m).clamp(b.min.x, b.max.x),
                    (c.y + dy * sigma_m).clamp(b.min.y, b.max.y),
                )
            }
            Placement::SectorWeights { weights } => {
                let total: f64 = weights.iter().sum();
                let mut u = unit_f64(rng) * total;
                let mut sector = weights.len() - 1;
                for (i, w) in weights.iter().enumerate() {
                    if u < *w {
                        sector = i;
                        break;
                    }
                    u -= w;
                }
                uniform_in_sector(rng, world, sector)
            }
        }
    }
}

/// Rejection sampling over the bounds until the point lies in `sector`.
fn uniform_in_sector(rng: &mut StreamRng, world: &WorldSpec, sector: usize) -> Point {
    let mut p = uniform_in(rng, &world.bounds);
    for _ in 0..MAX_REDRAWS {
        if world.sector_of(&p) == Some(sector) {
            return p;
        }
        p = uniform_in(rng, &world.bounds);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::CustomerGroup;

    #[test]
    fn same_seed_same_customers_and_groups_independent() {
        let s = Scenario::paper();
        let a = generate(&s);
        assert_eq!(a.len(), 100);
        assert_eq!(a, generate(&s));
        let mut s2 = s.clone();
        s2.customers.generated.push(CustomerGroup {
            count: Some(5),
            placement: Placement::Uniform { sector: Some(0) },
            arrivals: Arrivals::AtStart,
        });
        let b = generate(&s2);
        assert_eq!(
            &b[..100],
            &a[..],
            "adding a group must not change the first one"
        );
        assert!(
            b[100..]
                .iter()
                .all(|c| s2.world.sector_of(&c.position) == Some(0))
        );
    }

    #[test]
    fn poisson_arrivals_lie_in_window_and_sorted() {
        let mut s = Scenario::paper();
        s.customers.generated[0].count = None;
        s.customers.generated[0].arrivals = Arrivals::Poisson {
            rate_per_s: 0.1,
            start_s: 100.0,
            end_s: 1100.0,
        };
        let c = generate(&s);
        assert!(c.len() > 60 && c.len() < 140, "{} arrivals", c.len());
        assert!(c.iter().all(|c| (100.0..1100.0).contains(&c.arrival_s)));
        assert!(c.windows(2).all(|w| w[0].arrival_s <= w[1].arrival_s));
    }
}
