//! `safegpt vrp`: a CVRPLIB file or a scenario in, routes in CVRPLIB's solution format out.

use crate::common;

use common::{ok, safegpt, temp_dir};

/// The routes (node numbers) and the `Cost` line of the standard output.
fn routes(stdout: &str) -> (Vec<Vec<usize>>, f64) {
    let mut trips = Vec::new();
    let mut cost = f64::NAN;
    for line in stdout.lines() {
        if let Some(rest) = line.strip_prefix("Route #") {
            let (_, nodes) = rest.split_once(':').expect("Route #k: ...");
            trips.push(
                nodes
                    .split_whitespace()
                    .map(|t| t.parse().unwrap())
                    .collect(),
            );
        } else if let Some(c) = line.strip_prefix("Cost ") {
            cost = c.parse().unwrap();
        }
    }
    (trips, cost)
}

#[test]
fn a_cvrplib_file_is_planned_and_every_customer_routed_once() {
    let out = safegpt(&[
        "vrp",
        "tests/data/cvrplib/X-n101-k25.vrp",
        "--iterations",
        "2000",
    ]);
    let (trips, cost) = routes(&ok(&out));
    let mut seen: Vec<usize> = trips.iter().flatten().copied().collect();
    seen.sort_unstable();
    assert_eq!(seen, (1..=100).collect::<Vec<_>>());
    // Within 5 % of the optimum 27,591 after 2,000 trials.
    assert!(cost <= 27_591.0 * 1.05, "{cost}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("lower_bound=") && err.contains("trials=2000"),
        "{err}"
    );
}

#[test]
fn a_scenario_exports_the_instance_it_plans() {
    let file = temp_dir("cli_vrp_export").join("paper.vrp");
    let file_s = file.to_str().unwrap();
    let out = safegpt(&[
        "vrp",
        "scenarios/paper.scn",
        "--seed",
        "2",
        "--iterations",
        "500",
        "--write-vrp",
        file_s,
    ]);
    let (trips, metres) = routes(&ok(&out));
    assert_eq!(trips.iter().map(Vec::len).sum::<usize>(), 100);
    assert!(trips.iter().all(|t| t.len() <= 4));
    // The same plan measured in the exported file's centimetres.
    let again = safegpt(&["vrp", file_s, "--iterations", "500"]);
    let (_, centimetres) = routes(&ok(&again));
    assert!(
        (centimetres / 100.0 - metres).abs() <= 0.005 * metres,
        "{centimetres} cm against {metres} m"
    );
}

#[test]
fn bad_input_names_the_line_or_the_option() {
    let bad = temp_dir("cli_vrp_bad").join("bad.vrp");
    std::fs::write(
        &bad,
        "NAME : x\nTYPE : CVRP\nDIMENSION : 2\nCAPACITY : 4\nNODE_COORD_SECTION\n1 0 0\n2 1 y\n",
    )
    .unwrap();
    let out = safegpt(&["vrp", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("line 7") && err.contains("finite coordinate"),
        "{err}"
    );
    let out = safegpt(&["vrp", "tests/data/cvrplib/X-n101-k25.vrp", "--seed", "3"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("apply to a scenario"));
    let out = safegpt(&["vrp", "tests/data/cvrplib/X-n101-k25.vrp", "--energy"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("apply to a scenario"));
    let out = safegpt(&["vrp", "tests/data/cvrplib/X-n101-k25.vrp", "--trip-cost=-5"]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cost per trip")
            && String::from_utf8_lossy(&out.stderr).contains("got -5"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `--energy` prices every trip at its take-off and landing (about 5.4 km of cruise for the
/// paper's aircraft); on `paper.scn` the plan needs its 25 trips either way, so the routes are
/// the same and only the objective grows.
#[test]
fn the_energy_objective_prices_every_trip() {
    let field = |err: &str, key: &str| -> f64 {
        err.split_whitespace()
            .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
            .unwrap_or_else(|| panic!("{key} in {err}"))
            .parse()
            .unwrap()
    };
    let run = |extra: &[&str]| {
        let mut args = vec!["vrp", "scenarios/paper.scn", "--iterations", "300"];
        args.extend_from_slice(extra);
        let out = safegpt(&args);
        let (trips, cost) = routes(&ok(&out));
        (
            trips,
            cost,
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (trips, cost, err) = run(&[]);
    let (energy_trips, energy_cost, energy_err) = run(&["--energy"]);
    assert_eq!(field(&err, "trip_cost"), 0.0);
    let per_trip = field(&energy_err, "trip_cost");
    assert!((5_000.0..6_000.0).contains(&per_trip), "{energy_err}");
    assert_eq!((trips.len(), energy_trips.len()), (25, 25));
    assert!(
        (cost - energy_cost).abs() < 1e-6 * cost,
        "{cost} vs {energy_cost}"
    );
    let objective = field(&energy_err, "objective");
    assert!((objective - (energy_cost + 25.0 * per_trip)).abs() < 1e-3 * objective);
}
