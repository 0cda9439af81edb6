//! `safegpt vrp FILE [--iterations N] [--time-limit S] [--search-seed K] ...`.
//!
//! FILE is a CVRPLIB instance (`.vrp`, `EUC_2D`) or a scenario (`.scn`): its customers (all
//! of them, whenever they arrive), its warehouse, its aircraft's packages and the longest trip
//! a full battery allows, with `--seed` choosing the scenario's seed. The engine's fleet
//! planner (`routing::vrp`) plans it, and the routes are printed in CVRPLIB's solution format
//! (`Route #k: ...`, nodes numbered from the depot's 0: a `.vrp` file's ids less one, a
//! scenario's customer ids plus one; then `Cost ...`) on stdout. The length, the lower bound,
//! the gap to it, the trials and the time go to stderr as `key=value`. `--write-vrp OUT`
//! writes a scenario's instance as a CVRPLIB file (coordinates in centimetres) for other
//! solvers. `--trip-cost C` adds C per route to the objective; `--energy` sets it, for a
//! scenario, to the take-off and landing energy in metres of cruise, so the plan minimises
//! the energy flown.

use super::tsp::report_parse_error;
use miette::miette;
use safegpt_engine::demand;
use safegpt_engine::geometry::Point;
use safegpt_engine::routing::Costs;
use safegpt_engine::routing::vrp::{
    TripLimit, VrpOptions, VrpProblem, WorldCosts, check_solution, cvrplib, energy_trip_cost_m,
    lower_bound, solve_vrp,
};
use safegpt_engine::world::World;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Arguments of `safegpt vrp`.
#[derive(Debug, clap::Args)]
pub(super) struct VrpArgs {
    /// A CVRPLIB file (TYPE CVRP, EDGE_WEIGHT_TYPE EUC_2D), or a scenario (.scn) whose
    /// customers are planned.
    pub file: PathBuf,
    /// Ruin-and-recreate trials after the first local optimum (0: construction and local
    /// search only). With no time limit the plan is the same on every run.
    #[arg(long, default_value_t = 20_000)]
    pub iterations: u64,
    /// Wall-clock budget for the trials, seconds; stops before `--iterations` if reached.
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Seed of the search.
    #[arg(long, default_value_t = 1)]
    pub search_seed: u64,
    /// A scenario's root seed (which customers it generates); `.scn` files only.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write a scenario's instance as a CVRPLIB file (coordinates in centimetres, unit
    /// demands; the trip limit has no CVRPLIB field and is left out).
    #[arg(long, value_name = "OUT")]
    pub write_vrp: Option<PathBuf>,
    /// Give every customer a demand of 1 (a package each), ignoring the file's demands.
    #[arg(long)]
    pub unit_demands: bool,
    /// Replace the file's capacity.
    #[arg(long)]
    pub capacity: Option<u32>,
    /// A fixed cost added to the objective for every route, in the instance's distance unit
    /// (0: the shortest routes). The printed length stays the routes' length.
    #[arg(long, value_name = "COST", conflicts_with = "energy")]
    pub trip_cost: Option<f64>,
    /// A scenario's plan by energy instead of distance: every trip also costs its take-off
    /// and landing, as metres of cruise of the fleet's first aircraft type; `.scn` files only.
    #[arg(long)]
    pub energy: bool,
}

/// An instance to plan: its costs, demands, capacity and trip limit, and how its nodes are
/// numbered in the printed routes.
struct Instance {
    costs: Box<dyn Costs>,
    demands: Vec<u32>,
    capacity: u32,
    limit: TripLimit,
    /// Fixed cost per route in the objective (`--trip-cost`, or `--energy`'s).
    trip_cost: f64,
    /// The printed number of each node.
    labels: Vec<usize>,
}

/// Runs the command.
pub(super) fn run(args: &VrpArgs) -> miette::Result<ExitCode> {
    let time_limit = match args.time_limit {
        Some(s) if !(s.is_finite() && s >= 0.0) => {
            return Err(miette!(
                "--time-limit must be a number of seconds >= 0, got {s}"
            ));
        }
        Some(s) => Some(Duration::from_secs_f64(s)),
        None => None,
    };
    let is_scenario = args.file.extension().is_some_and(|e| e == "scn");
    let instance = if is_scenario {
        from_scenario(args)?
    } else {
        if args.seed.is_some() || args.write_vrp.is_some() || args.energy {
            return Err(miette!(
                "--seed, --write-vrp and --energy apply to a scenario (.scn), not a .vrp file"
            ));
        }
        from_cvrplib(args)?
    };
    let shown = args.file.display().to_string();
    let problem = VrpProblem::new(
        instance.costs.as_ref(),
        instance.demands.clone(),
        instance.capacity,
        instance.limit.clone(),
    )
    .and_then(|p| p.with_trip_cost(args.trip_cost.unwrap_or(instance.trip_cost)))
    .map_err(|e| miette!("`{shown}` cannot be planned: {e}"))?;
    let options = VrpOptions {
        seed: args.search_seed,
        iterations: args.iterations,
        time_limit,
        ..VrpOptions::default()
    };
    let started = Instant::now();
    let solution = solve_vrp(&problem, &options);
    let elapsed = started.elapsed();
    check_solution(&problem, &solution)
        .map_err(|e| miette!("internal error: the planner's plan is infeasible: {e}"))?;
    let bound = lower_bound(&problem).value();
    let mut out = std::io::stdout().lock();
    let write = |out: &mut std::io::StdoutLock<'_>, line: String| {
        writeln!(out, "{line}").map_err(|e| miette!("cannot write the routes: {e}"))
    };
    for (k, trip) in solution.trips.iter().enumerate() {
        let ids: Vec<String> = trip
            .iter()
            .map(|&c| instance.labels[c].to_string())
            .collect();
        write(&mut out, format!("Route #{}: {}", k + 1, ids.join(" ")))?;
    }
    write(&mut out, format!("Cost {}", solution.length))?;
    eprintln!(
        "length={} routes={} trip_cost={} objective={} lower_bound={:.1} gap_to_bound_pct={:.2} first_length={} trials={} time_s={:.3}",
        solution.length,
        solution.trips.len(),
        problem.trip_cost(),
        solution.length + problem.trip_cost() * solution.trips.len() as f64,
        bound,
        100.0 * (solution.length / bound - 1.0),
        solution.first_length,
        solution.trials,
        elapsed.as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn from_cvrplib(args: &VrpArgs) -> miette::Result<Instance> {
    let shown = args.file.display().to_string();
    let text =
        std::fs::read_to_string(&args.file).map_err(|e| miette!("cannot read `{shown}`: {e}"))?;
    let parsed = cvrplib::parse(&text).map_err(|e| {
        report_parse_error(
            &shown,
            &text,
            &format!("`{shown}` is not a CVRPLIB instance: {e}"),
            e.line(),
        )
    })?;
    let demands = if args.unit_demands {
        (0..parsed.demands.len())
            .map(|i| u32::from(i > 0))
            .collect()
    } else {
        parsed.demands.clone()
    };
    Ok(Instance {
        costs: Box::new(parsed.costs()),
        demands,
        capacity: args.capacity.unwrap_or(parsed.capacity),
        limit: TripLimit::Unlimited,
        trip_cost: 0.0,
        labels: parsed.ids.iter().map(|id| id - 1).collect(),
    })
}

fn from_scenario(args: &VrpArgs) -> miette::Result<Instance> {
    let mut scenario = super::load_scenario(&args.file, &[], false)?.scenario;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let world = World::new(&scenario);
    let points: Vec<Point> = demand::generate(&scenario)
        .iter()
        .map(|c| c.position)
        .collect();
    let shown = args.file.display().to_string();
    let costs = WorldCosts::new(&world, &points)
        .map_err(|e| miette!("`{shown}`: the customers cannot be routed: {e}"))?;
    let (fleet_capacity, limit) =
        TripLimit::of_fleet(&world.aircraft).ok_or_else(|| miette!("`{shown}` has no aircraft"))?;
    let capacity = args.capacity.unwrap_or(fleet_capacity);
    if let Some(out) = &args.write_vrp {
        let text = cvrplib_text(
            &scenario.name,
            scenario.seed,
            world.warehouse(),
            &points,
            capacity,
        );
        safegpt_lab::io::write_atomic(out, text.as_bytes())
            .map_err(|e| miette!("cannot write `{}`: {e}", out.display()))?;
    }
    Ok(Instance {
        costs: Box::new(costs),
        demands: (0..=points.len()).map(|i| u32::from(i > 0)).collect(),
        capacity,
        limit,
        trip_cost: if args.energy {
            energy_trip_cost_m(&world.aircraft[0])
        } else {
            0.0
        },
        labels: (0..=points.len()).collect(),
    })
}

/// A CVRPLIB file of a scenario's instance: the warehouse is node 1, customer `i` node `i + 2`;
/// coordinates in centimetres, rounded.
fn cvrplib_text(name: &str, seed: u64, home: Point, points: &[Point], capacity: u32) -> String {
    let cm = |v: f64| (v * 100.0).round() as i64;
    let mut t = format!(
        "NAME : {name}-seed{seed}\nCOMMENT : \"safegpt vrp --write-vrp, coordinates in cm, unit demands\"\nTYPE : CVRP\nDIMENSION : {}\nEDGE_WEIGHT_TYPE : EUC_2D\nCAPACITY : {capacity}\nNODE_COORD_SECTION\n",
        points.len() + 1
    );
    for (i, p) in std::iter::once(&home).chain(points).enumerate() {
        t.push_str(&format!("{} {} {}\n", i + 1, cm(p.x), cm(p.y)));
    }
    t.push_str("DEMAND_SECTION\n");
    for i in 0..=points.len() {
        t.push_str(&format!("{} {}\n", i + 1, u32::from(i > 0)));
    }
    t.push_str("DEPOT_SECTION\n1\n-1\nEOF\n");
    t
}
