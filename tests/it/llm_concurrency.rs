//! Same-instant decisions: announced by the engine, sent concurrently (bounded) by the GPT
//! planner, applied and recorded in a fixed order, so a replay is identical.

use crate::common;
use crate::common::temp_dir as temp;

use common::fake_llm::{ConcurrentFakeLlm, plausible_answer as answer};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{
    DecisionKind, Observation, PendingDecision, Policy, SectorDecision, StopDecision,
};
use safegpt_engine::scenario::{Horizon, Scenario};
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_lab::run::{RunError, run_episode, snapshot_text};
use safegpt_llm::client::{OpenAiClient, ServerConfig};
use safegpt_llm::{BackendKind, LlmConfig, LlmError, RecordMode};
use safegpt_policies::{Greedy, PolicyContext, PolicyError};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Six drones ready at t = 0 (one group of six Global calls), taking off together (six
/// On-Device calls), then deliveries at their own instants; 80 s.
fn scenario() -> Scenario {
    let mut s = Scenario::paper();
    s.fleet[0].count = 6;
    s.customers.generated[0].count = Some(12);
    s.horizon = Horizon::steps(8, 10.0);
    s.policy.name = "gpt_only".into();
    s
}

fn ctx(
    cassette: Option<&Path>,
    mode: RecordMode,
    base_url: &str,
    concurrency: usize,
) -> PolicyContext {
    let mut llm = LlmConfig {
        backend: BackendKind::Openai,
        cassette: cassette.map(Path::to_path_buf),
        mode,
        ..LlmConfig::default()
    };
    llm.server.base_url = base_url.into();
    llm.server.api_key_env = "SAFEGPT_TEST_NO_SUCH_KEY".into();
    llm.server.max_retries = 0;
    llm.server.timeout_s = 10.0;
    llm.server.concurrency = concurrency;
    PolicyContext {
        llm,
        scenario_dir: PathBuf::new(),
    }
}

/// Replies in reverse order of arrival within each group of four: 220, 160, 100, 40 ms.
fn reverse_delay(arrival: usize) -> Duration {
    Duration::from_millis(40 + 60 * (3 - arrival % 4) as u64)
}

/// Replies in order of arrival: 40, 100, 160, 220 ms.
fn forward_delay(arrival: usize) -> Duration {
    Duration::from_millis(40 + 60 * (arrival % 4) as u64)
}

fn slow_delay(_: usize) -> Duration {
    Duration::from_millis(200)
}

/// The report and trace, without the parts that name the backend's mode (`record` /
/// `replay`) and its own counters.
fn comparable(out: &EpisodeOutcome) -> String {
    let mut out = out.clone();
    if let Some(stats) = out.report.policy_stats.as_object_mut() {
        stats.remove("backend");
        stats.remove("backend_stats");
    }
    snapshot_text(&out)
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn prompt_of(interaction: &serde_json::Value) -> &str {
    interaction["request"]["messages"][0]["content"]
        .as_str()
        .unwrap()
}

fn record(server: &ConcurrentFakeLlm, path: &Path, concurrency: usize) -> EpisodeOutcome {
    run_episode(
        &scenario(),
        SimOptions { trace: true },
        &ctx(
            Some(path),
            RecordMode::Record,
            &server.base_url,
            concurrency,
        ),
    )
    .unwrap()
}

#[test]
fn same_instant_calls_overlap_and_never_exceed_the_bound() {
    let server = ConcurrentFakeLlm::start(answer, slow_delay);
    let mut s = scenario();
    // t = 0 (six Global calls) and the take-off (six On-Device calls) only.
    s.horizon = Horizon::steps(2, 10.0);
    let out = run_episode(
        &s,
        SimOptions::default(),
        &ctx(None, RecordMode::Live, &server.base_url, 4),
    )
    .unwrap();
    let f = server.flights();
    assert!(f.arrivals.len() >= 12, "{} calls", f.arrivals.len());
    assert!(
        f.max_in_flight > 1,
        "same-instant calls did not overlap (max in flight {})",
        f.max_in_flight
    );
    assert!(
        f.max_in_flight <= 4,
        "{} calls in flight with concurrency 4",
        f.max_in_flight
    );
    assert_eq!(out.report.policy_stats["tiers"]["global"]["calls"], 6);
}

#[test]
fn a_recording_at_concurrency_4_replays_offline_identically_in_call_order() {
    let dir = temp("replay");
    let path = dir.join("c.jsonl");
    let server = ConcurrentFakeLlm::start(answer, reverse_delay);
    let rec = record(&server, &path, 4);
    let f = server.flights();
    assert!(f.max_in_flight > 1 && f.max_in_flight <= 4, "{f:?}");
    let mut sorted = f.replies.clone();
    sorted.sort();
    assert_ne!(f.replies, sorted, "the server did not reorder its replies");
    assert!(rec.report.delivered > 0, "the fake model should deliver");
    drop(server);

    let cassette = lines(&path);
    assert_eq!(cassette[0]["concurrency"], 4, "{}", cassette[0]);
    let interactions = &cassette[1..];
    // Numbered 0, 1, 2, ... in file order, and each reply belongs to its own request.
    for (i, it) in interactions.iter().enumerate() {
        assert_eq!(it["n"], i as u64);
        assert_eq!(
            it["response"]["content"].as_str().unwrap(),
            answer(prompt_of(it)),
            "call {i} holds another request's reply"
        );
    }
    // The first six calls are the t = 0 group, in drone order, all planned from one snapshot:
    // drone 1 still sees drone 0 ready, although drone 0's answer was applied first.
    for (d, it) in interactions[..6].iter().enumerate() {
        let p = prompt_of(it);
        assert!(
            p.contains(&format!("Drone {d} has just been charged")),
            "{p}"
        );
        assert!(p.contains("at t = 0 s"), "{p}");
    }
    assert!(prompt_of(&interactions[1]).contains("- drone 0: ready"));

    // Replay offline (no server; the configuration even says concurrency 1: the cassette's
    // header decides how the decisions were grouped).
    let rep = run_episode(
        &scenario(),
        SimOptions { trace: true },
        &ctx(Some(&path), RecordMode::Replay, "http://127.0.0.1:9/v1", 1),
    )
    .unwrap();
    assert_eq!(comparable(&rec), comparable(&rep));
    assert_eq!(rec.trace, rep.trace);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_cassette_is_the_same_whatever_order_the_replies_come_in() {
    let dir = temp("order");
    let (reversed, forward) = (dir.join("reversed.jsonl"), dir.join("forward.jsonl"));
    let a = {
        let server = ConcurrentFakeLlm::start(answer, reverse_delay);
        record(&server, &reversed, 4)
    };
    let b = {
        let server = ConcurrentFakeLlm::start(answer, forward_delay);
        record(&server, &forward, 3)
    };
    assert_eq!(
        std::fs::read_to_string(&reversed)
            .unwrap()
            .replace("\"concurrency\":4", ""),
        std::fs::read_to_string(&forward)
            .unwrap()
            .replace("\"concurrency\":3", ""),
        "the cassettes differ"
    );
    assert_eq!(comparable(&a), comparable(&b));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn concurrency_1_plans_and_sends_one_decision_after_another() {
    let dir = temp("sequential");
    let path = dir.join("c.jsonl");
    let server = ConcurrentFakeLlm::start(answer, reverse_delay);
    let rec = record(&server, &path, 1);
    assert_eq!(server.flights().max_in_flight, 1);
    drop(server);
    let cassette = lines(&path);
    assert!(cassette[0].get("concurrency").is_none(), "{}", cassette[0]);
    // Drone 1 is asked after drone 0's answer was applied, and sees it taking off.
    let second = prompt_of(&cassette[2]);
    assert!(second.contains("Drone 1 has just been charged"), "{second}");
    assert!(second.contains("- drone 0: taking_off in "), "{second}");
    let rep = run_episode(
        &scenario(),
        SimOptions { trace: true },
        &ctx(Some(&path), RecordMode::Replay, "http://127.0.0.1:9/v1", 1),
    )
    .unwrap();
    assert_eq!(comparable(&rec), comparable(&rep));

    // Adding to this cassette with concurrent planning would mix two groupings: refused.
    let err = run_episode(
        &scenario(),
        SimOptions::default(),
        &ctx(Some(&path), RecordMode::Auto, "http://127.0.0.1:9/v1", 4),
    )
    .expect_err("a grouping mismatch");
    assert!(
        matches!(
            &err,
            RunError::Policy(PolicyError::Llm(LlmError::InvalidSetting { .. }))
        ),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("recorded with concurrency 1"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn concurrency_outside_1_to_64_is_refused() {
    for bad in [0, 65] {
        let config = ServerConfig {
            concurrency: bad,
            ..ServerConfig::default()
        };
        let err = OpenAiClient::new(config).err().expect("refused");
        assert!(
            matches!(&err, LlmError::InvalidSetting { key, .. } if key == "llm.server.concurrency"),
            "{err:?}"
        );
    }
}

/// Greedy, logging what the engine announces and asks.
#[derive(Default)]
struct Logged {
    inner: Greedy,
    log: Vec<(u64, Option<Vec<PendingDecision>>, Option<PendingDecision>)>,
}

impl Policy for Logged {
    fn name(&self) -> &str {
        "logged"
    }
    fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]) {
        self.log.push((obs.now().0, Some(pending.to_vec()), None));
    }
    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let kind = DecisionKind::Sector;
        self.log
            .push((obs.now().0, None, Some(PendingDecision { drone, kind })));
        self.inner.assign_sector(obs, drone)
    }
    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let kind = DecisionKind::Stop;
        self.log
            .push((obs.now().0, None, Some(PendingDecision { drone, kind })));
        self.inner.next_stop(obs, drone)
    }
}

#[test]
fn the_engine_announces_each_same_instant_group_once_and_asks_in_that_order() {
    let s = Scenario::paper();
    let mut logged = Logged::default();
    let out = Simulation::new(&s, SimOptions { trace: true })
        .unwrap()
        .run_to_end(&mut logged);
    // Announcing changes nothing: the same episode as plain greedy.
    let plain = Simulation::new(&s, SimOptions { trace: true })
        .unwrap()
        .run_to_end(&mut Greedy);
    assert_eq!(out.trace, plain.trace);

    let announcements: Vec<(usize, u64, &Vec<PendingDecision>)> = logged
        .log
        .iter()
        .enumerate()
        .filter_map(|(i, (t, p, _))| p.as_ref().map(|p| (i, *t, p)))
        .collect();
    // At t = 0 all ten drones are ready, in id order; they take off together.
    let first = announcements[0].2;
    assert_eq!(announcements[0].1, 0);
    assert_eq!(
        first,
        &(0..10)
            .map(|d| PendingDecision {
                drone: DroneId(d),
                kind: DecisionKind::Sector,
            })
            .collect::<Vec<_>>()
    );
    assert!(
        announcements
            .iter()
            .any(|(_, _, p)| p.iter().all(|d| d.kind == DecisionKind::Stop)),
        "the simultaneous take-off is announced"
    );
    for (i, t, pending) in &announcements {
        assert!(pending.len() >= 2, "a lone decision was announced");
        // Every announced decision is asked next at the same instant, in order (other
        // decisions of the instant may come in between), and nothing is announced twice.
        let asked: Vec<PendingDecision> = logged.log[i + 1..]
            .iter()
            .take_while(|(at, p, _)| at == t && p.is_none())
            .filter_map(|(_, _, a)| *a)
            .collect();
        let mut rest = asked.iter();
        for p in pending.iter() {
            assert!(
                rest.any(|a| a == p),
                "{p:?} announced at {t} µs but not asked in order"
            );
        }
    }
}
