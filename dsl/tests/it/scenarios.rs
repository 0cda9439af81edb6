//! The shipped scenarios: each loads, `paper.scn` is exactly `Scenario::paper()`.

use safegpt_dsl::{OutputFormat, load_file_in};
use safegpt_engine::scenario::{Arrivals, Placement, Scenario};
use safegpt_test_support::repo_root;
use std::path::{Path, PathBuf};

fn load(name: &str) -> safegpt_dsl::Loaded {
    match load_file_in(repo_root(), Path::new(name), &[]) {
        Ok(l) => l,
        Err(d) => panic!("{name} does not load:\n{}", d.render_human()),
    }
}

/// Every `.scn` under `scenarios/`, sorted.
pub(crate) fn shipped() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut dirs = vec![repo_root().join("scenarios")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "scn") {
                out.push(p.strip_prefix(repo_root()).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn paper_scn_is_the_paper_scenario() {
    let l = load("scenarios/paper.scn");
    assert_eq!(l.scenario, Scenario::paper());
    assert_eq!(l.scenario.validate(), Ok(()));
    assert_eq!(
        l.outputs.formats,
        vec![OutputFormat::Json, OutputFormat::Csv]
    );
    assert!(l.sweep.is_none());
    assert_eq!(l.source_hash.len(), 64);
    assert_eq!(l.source_hash, load("scenarios/paper.scn").source_hash);
}

#[test]
fn every_top_level_scenario_loads() {
    let names: Vec<PathBuf> = shipped()
        .into_iter()
        .filter(|p| !p.starts_with("scenarios/common"))
        .collect();
    assert!(names.len() >= 7, "{names:?}");
    for n in names {
        let l = load(n.to_str().unwrap());
        assert_eq!(l.scenario.validate(), Ok(()), "{n:?}");
    }
}

#[test]
fn rush_hour_is_poisson() {
    let s = load("scenarios/rush_hour.scn").scenario;
    let g = &s.customers.generated[1];
    assert_eq!(g.count, None);
    match g.arrivals {
        Arrivals::Poisson {
            rate_per_s,
            start_s,
            end_s,
        } => {
            assert!((rate_per_s - 4.0 / 60.0).abs() < 1e-12);
            assert_eq!((start_s, end_s), (300.0, 2100.0));
        }
        ref a => panic!("{a:?}"),
    }
    assert_eq!(s.horizon.duration_s, 3600.0);
}

#[test]
fn mixed_fleet_has_two_groups_and_polygon_sectors() {
    let s = load("scenarios/mixed_fleet.scn").scenario;
    assert_eq!(s.fleet.len(), 2);
    assert_eq!(s.aircraft.len(), 2);
    assert_eq!(s.aircraft[s.fleet[1].aircraft].name, "quad");
    assert!((s.aircraft[1].rotor.weight_n - 2.5 * 9.80665).abs() < 1e-9);
    assert_eq!(s.world.sectors.len(), 2);
    assert_eq!(s.customers.generated.len(), 2);
    assert_eq!(
        s.customers.generated[1].placement,
        Placement::Uniform { sector: Some(1) }
    );
}

#[test]
fn fleet_sweep_expands_in_order() {
    let l = load("scenarios/fleet_sweep.scn");
    let sweep = l.sweep.as_ref().unwrap();
    // 6 fleet sizes x 10 seeds x 3 policies, the first axis varying slowest.
    assert_eq!(sweep.len(), 180);
    let runs = l.expand_sweep().unwrap();
    assert_eq!(runs.len(), 180);
    assert_eq!(runs[0].scenario.fleet_size(), 5);
    assert_eq!(runs[0].scenario.seed, 1);
    assert_eq!(runs[0].labels["policy"], "greedy");
    assert_eq!(runs[1].labels["policy"], "gpt_only");
    assert_eq!(runs[2].labels["policy"], "safegpt");
    assert_eq!(runs[3].scenario.seed, 2);
    assert_eq!(runs[27].scenario.seed, 10);
    assert_eq!(runs[30].scenario.fleet_size(), 10);
    assert_eq!(runs[179].scenario.fleet_size(), 200);
    assert_eq!(runs[179].labels["fleet.size"], "200");
    assert_eq!(runs[179].labels["policy"], "safegpt");
    assert_eq!(runs[179].labels["seed"], "10");
}
