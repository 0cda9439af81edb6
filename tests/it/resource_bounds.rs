//! Resource bounds: a scenario that asks for absurd sizes is refused at validation, at once,
//! with a diagnostic that names the file, line and column and the limit, instead of
//! exhausting memory; the sizes other studies need (1,000 drones, 100,000 customers) load;
//! and output files are written atomically, so a reader (or a crash) never sees half a file.

use safegpt_engine::scenario::{MAX_CUSTOMERS, MAX_DECISION_STEPS, MAX_DRONES};
use std::time::{Duration, Instant};

const BASE: &str = "name = \"big\"
world { bounds = square(2 km) }
aircraft a { preset = paper_table }
fleet {
    size = 10
    aircraft = a
}
chargers { count = 4; power = 360 kW }
customers {
    generate {
        count = 100
    }
}
horizon = 300 steps of 10 s
";

/// Loads `text` with `sets`; returns the one problem, which must be `too_large`.
fn refused(text: &str, sets: &[&str]) -> safegpt_dsl::Problem {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let started = Instant::now();
    let err = safegpt_dsl::load_str("big.scn", text, &sets).expect_err("refused");
    assert!(
        started.elapsed() < Duration::from_secs(2),
        "refusing took {:?}",
        started.elapsed()
    );
    let problems = err.problems();
    assert_eq!(problems.len(), 1, "{}", err.render_human());
    let p = problems[0].clone();
    assert_eq!(p.code, "scn::engine::too_large", "{}", err.render_human());
    assert!(
        p.help
            .as_deref()
            .unwrap_or("")
            .contains("docs/reliability.md")
    );
    p
}

#[test]
fn a_trillion_customers_are_refused_at_their_generate_block() {
    let text = BASE.replace("count = 100", "count = 1000000000000");
    let p = refused(&text, &[]);
    assert!(
        p.message.contains("customers = 1000000000000")
            && p.message.contains(&format!("{MAX_CUSTOMERS}")),
        "{}",
        p.message
    );
    assert_eq!((p.file.as_deref(), p.line), (Some("big.scn"), 10), "{p:?}");
}

#[test]
fn a_poisson_process_expecting_billions_of_orders_is_refused() {
    let text = BASE.replace(
        "count = 100",
        "arrivals = poisson(rate = 1000000 /s, from = 0 s, until = 1 h)",
    );
    let p = refused(&text, &[]);
    assert!(
        p.message.contains("customers = 3600000000"),
        "{}",
        p.message
    );
    assert_eq!(p.line, 10, "{p:?}");
}

#[test]
fn a_billion_step_horizon_is_refused_where_it_is_set() {
    let p = refused(BASE, &["horizon=1000000000 steps of 10 s"]);
    assert!(
        p.message
            .contains("decision steps in the horizon = 1000000000")
            && p.message.contains(&format!("{MAX_DECISION_STEPS}")),
        "{}",
        p.message
    );
    assert_eq!(p.file.as_deref(), Some("<--set 1>"), "{p:?}");
    let text = BASE.replace("300 steps of 10 s", "1000000000 steps of 10 s");
    let p = refused(&text, &[]);
    assert_eq!((p.line, p.column), (14, 11), "{p:?}");
}

#[test]
fn a_billion_drones_are_refused_at_the_fleet_size() {
    let text = BASE.replace("size = 10", "size = 1000000000");
    let p = refused(&text, &[]);
    assert!(
        p.message.contains("fleet size = 1000000000")
            && p.message.contains(&format!("{MAX_DRONES}")),
        "{}",
        p.message
    );
    assert_eq!((p.line, p.column), (5, 12), "{p:?}");
}

#[test]
fn the_limits_leave_room_for_large_studies() {
    const { assert!(MAX_DRONES >= 1_000 * 10) };
    const { assert!(MAX_CUSTOMERS >= 100_000.0 * 10.0) };
    let text = BASE
        .replace("size = 10", "size = 1000")
        .replace("count = 100", "count = 100000");
    let loaded = safegpt_dsl::load_str("big.scn", &text, &[])
        .unwrap_or_else(|d| panic!("{}", d.render_human()));
    assert_eq!(loaded.scenario.fleet_size(), 1000);
    // The world builds (customers drawn, sectors assigned) in reasonable time.
    let started = Instant::now();
    let sim = safegpt_engine::sim::Simulation::new(
        &loaded.scenario,
        safegpt_engine::sim::SimOptions::default(),
    );
    assert!(sim.is_ok());
    assert!(started.elapsed() < Duration::from_secs(20));
}

#[test]
fn a_reader_never_sees_half_a_file() {
    let dir = std::env::temp_dir().join(format!("safegpt-atomic-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("trace.jsonl");
    let small = vec![b'a'; 256 * 1024];
    let large = vec![b'b'; 1024 * 1024];
    safegpt_lab::io::write_atomic(&path, &small).unwrap();
    let stop = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|scope| {
        let reader = scope.spawn(|| {
            let mut reads = 0;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let got = std::fs::read(&path).unwrap();
                assert!(
                    got == small || got == large,
                    "a partial file of {} bytes",
                    got.len()
                );
                reads += 1;
            }
            reads
        });
        for i in 0..40 {
            let bytes = if i % 2 == 0 { &large } else { &small };
            safegpt_lab::io::write_atomic(&path, bytes).unwrap();
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        assert!(reader.join().unwrap() > 0);
    });
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 1, "temporary files left behind");
    let _ = std::fs::remove_dir_all(dir);
}
