//! Parse and validate a scenario with 10,000 explicitly listed customers (target: < 50 ms in
//! release).

use criterion::{Criterion, criterion_group, criterion_main};
use std::fmt::Write as _;
use std::hint::black_box;

/// A valid scenario whose customers are a 10,000-entry `list`, on a deterministic grid with
/// arrival times.
pub fn big_scenario(customers: usize) -> String {
    let mut s = String::from(
        "name = \"big\"\nworld { bounds = square(10 km) }\nfleet { size = 50; aircraft = paper_table }\nchargers { count = 10; power = 360 kW }\nhorizon = 300 steps of 10 s\ncustomers {\n    list = [\n",
    );
    for i in 0..customers {
        let x = (i % 100) as f64 * 90.0 - 4500.0;
        let y = (i / 100) as f64 * 90.0 - 4500.0;
        let _ = writeln!(s, "        ({x:.1} m, {y:.1} m, {} s),", i % 600);
    }
    s.push_str("    ]\n}\n");
    s
}

fn bench(c: &mut Criterion) {
    let src = big_scenario(10_000);
    let loaded =
        safegpt_dsl::load_str("big.scn", &src, &[]).expect("the benchmark scenario is valid");
    assert_eq!(loaded.scenario.customers.explicit.len(), 10_000);
    c.bench_function("parse+validate 10k customers", |b| {
        b.iter(|| {
            safegpt_dsl::load_str("big.scn", black_box(&src), &[])
                .map(|l| l.scenario.customers.explicit.len())
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
