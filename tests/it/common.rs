//! Helpers of the root package's tests that need its crates or its binary; the rest (paths,
//! temporary folders, the fake LLM server) are `safegpt_test_support`'s, re-exported here.

pub(crate) use safegpt_test_support::{fake_llm, fresh_path, proptest_cases, temp_dir};

use safegpt_llm::synthetic::HallucinationRates;
use safegpt_policies::PolicyContext;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `safegpt` binary, run in the repository root.
pub(crate) fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_safegpt"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Runs `safegpt ARGS` in the repository root.
pub(crate) fn safegpt(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Standard output of a run that must succeed (its standard error is shown if it did not).
pub(crate) fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Asserts that two folders hold the same files with the same bytes.
pub(crate) fn assert_same_folders(a: &Path, b: &Path) {
    let (fa, fb) = (files_under(a), files_under(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "different files"
    );
    for (k, v) in &fa {
        assert!(
            v == &fb[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// A report's words on one line: miette wraps long lines where the terminal width says (so
/// where depends on the lengths of the paths in it) and draws a margin; compare these.
pub(crate) fn words(report: &[u8]) -> String {
    String::from_utf8_lossy(report)
        .split_whitespace()
        .filter(|w| *w != "│")
        .collect::<Vec<_>>()
        .join(" ")
}

/// Policies built with the synthetic model hallucinating at `rate` on every kind.
pub(crate) fn synthetic(rate: f64) -> PolicyContext {
    PolicyContext::synthetic(HallucinationRates::uniform(rate))
}

/// Every file under `dir` (at any depth) and its bytes, by path relative to `dir`.
pub(crate) fn files_under(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::report::EpisodeReport;
use safegpt_engine::rng::{self, StreamRng, unit_f64};
use safegpt_engine::trace::{TraceKind, TraceRecord};
use std::collections::BTreeMap;

/// A policy that answers at random, including nonsense: unknown sectors and customers,
/// customers already served, long idles. It exercises every failure path of the engine.
pub(crate) struct Chaos {
    rng: StreamRng,
}

impl Chaos {
    pub(crate) fn new(seed: u64) -> Chaos {
        Chaos {
            rng: rng::stream(seed, "policy", 0),
        }
    }
    fn below(&mut self, n: u32) -> u32 {
        (unit_f64(&mut self.rng) * n as f64) as u32
    }
}

impl Policy for Chaos {
    fn name(&self) -> &str {
        "chaos"
    }
    fn assign_sector(&mut self, obs: &Observation<'_>, _d: DroneId) -> SectorDecision {
        match self.below(10) {
            0 => SectorDecision::Idle,
            _ => SectorDecision::Sector(SectorId(self.below(obs.sector_count() as u32 + 1))),
        }
    }
    fn next_stop(&mut self, _obs: &Observation<'_>, _d: DroneId) -> StopDecision {
        match self.below(10) {
            0 => StopDecision::Idle,
            1 => StopDecision::ReturnToBase,
            _ => StopDecision::MoveToCustomer(CustomerId(self.below(60))),
        }
    }
}

/// Checks the invariants every episode must satisfy, whatever the policy.
pub(crate) fn check_invariants(report: &EpisodeReport, trace: &[TraceRecord]) {
    // Time never goes back.
    assert!(
        trace.windows(2).all(|w| w[0].t_us <= w[1].t_us),
        "time went back"
    );
    // Every package is delivered at most once.
    let mut delivered: BTreeMap<CustomerId, u32> = BTreeMap::new();
    for r in trace {
        if let TraceKind::Delivered { customer } = r.kind {
            *delivered.entry(customer).or_default() += 1;
        }
    }
    assert!(
        delivered.values().all(|&n| n == 1),
        "a customer was served twice"
    );
    assert_eq!(delivered.len() as u32, report.delivered);
    assert!(report.delivered <= report.ordered);
    assert!(report.ordered <= report.total_customers);
    // Per-drone energy balance: start + charged - consumed = end.
    for d in &report.drones {
        let lhs = d.start_kwh + d.charged_kwh - d.energy_used_kwh;
        assert!(
            (lhs - d.end_kwh).abs() <= 1e-9 * d.start_kwh.max(1.0),
            "energy balance of {}: {} + {} - {} != {}",
            d.drone,
            d.start_kwh,
            d.charged_kwh,
            d.energy_used_kwh,
            d.end_kwh
        );
        assert!(d.end_kwh >= 0.0 && d.min_soc_pct >= 0.0);
        assert!(!(d.lost && d.inactive));
    }
    let lost = report.drones.iter().filter(|d| d.lost).count() as u32;
    assert_eq!(lost, report.incidents.lost_drones);
    assert_eq!(
        report.drones.iter().map(|d| d.deliveries).sum::<u32>(),
        report.delivered
    );
}

/// The report of one offline episode of the shipped `scenarios/FILE` with `--set` overrides.
pub(crate) fn shipped_report(file: &str, sets: &[&str]) -> safegpt_engine::report::EpisodeReport {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let loaded =
        safegpt_dsl::load_file(&path, &sets).unwrap_or_else(|d| panic!("{}", d.render_human()));
    safegpt_lab::run::run_episode(
        &loaded.scenario,
        safegpt_engine::sim::SimOptions::default(),
        &PolicyContext::default(),
    )
    .expect("runs")
    .report
}

/// The shipped `scenarios/FILE` with root seed `seed`.
pub(crate) fn shipped_scenario(file: &str, seed: u64) -> safegpt_engine::scenario::Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let mut s = safegpt_dsl::load_file(&path, &[])
        .unwrap_or_else(|e| panic!("{file} does not load: {e:?}"))
        .scenario;
    s.seed = seed;
    s
}

/// One episode of `s` under `policy`, with its trace.
pub(crate) fn run_traced(
    s: &safegpt_engine::scenario::Scenario,
    policy: &mut dyn safegpt_engine::policy::Policy,
) -> safegpt_engine::sim::EpisodeOutcome {
    safegpt_engine::sim::Simulation::new(s, safegpt_engine::sim::SimOptions { trace: true })
        .expect("valid scenario")
        .run_to_end(policy)
}

/// The repository's root, where the root package's tests run the binary.
pub(crate) fn root() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
}
