//! Fleet routing: the trips of a fleet that reloads at one depot, near the optimum.
//!
//! The problem ([`VrpProblem`]) is multi-trip capacitated routing with a trip limit: every
//! customer is served once, each trip carries at most the capacity and, for drones, is short
//! enough for its number of stops to keep the battery reserve ([`TripLimit`]). Vehicles reload
//! at the depot, so the distance objective does not depend on which vehicle flies which trip
//! and the fleet size only decides how the trips are queued.
//!
//! [`solve_vrp`] builds a plan in three stages:
//! 1. Clarke and Wright's savings over the near pairs ([`savings`]);
//! 2. local search between and inside trips, then exact ordering of every trip of at most
//!    [`EXACT_STOPS`] stops ([`local`]);
//! 3. ruin and recreate with simulated annealing, for [`VrpOptions::iterations`] trials or
//!    [`VrpOptions::time_limit`], each new best polished by the local search ([`ruin`]).
//!
//! [`lower_bound`] gives a valid bound to measure plans against ([`bound`]).
//!
//! Determinism: with an iteration count and no time limit the plan is a pure function of the
//! problem and the options (one `Pcg64Mcg` seeded with [`VrpOptions::seed`], every tie broken
//! by index); a time limit stops after however many trials fit.

mod bound;
pub mod cvrplib;
mod local;
mod plan;
mod problem;
mod ruin;
mod savings;

pub use bound::{LowerBound, MST_UP_TO, lower_bound};
pub use local::EXACT_STOPS;
pub use problem::{TripLimit, VrpError, VrpProblem, WorldCosts, energy_trip_cost_m};

use super::costs::Costs;
use plan::NONE;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ruin::RuinRecreate;
use std::time::{Duration, Instant};

/// How [`solve_vrp`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct VrpOptions {
    /// Seed of the trial generator. Default 1.
    pub seed: u64,
    /// Ruin-and-recreate trials after the first local optimum (0: construction and local
    /// search only). Default 20,000.
    pub iterations: u64,
    /// Wall-clock budget for the trials; `None` (default) runs all `iterations`.
    pub time_limit: Option<Duration>,
    /// Candidate-list length of the local search and the recreate step. Default 30.
    pub neighbours: usize,
}

impl Default for VrpOptions {
    fn default() -> Self {
        VrpOptions {
            seed: 1,
            iterations: 20_000,
            time_limit: None,
            neighbours: 30,
        }
    }
}

/// A plan: its trips (customer node indices, in visiting order) and length.
#[derive(Clone, Debug, PartialEq)]
pub struct VrpSolution {
    /// The trips, each leaving the depot and returning to it.
    pub trips: Vec<Vec<usize>>,
    /// Total length of the trips, in the costs' unit.
    pub length: f64,
    /// Customers no trip can serve (even alone, too far for the trip limit).
    pub unservable: Vec<usize>,
    /// Length after construction and the first local search.
    pub first_length: f64,
    /// Ruin-and-recreate trials run.
    pub trials: u64,
}

/// Plans the trips of `problem`.
pub fn solve_vrp<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    options: &VrpOptions,
) -> VrpSolution {
    let started = Instant::now();
    let n = problem.costs.len();
    let unservable: Vec<usize> = (1..n).filter(|&c| !problem.servable(c)).collect();
    if n <= 1 || unservable.len() == n - 1 {
        return VrpSolution {
            trips: Vec::new(),
            length: 0.0,
            unservable,
            first_length: 0.0,
            trials: 0,
        };
    }
    let near = problem.costs.neighbours(options.neighbours.clamp(1, n - 1));
    let mut best = savings::savings(problem, &near);
    local::improve(problem, &near, &mut best);
    best.compact();
    let first_length = best.exact_length(problem);
    let first_objective = best.objective(problem);
    let mut rng = Pcg64Mcg::seed_from_u64(options.seed);
    let mut current = best.clone();
    let mut trial = current.clone();
    let (mut best_obj, mut current_obj) = (first_objective, first_objective);
    let per_customer = first_length / (n - 1) as f64;
    let (t0, t1) = (0.3 * per_customer, 0.003 * per_customer);
    let operator = RuinRecreate::default();
    let mut removed = Vec::new();
    let deadline = options.time_limit.map(|t| started + t);
    let mut trials = 0;
    while trials < options.iterations {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        // How far through the budget: by trials, or by time when a limit is set and is
        // nearer, so a run cut by the clock still ends cold.
        let by_time = options.time_limit.map_or(0.0, |t| {
            started.elapsed().as_secs_f64() / t.as_secs_f64().max(1e-9)
        });
        let progress = (trials as f64 / options.iterations as f64)
            .max(by_time)
            .min(1.0);
        let temperature = t0 * (t1 / t0).powf(progress);
        trial.clone_from(&current);
        operator.apply(problem, &near, &mut trial, &mut rng, &mut removed);
        trials += 1;
        let trial_obj = trial.objective(problem);
        if trial_obj < best_obj - 1e-7 {
            local::improve(problem, &near, &mut trial);
            let polished = trial.objective(problem);
            best.clone_from(&trial);
            best_obj = polished;
            current.clone_from(&trial);
            current_obj = polished;
            continue;
        }
        let threshold = current_obj - temperature * rng.random::<f64>().max(1e-300).ln();
        if trial_obj < threshold {
            std::mem::swap(&mut current, &mut trial);
            current_obj = trial_obj;
        }
    }
    best.compact();
    let length = best.exact_length(problem);
    VrpSolution {
        trips: best.node_trips(),
        length,
        unservable,
        first_length,
        trials,
    }
}

/// Re-plans around an existing plan, for orders that arrive over time: the customers of
/// `problem` that `trips` leaves out are each put at their cheapest feasible place (or on a
/// trip of their own), and the local search then improves the plan starting from them, so
/// the repair stays near the new orders. The plan is never made longer than the insertions
/// left it. `trips` must be feasible and serve each customer at most once.
pub fn repair<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    trips: &[Vec<usize>],
    neighbours: usize,
) -> Result<VrpSolution, VrpError> {
    let (plan, first_length) = repair_plan(problem, trips, neighbours)?;
    Ok(finished(problem, &plan, first_length))
}

/// A repaired or improved `plan` as a solution (no trials).
fn finished<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    plan: &plan::Plan,
    first_length: f64,
) -> VrpSolution {
    let n = problem.costs.len();
    VrpSolution {
        trips: plan.node_trips(),
        length: plan.exact_length(problem),
        unservable: (1..n).filter(|&c| !problem.servable(c)).collect(),
        first_length,
        trials: 0,
    }
}

/// [`repair`]'s work: the repaired plan, and its length after the insertions.
fn repair_plan<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    trips: &[Vec<usize>],
    neighbours: usize,
) -> Result<(plan::Plan, f64), VrpError> {
    let n = problem.costs.len();
    let mut plan = plan::Plan::empty(n);
    for (t, trip) in trips.iter().enumerate() {
        let stops: Vec<u32> = trip.iter().map(|&c| c as u32).collect();
        let bad = |why: String| VrpError::BadPlan { trip: t, why };
        if let Some(&c) = trip.iter().find(|&&c| c == 0 || c >= n) {
            return Err(bad(format!("node {c} is not a customer")));
        }
        if let Some(&c) = trip
            .iter()
            .find(|&&c| plan.trip_of[c] != NONE || trip.iter().filter(|&&x| x == c).count() > 1)
        {
            return Err(bad(format!("customer {c} is served twice")));
        }
        let (load, length) = (problem.load(&stops), problem.trip_length(&stops));
        if !problem.fits(stops.len(), load, length) {
            return Err(bad(format!("it carries {load} and is {length:.3} long")));
        }
        if !stops.is_empty() {
            plan.add_trip(problem, &stops);
        }
    }
    let missing: Vec<u32> = (1..n as u32)
        .filter(|&c| plan.trip_of[c as usize] == NONE && problem.servable(c as usize))
        .collect();
    let k = neighbours.clamp(1, n.max(2) - 1);
    let near = if missing.len() * k * 8 < n {
        local_neighbours(problem, &plan, &missing, k)
    } else {
        problem.costs.neighbours(k)
    };
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    for &c in &missing {
        ruin::insert_cheapest(problem, &near, &mut plan, c, 0.0, &mut rng);
    }
    let first_length = plan.exact_length(problem);
    local::improve_around(problem, &near, &mut plan, &missing);
    plan.compact();
    Ok((plan, first_length))
}

/// Neighbour lists for a local repair: the `k` nearest nodes of each customer in `missing`
/// (found by a scan of all nodes), the customers on those nodes' trips, and for each of them
/// its `k` nearest within that set; every other list is empty, so the search cannot wander
/// off. Costs `O(m n + s²)` for `m` missing customers and a set of `s`, instead of building
/// every list.
fn local_neighbours<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    plan: &plan::Plan,
    missing: &[u32],
    k: usize,
) -> crate::routing::Neighbours {
    let n = problem.costs.len();
    let mut local: Vec<u32> = Vec::new();
    let mut inside = vec![false; n];
    let mut add = |c: u32, local: &mut Vec<u32>| {
        if !inside[c as usize] {
            inside[c as usize] = true;
            local.push(c);
        }
    };
    for &m in missing {
        add(m, &mut local);
        let mut row: Vec<(f64, u32)> = (0..n as u32)
            .filter(|&j| j != m)
            .map(|j| (problem.cost(m, j), j))
            .collect();
        let cut = k.min(row.len());
        if cut < row.len() {
            row.select_nth_unstable_by(cut, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        for &(_, j) in &row[..cut] {
            add(j, &mut local);
            let t = plan.trip_of[j as usize];
            if j != 0 && t != NONE {
                for &c in &plan.trips[t as usize] {
                    add(c, &mut local);
                }
            }
        }
    }
    let mut rows: Vec<Vec<(f64, u32)>> = vec![Vec::new(); n];
    for &i in &local {
        let mut row: Vec<(f64, u32)> = local
            .iter()
            .filter(|&&j| j != i)
            .map(|&j| (problem.cost(i, j), j))
            .collect();
        row.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        row.truncate(k);
        rows[i as usize] = row;
    }
    crate::routing::Neighbours::from_rows(rows)
}

/// Improves a complete plan with the local search alone (every customer examined); the
/// result is never longer. For tests and for polishing a plan made elsewhere.
pub fn improve<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    trips: &[Vec<usize>],
    neighbours: usize,
) -> Result<VrpSolution, VrpError> {
    let (mut plan, first_length) = repair_plan(problem, trips, neighbours)?;
    let n = problem.costs.len();
    let near = problem.costs.neighbours(neighbours.clamp(1, n.max(2) - 1));
    local::improve(problem, &near, &mut plan);
    plan.compact();
    Ok(finished(problem, &plan, first_length))
}

/// Whether `solution` serves every servable customer of `problem` exactly once, with every
/// trip within the capacity and the trip limit; `Err` says what is wrong.
pub fn check_solution<C: Costs + ?Sized>(
    problem: &VrpProblem<'_, C>,
    solution: &VrpSolution,
) -> Result<(), String> {
    let n = problem.costs.len();
    let mut seen = vec![NONE; n];
    for (t, trip) in solution.trips.iter().enumerate() {
        if trip.is_empty() {
            return Err(format!("trip {t} is empty"));
        }
        let stops: Vec<u32> = trip.iter().map(|&c| c as u32).collect();
        for &c in trip {
            if c == 0 || c >= n {
                return Err(format!("trip {t} visits node {c}, not a customer"));
            }
            if seen[c] != NONE {
                return Err(format!("customer {c} is on trips {} and {t}", seen[c]));
            }
            seen[c] = t as u32;
        }
        let (load, length) = (problem.load(&stops), problem.trip_length(&stops));
        if !problem.fits(stops.len(), load, length) {
            return Err(format!(
                "trip {t} carries {load} of {} and is {length:.3} long, over its limit {:.3}",
                problem.capacity,
                problem.limit.max_length(stops.len())
            ));
        }
    }
    for (c, &trip) in seen.iter().enumerate().skip(1) {
        let listed = solution.unservable.contains(&c);
        if trip == NONE && !listed {
            return Err(format!("customer {c} is not served"));
        }
        if listed && problem.servable(c) {
            return Err(format!("customer {c} is servable but listed as not"));
        }
    }
    let total: f64 = solution
        .trips
        .iter()
        .map(|t| problem.trip_length(&t.iter().map(|&c| c as u32).collect::<Vec<_>>()))
        .sum();
    if (total - solution.length).abs() > 1e-6 * total.max(1.0) {
        return Err(format!(
            "length {} but the trips add up to {total}",
            solution.length
        ));
    }
    Ok(())
}
