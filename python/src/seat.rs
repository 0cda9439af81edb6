//! The seat a Python agent takes: an episode runs as a stackful coroutine (corosensei) that
//! suspends at every real decision of the learned layer, handing out the candidates, and
//! resumes with the pick.
//!
//! The engine calls its policy from inside the event loop, so instead of turning the loop
//! inside out the episode keeps its own stack: the environment's `step` resumes it with one
//! pick and gets back the next decision (or the episode's end). Nothing else runs in
//! between, so the episode is exactly the one `safegpt run` flies given the same picks, on
//! any machine and at any thread count; a switch costs tens of nanoseconds.

pub(crate) use corosensei::stack::DefaultStack;
use corosensei::{Coroutine, CoroutineResult, Yielder};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::DecisionKind;
use safegpt_engine::report::SafetyLedger;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::PolicyContext;
use safegpt_shield::learned::agent::Choice;
use safegpt_shield::learned::features::{
    Action, COST_CHANNELS, COST_FEATURES, Candidate, FEATURES, Screen,
};
use safegpt_shield::learned::seat::{Seat, SeatDecision, outside_choice};
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// One decision handed to the agent.
pub(crate) struct Pending {
    pub drone: u32,
    pub kind: DecisionKind,
    pub now_s: f64,
    /// One feature row per candidate.
    pub features: Vec<[f64; FEATURES]>,
    pub actions: Vec<Action>,
    /// Index of the GPT's proposal among the candidates, if it survived the hard layer.
    pub proposal: Option<usize>,
    pub hard_override: bool,
    pub safety: SafetyLedger,
    /// Reward and costs of everything executed since the previous pick (that pick included).
    pub reward: f64,
    pub costs: [f64; COST_CHANNELS],
    /// The same, by the drone whose decision it was, in drone order.
    pub by_drone: Vec<DroneShare>,
}

impl Pending {
    /// What runs in place of a masked pick under `masked_action="replace"`: the GPT's
    /// proposal when it survived the hard layer (what `gpt_rules`, the shield without a
    /// learned layer, would fly), else candidate 0 (at a stop the nearest admissible
    /// customer, at the warehouse the first sector with waiting orders).
    pub(crate) fn replacement(&self) -> usize {
        self.proposal.unwrap_or(0)
    }

    /// Candidate `index` picked by the agent itself (not the built-in agent), with its
    /// immediate cost read from the feature row, as the layer records an actor's choice.
    pub(crate) fn own_choice(&self, index: usize) -> Choice {
        let mut c = outside_choice(index, &[]);
        c.actor_immediate = self
            .features
            .get(index)
            .map_or(0.0, |row| row[COST_FEATURES].iter().sum());
        c
    }
}

/// One drone's reward and summed cost over a span of the episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct DroneShare {
    pub drone: u32,
    pub reward: f64,
    pub cost: f64,
}

/// Reward and costs metered since the last pick.
#[derive(Clone, Debug, Default)]
pub(crate) struct Metered {
    pub reward: f64,
    pub costs: [f64; COST_CHANNELS],
    pub by_drone: Vec<DroneShare>,
}

impl Metered {
    fn add(&mut self, drone: u32, chosen: &Candidate) {
        self.reward += chosen.reward;
        for (t, c) in self.costs.iter_mut().zip(&chosen.costs) {
            *t += c;
        }
        let at = match self.by_drone.binary_search_by_key(&drone, |s| s.drone) {
            Ok(i) => i,
            Err(i) => {
                self.by_drone.insert(
                    i,
                    DroneShare {
                        drone,
                        ..DroneShare::default()
                    },
                );
                i
            }
        };
        self.by_drone[at].reward += chosen.reward;
        self.by_drone[at].cost += chosen.costs.iter().sum::<f64>();
    }
}

/// The episode's end: its report (JSON text) or why it failed, with the reward and costs
/// executed since the last pick.
pub(crate) struct Ended {
    pub report: Result<String, String>,
    pub reward: f64,
    pub costs: [f64; COST_CHANNELS],
    pub by_drone: Vec<DroneShare>,
}

/// What an episode hands out when it suspends or ends.
pub(crate) enum Message {
    Decision(Box<Pending>),
    Ended(Box<Ended>),
}

/// The Python agent's seat, inside the episode's coroutine: a real decision suspends the
/// episode and hands the candidates out; the pick resumes it.
struct YieldSeat {
    /// The coroutine's yielder. It lives as long as the coroutine's function, which builds,
    /// runs and drops the policy holding this seat, so it outlives every use here.
    yielder: *const Yielder<Resume, Box<Pending>>,
    metered: Metered,
    /// The box of the last decision, handed back with the pick.
    spare: Option<Box<Pending>>,
    /// The environment went away: finish the episode with the first candidate, quietly.
    gone: Arc<AtomicBool>,
    /// What was metered after the last pick, for the episode's end.
    tail: Arc<Mutex<Metered>>,
}

// SAFETY: `Seat` asks for `Send`; the only field that is not is the yielder pointer, which is
// read only inside `choose`, that is on the coroutine's own stack, whatever thread is running
// it. A single-env episode is owned by an `unsendable` Python object; a vector episode stays on
// its worker (`vector.rs`). Were a suspended coroutine moved, everything on its stack would be
// `Send` (`build_with_seat` returns a `dyn Policy + Send`).
unsafe impl Send for YieldSeat {}

impl Seat for YieldSeat {
    fn choose(&mut self, d: &SeatDecision<'_>) -> Choice {
        if self.gone.load(Ordering::Relaxed) {
            return outside_choice(0, d.candidates);
        }
        // The last decision's box comes back with each pick: refill it instead of allocating.
        let mut p = self.spare.take().unwrap_or_else(|| {
            Box::new(Pending {
                drone: 0,
                kind: d.kind,
                now_s: 0.0,
                features: Vec::new(),
                actions: Vec::new(),
                proposal: None,
                hard_override: false,
                safety: SafetyLedger::default(),
                reward: 0.0,
                costs: [0.0; COST_CHANNELS],
                by_drone: Vec::new(),
            })
        });
        p.drone = d.drone.0;
        p.kind = d.kind;
        p.now_s = d.now_s;
        p.features.clear();
        p.features.extend(d.candidates.iter().map(|c| c.features));
        p.actions.clear();
        p.actions.extend(d.candidates.iter().map(|c| c.action));
        p.proposal = d.candidates.iter().position(|c| c.is_proposal);
        p.hard_override = d.hard_override;
        p.safety = d.safety.clone();
        p.reward = std::mem::take(&mut self.metered.reward);
        p.costs = std::mem::take(&mut self.metered.costs);
        p.by_drone.clear();
        std::mem::swap(&mut p.by_drone, &mut self.metered.by_drone);
        // SAFETY: see the field's comment; the yielder is alive while the policy runs.
        let yielder = unsafe { &*self.yielder };
        let (choice, spare) = yielder.suspend(p);
        self.spare = spare;
        choice
    }

    fn executed(&mut self, drone: DroneId, chosen: &Candidate) {
        self.metered.add(drone.0, chosen);
    }

    fn end(&mut self) {
        let metered = std::mem::take(&mut self.metered);
        if let Ok(mut g) = self.tail.lock() {
            *g = metered;
        }
    }
}

/// What resumes an episode: the pick, and the last decision's box for reuse.
type Resume = (Choice, Option<Box<Pending>>);

type EpisodeCoroutine = Coroutine<Resume, Box<Pending>, Box<Ended>, DefaultStack>;

/// Stack of an episode's coroutine, bytes (mapped lazily; the episode needs far less).
const STACK_BYTES: usize = 16 << 20;

/// A running episode: a coroutine that suspends at every real decision. Owned by one thread.
pub(crate) struct Episode {
    coroutine: Option<EpisodeCoroutine>,
    gone: Arc<AtomicBool>,
}

impl Episode {
    /// Prepares `scenario` under its policy (which must have a learned layer) with the seat
    /// handed out. Nothing runs until [`Episode::first`].
    /// `stack` is a finished episode's (see [`Episode::into_stack`]), reused so a new
    /// episode does not map and fault in fresh memory.
    pub(crate) fn start(
        scenario: Scenario,
        ctx: PolicyContext,
        screen: Screen,
        stack: Option<DefaultStack>,
    ) -> Result<Episode, String> {
        let gone = Arc::new(AtomicBool::new(false));
        let seat_gone = gone.clone();
        let stack = match stack {
            Some(s) => s,
            None => DefaultStack::new(STACK_BYTES).map_err(|e| format!("no stack: {e}"))?,
        };
        let coroutine = Coroutine::with_stack(stack, move |yielder, _: Resume| {
            let tail = Arc::new(Mutex::new(Metered::default()));
            let seat = YieldSeat {
                yielder: yielder as *const _,
                metered: Metered::default(),
                spare: None,
                gone: seat_gone,
                tail: tail.clone(),
            };
            let report = run_seated(&scenario, &ctx, seat, screen);
            let m = tail.lock().map(|g| g.clone()).unwrap_or_default();
            Box::new(Ended {
                report,
                reward: m.reward,
                costs: m.costs,
                by_drone: m.by_drone,
            })
        });
        Ok(Episode {
            coroutine: Some(coroutine),
            gone,
        })
    }

    /// Runs to the first decision, or to the end of an episode without any.
    pub(crate) fn first(&mut self) -> Message {
        self.resume((outside_choice(0, &[]), None))
    }

    /// Runs from the pending decision with `choice` to the next one, or to the end; `spent`
    /// is that decision, whose buffers the next one reuses.
    pub(crate) fn pick(&mut self, choice: Choice, spent: Option<Box<Pending>>) -> Message {
        self.resume((choice, spent))
    }

    fn resume(&mut self, choice: Resume) -> Message {
        let Some(c) = self.coroutine.as_mut().filter(|c| !c.done()) else {
            return lost();
        };
        match c.resume(choice) {
            CoroutineResult::Yield(p) => Message::Decision(p),
            CoroutineResult::Return(end) => Message::Ended(end),
        }
    }

    /// The stack of a finished episode, for the next one; `None` while it runs.
    pub(crate) fn into_stack(mut self) -> Option<DefaultStack> {
        let c = self.coroutine.take()?;
        if c.done() {
            Some(c.into_stack())
        } else {
            self.coroutine = Some(c);
            None
        }
    }
}

impl Drop for Episode {
    fn drop(&mut self) {
        // Finish a suspended episode with the first candidate at every decision rather than
        // unwinding its stack, so its destructors run as usual.
        if let Some(mut c) = self.coroutine.take() {
            if c.started() && !c.done() {
                self.gone.store(true, Ordering::Relaxed);
                while !c.done() {
                    let _ = c.resume((outside_choice(0, &[]), None));
                }
            }
        }
    }
}

fn lost() -> Message {
    Message::Ended(Box::new(Ended {
        report: Err("the episode is over: call reset() to start another".into()),
        reward: 0.0,
        costs: [0.0; COST_CHANNELS],
        by_drone: Vec::new(),
    }))
}

/// Runs the episode with `seat`, returning the report (JSON) or the error. A panic becomes
/// an error.
fn run_seated(
    scenario: &Scenario,
    ctx: &PolicyContext,
    seat: YieldSeat,
    screen: Screen,
) -> Result<String, String> {
    let result = std::panic::catch_unwind(AssertUnwindSafe(|| {
        let mut policy = safegpt_policies::build_with_seat(scenario, ctx, Box::new(seat), screen)
            .map_err(|e| e.to_string())?;
        let sim = Simulation::new(scenario, SimOptions::default()).map_err(|errors| {
            errors
                .iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; ")
        })?;
        let outcome = sim.run_to_end(policy.as_mut());
        if let Some(message) = policy.failure() {
            return Err(format!(
                "the episode stopped at t = {:.3} s: {message}",
                outcome.report.end_s
            ));
        }
        serde_json::to_string(&outcome.report).map_err(|e| e.to_string())
    }));
    result.unwrap_or_else(|panic| {
        let text = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown panic".into());
        Err(format!("the episode panicked: {text}"))
    })
}

/// Builds `scenario`'s policy with a seat as [`Episode::start`] does, and drops it: whatever
/// would stop the first `reset` (parameters, a checkpoint, a cassette that cannot be opened)
/// is reported at once.
pub(crate) fn check_buildable(
    scenario: &Scenario,
    ctx: &PolicyContext,
    screen: Screen,
) -> Result<(), String> {
    let seat = FirstCandidate { decisions: 0 };
    safegpt_policies::build_with_seat(scenario, ctx, Box::new(seat), screen)
        .map(drop)
        .map_err(|e| e.to_string())
}

/// Picks candidate 0 at every decision, in-process: the pure-Rust loop the Python
/// environments are measured against (`bench_rust_loop`).
struct FirstCandidate {
    decisions: u64,
}

impl Seat for FirstCandidate {
    fn choose(&mut self, d: &SeatDecision<'_>) -> Choice {
        self.decisions += 1;
        outside_choice(0, d.candidates)
    }
}

/// Episodes of `scenario` for `seeds`, every decision picking candidate 0 with no Python
/// and no thread in between: `(decisions, seconds)`.
pub(crate) fn rust_loop(
    scenario: &Scenario,
    ctx: &PolicyContext,
    seeds: &[u64],
) -> Result<(u64, f64), String> {
    let start = std::time::Instant::now();
    let mut total = 0;
    for &seed in seeds {
        let mut s = scenario.clone();
        s.seed = seed;
        let counter = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
        let seat = Counted {
            inner: FirstCandidate { decisions: 0 },
            out: counter.clone(),
        };
        let mut policy =
            safegpt_policies::build_with_seat(&s, ctx, Box::new(seat), Screen::HardLayer)
                .map_err(|e| e.to_string())?;
        let sim = Simulation::new(&s, SimOptions::default()).map_err(|e| format!("{e:?}"))?;
        let _ = sim.run_to_end(policy.as_mut());
        total += counter.load(std::sync::atomic::Ordering::Relaxed);
    }
    Ok((total, start.elapsed().as_secs_f64()))
}

struct Counted {
    inner: FirstCandidate,
    out: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl Seat for Counted {
    fn choose(&mut self, d: &SeatDecision<'_>) -> Choice {
        self.inner.choose(d)
    }

    fn end(&mut self) {
        self.out
            .store(self.inner.decisions, std::sync::atomic::Ordering::Relaxed);
    }
}
