//! Take-off selection of the `classical` policy: route first, cluster second.
//!
//! Right after take-off the drone's trip is cut from a partition of all the sector's candidates
//! into trips: a giant tour through them, split optimally (Beasley) into consecutive trips
//! within the drone's packages and usable energy, or what is left of the partition the previous
//! drone sent to the sector took its trip from, whichever needs less energy. The rest of the
//! partition is kept, per sector, for the next drone.

use super::Classical;
#[cfg(doc)]
use super::ClassicalParams;
use super::energy::trip_energy_j;
use super::ordering::SubCosts;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{CustomerId, SectorId};
use safegpt_engine::policy::DroneView;
use safegpt_engine::routing::{Costs, MatrixCosts, solve_closed};

impl Classical {
    /// The trip to fly from the best known partition of the sector's candidates into trips:
    /// a fresh route-first cluster-second split ([`Classical::split`]), or what is left of the
    /// partition the last drone sent here took its trip from, whichever needs less energy.
    /// The trip is the feasible one with the least energy per package (ties: more packages,
    /// then the lowest customer id). Returns nodes of `legs` (candidate `i` is node `i + 1`);
    /// `None` if nothing fits.
    pub(super) fn trip_from_split(
        &mut self,
        model: &AircraftModel,
        me: &DroneView,
        sector: SectorId,
        candidates: &[(CustomerId, Point)],
        legs: &MatrixCosts,
    ) -> Option<Vec<usize>> {
        let capacity = me.packages as usize;
        // The drone is airborne already: its take-off hover is paid.
        let usable_j = me.battery_j + model.takeoff_energy_j() - model.reserve_j();
        let node_of = |c: CustomerId| {
            candidates
                .binary_search_by_key(&c, |&(id, _)| id)
                .ok()
                .map(|i| i + 1)
        };
        let cached: Option<Vec<Vec<usize>>> = self.partitions.get(sector.index()).and_then(|p| {
            let trips: Vec<Vec<usize>> = p
                .iter()
                .map(|t| t.iter().filter_map(|&c| node_of(c)).collect::<Vec<usize>>())
                .filter(|t| !t.is_empty())
                .collect();
            let covered: usize = trips.iter().map(Vec::len).sum();
            let within_capacity = trips.iter().all(|t| t.len() <= capacity);
            (covered == candidates.len() && within_capacity).then_some(trips)
        });
        let fresh = self.split(legs, model, capacity, usable_j);
        let cached = cached.map(|trips| {
            let trips: Vec<(f64, Vec<usize>)> = trips
                .into_iter()
                .map(|t| {
                    let t = self.closed_order(legs, &t);
                    (trip_energy_j(model, legs, &t), t)
                })
                .collect();
            (trips.iter().map(|t| t.0).sum::<f64>(), trips)
        });
        let mut best = match (fresh, cached) {
            (Some(f), Some(c)) => {
                if c.0 < f.0 {
                    c
                } else {
                    f
                }
            }
            (f, c) => f.or(c)?,
        };
        let pick = best
            .1
            .iter()
            .enumerate()
            .filter(|(_, t)| t.0 <= usable_j && t.1.len() <= capacity)
            .min_by(|(_, a), (_, b)| {
                let per = |t: &(f64, Vec<usize>)| t.0 / t.1.len() as f64;
                per(a)
                    .total_cmp(&per(b))
                    .then(b.1.len().cmp(&a.1.len()))
                    .then(a.1.iter().min().cmp(&b.1.iter().min()))
            })
            .map(|(i, _)| i)?;
        let chosen = best.1.remove(pick).1;
        if self.partitions.len() <= sector.index() {
            self.partitions.resize(sector.index() + 1, Vec::new());
        }
        self.partitions[sector.index()] = best
            .1
            .iter()
            .map(|t| t.1.iter().map(|&n| candidates[n - 1].0).collect())
            .collect();
        Some(chosen)
    }

    /// Route first, cluster second over all candidates (nodes `1..=m` of `legs`, the drone
    /// over the warehouse at node 0, the warehouse itself at node `m + 1`): a giant tour from
    /// the warehouse (`routing::solve_closed`, [`ClassicalParams::split_kicks_per_node`] kicks
    /// per node), then Beasley's optimal split of it, in both directions, into consecutive
    /// trips of at most `capacity` customers and `usable_j` joules, each ordered exactly by
    /// [`Classical::closed_order`]. Returns the total energy and the trips with their energies,
    /// joules; `None` if some customer fits no trip.
    ///
    /// This is `routing::build_trips`'s scheme with the aircraft model's energies and a kick
    /// budget the policy controls (`build_trips` spends 50 kicks per node on its giant tour,
    /// which made episodes 40 times slower for no gain; see `docs/routing.md`).
    fn split(
        &self,
        legs: &MatrixCosts,
        model: &AircraftModel,
        capacity: usize,
        usable_j: f64,
    ) -> Option<Partition> {
        let home = legs.len() - 1;
        let nodes: Vec<usize> = std::iter::once(home).chain(1..home).collect();
        let sub = SubCosts {
            legs,
            nodes: &nodes,
        };
        let options = self.solver(nodes.len(), 1, self.params.split_kicks_per_node);
        let giant: Vec<usize> = solve_closed(&sub, &options).order()[1..]
            .iter()
            .map(|&i| nodes[i])
            .collect();
        let n = giant.len();
        // windows[j][l - 1]: the trip through giant[j..j + l], while it fits the battery (with
        // a metric, a longer window never needs less energy). A trip's energy does not depend
        // on its direction, so the backward split reads the same table.
        let windows: Vec<Vec<(f64, Vec<usize>)>> = (0..n)
            .map(|j| {
                let mut row = Vec::new();
                for i in j + 1..=(j + capacity).min(n) {
                    let trip = self.closed_order(legs, &giant[j..i]);
                    let energy_j = trip_energy_j(model, legs, &trip);
                    if energy_j > usable_j {
                        break;
                    }
                    row.push((energy_j, trip));
                }
                row
            })
            .collect();
        let forward = split_sequence(n, capacity, |j, i| windows[j].get(i - j - 1));
        let backward = split_sequence(n, capacity, |j, i| windows[n - i].get(i - j - 1));
        match (forward, backward) {
            (Some(f), Some(b)) => Some(if b.0 < f.0 { b } else { f }),
            (f, b) => f.or(b),
        }
    }
}

/// A partition into trips with its total energy: `(total J, [(trip J, customers in order)])`.
type Partition = (f64, Vec<(f64, Vec<usize>)>);

/// Beasley's split: the cheapest cut of a sequence of `n` customers into consecutive trips of
/// at most `capacity`, by dynamic programming; `window(j, i)` is the trip through positions
/// `j..i` with its energy, or `None` when it does not fit. `None` if no cut exists.
fn split_sequence<'a>(
    n: usize,
    capacity: usize,
    window: impl Fn(usize, usize) -> Option<&'a (f64, Vec<usize>)>,
) -> Option<Partition> {
    let mut best = vec![f64::INFINITY; n + 1];
    let mut from = vec![usize::MAX; n + 1];
    best[0] = 0.0;
    for j in 0..n {
        if !best[j].is_finite() {
            continue;
        }
        for i in j + 1..=(j + capacity).min(n) {
            let Some((energy_j, _)) = window(j, i) else {
                break;
            };
            if best[j] + energy_j < best[i] {
                best[i] = best[j] + energy_j;
                from[i] = j;
            }
        }
    }
    if !best[n].is_finite() {
        return None;
    }
    let mut trips = Vec::new();
    let mut i = n;
    while i > 0 {
        let j = from[i];
        trips.push(window(j, i)?.clone());
        i = j;
    }
    trips.reverse();
    Some((best[n], trips))
}
