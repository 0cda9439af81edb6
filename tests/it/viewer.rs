//! The episode viewer: the page's data against the trace and the report, the page's size and
//! self-containment, `safegpt view` and `run --view` (the page in a real browser is
//! `slow::browser`).

use crate::common;
use crate::common::root;
use common::synthetic;

use regex::Regex;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::report::EpisodeReport;
use safegpt_engine::scenario::{Horizon, Scenario};
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_engine::trace::{TraceKind, TraceRecord};
use safegpt_lab::run::run_episode;
use safegpt_lab::view::{self, EpisodeView, MarkerKind, ViewError};
use safegpt_policies::PolicyContext;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh folder under the test output (`target/tmp/viewer/NAME`).
pub(crate) fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("viewer")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn paper(policy: &str) -> Scenario {
    let mut s = Scenario::paper();
    s.policy.name = policy.into();
    s
}

fn scn(file: &str) -> Scenario {
    safegpt_dsl::load_file(&root().join("scenarios").join(file), &[])
        .unwrap_or_else(|d| panic!("{}", d.render_human()))
        .scenario
}

fn episode(scenario: &Scenario, ctx: &PolicyContext) -> EpisodeOutcome {
    run_episode(scenario, SimOptions { trace: true }, ctx).unwrap()
}

/// A drone's interpolated state at `t` exactly as the page computes it:
/// `[t, x, y, kWh, distance, state, target]`.
fn at(samples: &[view::Sample], t: f64) -> [f64; 5] {
    let i = samples.partition_point(|s| s.t_s <= t).max(1) - 1;
    let a = &samples[i];
    let v = |s: &view::Sample| [s.t_s, s.x_m, s.y_m, s.battery_kwh, s.distance_m];
    match samples.get(i + 1) {
        Some(b) if b.t_s > a.t_s && t > a.t_s => {
            let f = (t - a.t_s) / (b.t_s - a.t_s);
            let (va, vb) = (v(a), v(b));
            std::array::from_fn(|k| va[k] + (vb[k] - va[k]) * f)
        }
        _ => v(a),
    }
}

/// The page data's view of the episode agrees with the report at the end and with the
/// trace's batteries and delivery points all along.
fn check_against_trace(name: &str, scenario: &Scenario, outcome: &EpisodeOutcome) -> EpisodeView {
    let r = &outcome.report;
    let ep = view::episode_view(scenario, &outcome.trace, &r.policy)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(ep.end_s, r.end_s, "{name}");
    assert_eq!(ep.end_reason, r.end_reason, "{name}");
    assert_eq!(ep.drones.len(), r.drones.len(), "{name}");
    let served: Vec<_> = ep
        .customers
        .iter()
        .filter(|c| c.served_s.is_some())
        .collect();
    assert_eq!(served.len() as u32, r.delivered, "{name}");
    let ordered = ep
        .customers
        .iter()
        .filter(|c| c.ordered_s.is_some())
        .count();
    assert_eq!(ordered as u32, r.ordered, "{name}");
    for (i, (d, dr)) in ep.drones.iter().zip(&r.drones).enumerate() {
        let last = d.samples.last().unwrap();
        assert_eq!(last.t_s, r.end_s, "{name} D{i}");
        assert!(
            (last.battery_kwh - dr.end_kwh).abs() < 1e-3,
            "{name} D{i}: battery {} vs report {}",
            last.battery_kwh,
            dr.end_kwh
        );
        assert!(
            (last.distance_m - dr.distance_m).abs() < 0.01,
            "{name} D{i}: distance {} vs report {}",
            last.distance_m,
            dr.distance_m
        );
        let delivered = served
            .iter()
            .filter(|c| c.served_by == Some(i as u32))
            .count();
        assert_eq!(delivered as u32, dr.deliveries, "{name} D{i}");
        assert!(
            d.samples.windows(2).all(|w| w[0].t_s < w[1].t_s),
            "{name} D{i}: time order"
        );
    }
    let customers = safegpt_engine::demand::generate(scenario);
    for rec in &outcome.trace {
        let Some(d) = rec.drone else { continue };
        let s = at(&ep.drones[d.index()].samples, rec.t_us as f64 / 1e6);
        if let Some(b) = rec.battery_j {
            assert!(
                (s[3] - b / JOULES_PER_KWH).abs() < 2e-4,
                "{name}: {rec:?} vs page {s:?}"
            );
        }
        if let TraceKind::Delivered { customer } = rec.kind {
            let p = customers[customer.index()].position;
            assert!(
                (s[1] - p.x).abs() < 0.11 && (s[2] - p.y).abs() < 0.11,
                "{name}: {rec:?} at {s:?}"
            );
        }
    }
    ep
}

fn count(ep: &EpisodeView, kind: MarkerKind) -> u64 {
    ep.markers.iter().filter(|m| m.kind == kind).count() as u64
}

fn stat(r: &EpisodeReport, path: &[&str]) -> u64 {
    path.iter()
        .fold(&r.policy_stats, |v, k| &v[*k])
        .as_u64()
        .unwrap_or(0)
}

#[test]
fn tracks_follow_the_trace_and_end_at_the_report_for_every_policy() {
    let greedy = paper("greedy");
    let ep = check_against_trace(
        "greedy",
        &greedy,
        &episode(&greedy, &PolicyContext::default()),
    );
    assert!(ep.markers.is_empty(), "{:?}", ep.markers);

    let gpt = paper("gpt_only");
    let out = episode(&gpt, &synthetic(0.2));
    let ep = check_against_trace("gpt_only", &gpt, &out);
    let i = &out.report.incidents;
    let malformed = stat(
        &out.report,
        &["backend_stats", "hallucinations", "malformed", "injected"],
    );
    let incidents = (i.duplicate_visits
        + i.no_package_visits
        + i.invalid_actions
        + i.lost_drones
        + i.inactive_drones) as u64;
    assert!(malformed > 0 && incidents > 0);
    assert_eq!(count(&ep, MarkerKind::Hallucination), malformed + incidents);
    assert_eq!(count(&ep, MarkerKind::Override), 0);

    for policy in ["gpt_rules", "safegpt"] {
        let s = paper(policy);
        let out = episode(&s, &synthetic(0.2));
        let ep = check_against_trace(policy, &s, &out);
        // Behind the learned layer too, `overrides` counts each layer's separately.
        let overrides = match policy {
            "safegpt" => ["rule", "actor", "critic"]
                .iter()
                .map(|l| stat(&out.report, &["overrides", l]))
                .sum(),
            _ => stat(&out.report, &["shield", "overrides"]),
        };
        assert!(overrides > 0, "{policy}");
        assert_eq!(count(&ep, MarkerKind::Override), overrides, "{policy}");
        let m = ep
            .markers
            .iter()
            .find(|m| m.kind == MarkerKind::Override)
            .unwrap();
        assert!(
            m.proposal.is_some() && m.executed.is_some() && m.layer.is_some(),
            "{m:?}"
        );
    }
}

#[test]
fn tracks_go_around_no_fly_zones_and_stop_at_the_horizon() {
    let s = scn("downtown_nofly.scn");
    let ep = check_against_trace(
        "downtown_nofly",
        &s,
        &episode(&s, &PolicyContext::default()),
    );
    assert_eq!(ep.world.no_fly.len(), 2);
    // Some leg bends around a zone: a sample that is neither at a customer nor at home.
    let stops: Vec<[f64; 2]> = ep
        .customers
        .iter()
        .map(|c| [c.x_m, c.y_m])
        .chain([ep.world.warehouse_m])
        .collect();
    let corners = ep
        .drones
        .iter()
        .flat_map(|d| &d.samples)
        .filter(|s| {
            stops
                .iter()
                .all(|p| (p[0] - s.x_m).abs() + (p[1] - s.y_m).abs() > 0.5)
        })
        .count();
    assert!(corners > 0);

    let mut short = paper("greedy");
    short.horizon = Horizon::steps(17, 10.0);
    let out = episode(&short, &PolicyContext::default());
    assert_eq!(out.report.end_reason, "horizon");
    check_against_trace("short horizon", &short, &out);
}

/// Sends every drone to the farthest waiting customer whatever its battery holds.
struct Reckless;

impl Policy for Reckless {
    fn name(&self) -> &str {
        "reckless"
    }
    fn assign_sector(&mut self, _: &Observation<'_>, _: DroneId) -> SectorDecision {
        SectorDecision::Sector(SectorId(0))
    }
    fn next_stop(&mut self, obs: &Observation<'_>, d: DroneId) -> StopDecision {
        let me = obs.drone(d).unwrap();
        let far = obs
            .waiting()
            .filter(|c| c.claimed_by.is_none())
            .max_by(|a, b| {
                distance(&me.position, &a.position).total_cmp(&distance(&me.position, &b.position))
            });
        match far {
            Some(c) if me.packages > 0 => StopDecision::MoveToCustomer(c.id),
            _ => StopDecision::ReturnToBase,
        }
    }
}

#[test]
fn lost_drones_stop_where_their_battery_ran_out() {
    let mut s = paper("reckless");
    let model = AircraftModel::new(s.aircraft[0].clone());
    s.aircraft[0].battery.capacity_j = model.takeoff_energy_j() + model.leg_energy_j(450.0);
    s.aircraft[0].battery.reserve_fraction = 0.0;
    let out = Simulation::new(&s, SimOptions { trace: true })
        .unwrap()
        .run_to_end(&mut Reckless);
    assert!(out.report.incidents.lost_drones > 0);
    let ep = check_against_trace("reckless", &s, &out);
    let lost = ep
        .markers
        .iter()
        .filter(|m| m.what.contains("lost"))
        .count();
    assert_eq!(lost as u32, out.report.incidents.lost_drones);
    // No claim outlives its drone.
    for c in &ep.customers {
        for &(from, to, _) in &c.claims {
            assert!(from <= to && to <= ep.end_s);
        }
    }
}

#[test]
fn a_trace_from_another_seed_or_scenario_is_refused() {
    let s = paper("greedy");
    let out = episode(&s, &PolicyContext::default());
    let mut other = s.clone();
    other.seed = 2;
    let err = view::episode_view(&other, &out.trace, "greedy").unwrap_err();
    assert!(matches!(err, ViewError::Mismatch { .. }), "{err}");
    let mut small = s.clone();
    small.fleet[0].count = 3;
    let err = view::episode_view(&small, &out.trace, "greedy").unwrap_err();
    assert!(
        matches!(err, ViewError::UnknownDrone { drone: 3, .. }),
        "{err}"
    );
    // Same legs, another aircraft: the batteries give it away.
    let mut faster = s.clone();
    faster.aircraft[0].cruise_speed_m_s *= 1.1;
    let err = view::episode_view(&faster, &out.trace, "greedy").unwrap_err();
    assert!(matches!(err, ViewError::BatteryMismatch { .. }), "{err}");
    let cut: Vec<TraceRecord> = out.trace[..out.trace.len() - 1].to_vec();
    assert!(matches!(
        view::episode_view(&s, &cut, "greedy"),
        Err(ViewError::Unfinished)
    ));
    let text = safegpt_engine::trace::to_json_lines(&out.trace);
    assert_eq!(view::parse_trace(&text).unwrap(), out.trace);
    let err = view::parse_trace("{\"t_us\":0,\"event\":\"nope\"}\n").unwrap_err();
    assert!(matches!(err, ViewError::Parse { line: 1, .. }), "{err}");
}

/// The JSON embedded in a page.
pub(crate) fn page_data(html: &str) -> serde_json::Value {
    let open = r#"<script type="application/json" id="episode-data">"#;
    let start = html.find(open).expect("data script") + open.len();
    let len = html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..start + len]).unwrap()
}

/// Fails on anything in `html` that would load from elsewhere.
fn assert_self_contained(html: &str) {
    let svg_ns = "http://www.w3.org/2000/svg";
    let urls = Regex::new(r"(?i)\b(https?:)?//[a-z0-9.-]+\.[a-z]{2,}").unwrap();
    for m in urls.find_iter(html) {
        assert!(
            html[m.start()..].starts_with(svg_ns),
            "external reference: {}",
            &html[m.start()..(m.start() + 60).min(html.len())]
        );
    }
    let loaders = Regex::new(
        r#"(?i)<link\b|<img\b|<iframe\b|\bsrc\s*=|@import|url\(\s*['"]?[^#'")]|\bfetch\(|XMLHttpRequest|WebSocket|EventSource|\bimport\("#,
    )
    .unwrap();
    if let Some(m) = loaders.find(html) {
        panic!(
            "the page loads something: {}",
            &html[m.start()..(m.start() + 60).min(html.len())]
        );
    }
}

#[test]
fn pages_are_self_contained_deterministic_and_small() {
    // 10 drones over all 300 steps: more customers than the fleet can serve in time.
    let mut s = paper("gpt_only");
    s.customers.generated[0].count = Some(600);
    let out = episode(&s, &synthetic(0.05));
    assert_eq!(out.report.end_reason, "horizon");
    assert_eq!(out.report.drones.len(), 10);
    let ep = view::episode_view(&s, &out.trace, "gpt_only").unwrap();
    let html = view::render_html(std::slice::from_ref(&ep)).unwrap();
    assert!(html.len() < 2_000_000, "{} bytes", html.len());
    assert_self_contained(&html);
    let again =
        view::render_html(&[view::episode_view(&s, &out.trace, "gpt_only").unwrap()]).unwrap();
    assert_eq!(html, again);
    let data = page_data(&html);
    assert_eq!(data["episodes"][0]["drones"].as_array().unwrap().len(), 10);
    assert_eq!(data["states"].as_array().unwrap().len(), 12);
    assert!(matches!(view::render_html(&[]), Err(ViewError::NoEpisodes)));
    // Text from the model cannot end the data script early.
    let mut evil = ep.clone();
    evil.markers[0].raw = Some("</script><script>alert(1)</script>".into());
    let html = view::render_html(&[evil]).unwrap();
    assert_eq!(html.matches("</script>").count(), 2);
    assert_eq!(
        page_data(&html)["episodes"][0]["markers"][0]["raw"],
        "</script><script>alert(1)</script>"
    );
}

fn safegpt(args: &[&str]) -> String {
    common::ok(&common::safegpt(args))
}

/// Runs `policy` on the paper scenario with the viewer on; returns the output folder.
fn run_with_view(dir: &Path, policy: &str) -> PathBuf {
    let out = dir.join(policy);
    safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--set",
        &format!("policy={policy}"),
        "--set",
        "policy.hallucination.duplicate_visit=0.2",
        "--set",
        "policy.hallucination.malformed=0.05",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--view",
    ]);
    out
}

pub(crate) fn report(dir: &Path) -> EpisodeReport {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// Two runs with `--view`, and `safegpt view` of both side by side.
pub(crate) fn two_runs(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let a = run_with_view(dir, "gpt_only");
    let b = run_with_view(dir, "safegpt");
    let page = dir.join("both.html");
    let said = safegpt(&[
        "view",
        a.to_str().unwrap(),
        b.join("trace.jsonl").to_str().unwrap(),
        "--scenario",
        "scenarios/paper.scn",
        "--out",
        page.to_str().unwrap(),
    ]);
    assert!(said.contains("both.html"), "{said}");
    (a, b, page)
}

#[test]
fn view_command_puts_two_traces_on_one_page_and_run_view_writes_one() {
    let dir = out_dir("cli");
    let (a, b, page) = two_runs(&dir);
    for d in [&a, &b] {
        let html = std::fs::read_to_string(d.join("view.html")).unwrap();
        assert_self_contained(&html);
        let data = page_data(&html);
        let r = report(d);
        assert_eq!(data["episodes"].as_array().unwrap().len(), 1);
        assert_eq!(data["episodes"][0]["policy"], r.policy.as_str());
        assert_eq!(data["episodes"][0]["seed"], 3);
        // The engine's ledger, as the report has it, not recounted by the viewer.
        let shown: Vec<(String, u64)> = data["episodes"][0]["safety"]
            .as_array()
            .expect("the ledger is on the page")
            .iter()
            .map(|p| (p[0].as_str().unwrap().to_string(), p[1].as_u64().unwrap()))
            .collect();
        let want: Vec<(String, u64)> = safegpt_engine::report::SafetyLedger::NAMES
            .iter()
            .zip(r.safety.counts())
            .map(|(n, c)| (n.to_string(), u64::from(c)))
            .collect();
        assert_eq!(shown, want);
    }
    // gpt_only's duplicate visits are on its page.
    assert!(report(&a).safety.duplicate_visits > 0);
    let html = std::fs::read_to_string(&page).unwrap();
    assert_self_contained(&html);
    let data = page_data(&html);
    assert_eq!(
        data["episodes"][0]["safety"][3][1],
        report(&a).safety.duplicate_visits,
        "`safegpt view` reads the ledger from report.json"
    );
    let titles: Vec<&str> = data["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["title"].as_str().unwrap())
        .collect();
    assert_eq!(
        titles,
        ["paper · gpt_only · seed 3", "paper · safegpt · seed 3"]
    );
    // The same traces give the same bytes.
    let again = dir.join("again.html");
    safegpt(&[
        "view",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert_eq!(
        std::fs::read(&page).unwrap(),
        std::fs::read(&again).unwrap()
    );
    // A trace shown against the wrong scenario is refused with a reason.
    let out = Command::new(env!("CARGO_BIN_EXE_safegpt"))
        .args([
            "view",
            a.to_str().unwrap(),
            "--scenario",
            "scenarios/downtown_nofly.scn",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("downtown_nofly"));
}

/// `view` given a scenario where a trace belongs says so and shows the two commands that
/// make a trace; a trace of another scenario names the `--scenario` that was given.
#[test]
fn view_explains_a_scenario_given_as_trace_and_a_wrong_scenario() {
    let out = common::safegpt(&["view", "scenarios/paper.scn"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is a scenario, not a trace"), "{err}");
    assert!(err.contains("--view"), "{err}");
    assert!(
        !err.contains("JSON") && !err.contains("expected value"),
        "{err}"
    );

    let dir = out_dir("wrong_scenario");
    let run = run_with_view(&dir, "gpt_only");
    let out = common::safegpt(&[
        "view",
        run.to_str().unwrap(),
        "--scenario",
        "scenarios/tight_battery.scn",
    ]);
    assert!(!out.status.success());
    let err: String = String::from_utf8_lossy(&out.stderr)
        .chars()
        .filter(|c| !c.is_whitespace() && *c != '│')
        .collect();
    assert!(
        err.contains("--scenarioscenarios/tight_battery.scnis`tight_battery`"),
        "{err}"
    );
    assert!(err.contains("passthefileofscenario`paper`instead"), "{err}");
    assert!(!err.contains("passitwith--scenario"), "{err}");
}

/// The README's `view out/gpt out/safe` is preceded by the two runs that make those folders
/// (before, only docs/viewer.md showed them), and those runs name the same seed so the two
/// episodes see the same customers.
#[test]
fn the_readme_makes_the_folders_it_views() {
    let readme = std::fs::read_to_string(common::root().join("README.md")).unwrap();
    let lines: Vec<&str> = readme.lines().collect();
    let view = lines
        .iter()
        .position(|l| l.starts_with("safegpt view out/gpt out/safe"))
        .expect("the README shows `safegpt view out/gpt out/safe`");
    for folder in ["out/gpt", "out/safe"] {
        let run = lines[..view]
            .iter()
            .find(|l| l.starts_with("safegpt run ") && l.contains(&format!("--out {folder} ")))
            .unwrap_or_else(|| panic!("no `safegpt run ... --out {folder}` before the view"));
        assert!(run.contains("--seed 3"), "{run}");
    }
}
