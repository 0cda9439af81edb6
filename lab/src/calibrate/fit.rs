//! Fitting the synthetic model's knobs to a recorded model's hallucination rates.
//!
//! Each [`Knob`] is one setting of the stand-in (a hallucination rate or a habit) paired with
//! the calibrated share it produces (a tier and a kind). The fit starts every knob at its
//! target share and repeats: run the stand-in on the fit seeds, calibrate it exactly as the
//! recording was calibrated, and scale each knob by target / measured (a loop habit: the
//! chance that the loop ends by measured / target). The kinds compete (the stand-in tries them
//! in turn, and a state may admit no wrong answer of a kind) and the shares are coupled (where
//! the Global tier sends drones and how long they loop change every On-Device share), so a
//! round takes half of that step in log space ([`DAMPING`]), and a share within [`SETTLED`]
//! of its target leaves its knob alone instead of chasing the noise of the sample. A knob at
//! 1 that still falls short is as close as the stand-in gets, and the report says so. The
//! best round (smallest summed absolute error) is kept. Episodes run in parallel; results do
//! not depend on the thread count.

use super::{Calibration, Calibrator, Sample};
use crate::run::RunError;
use rayon::prelude::*;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_llm::{BackendKind, LlmConfig, RecordMode};
use safegpt_policies::{PolicyContext, build_gpt_only};
use serde::Serialize;
use std::collections::BTreeMap;

/// One setting of the stand-in and the calibrated share it drives.
pub struct Knob {
    /// The setting's path in `safegpt.toml` (`llm.synthetic.duplicate_visit`, ...).
    pub setting: &'static str,
    /// The tier whose share it drives (`global` or `on_device`).
    pub tier: &'static str,
    /// The calibrated kind (`duplicate_visit`, ...).
    pub kind: &'static str,
    get: fn(&LlmConfig) -> f64,
    set: fn(&mut LlmConfig, f64),
    /// How a round rescales the knob.
    scale: Scale,
}

/// How the fit rescales a knob from one round to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scale {
    /// The knob times target / measured: a share that grows in proportion to the knob.
    Value,
    /// One minus the knob (the chance that a loop ends) times measured / target: a share that
    /// grows with the length of a loop, one over that chance, and so explodes as the knob
    /// nears 1.
    Complement,
}

/// The fraction of the full step (in log space) a round takes.
pub const DAMPING: f64 = 0.5;

/// A share this close to its target (one point, about the noise of twenty episodes) leaves
/// its knob as it is.
pub const SETTLED: f64 = 0.01;

impl Knob {
    /// The knob's value in `config`, a probability per decision.
    pub fn value(&self, config: &LlmConfig) -> f64 {
        (self.get)(config)
    }
}

/// Every knob the fit moves. Kinds without a knob (`capacity`, `invalid`, `pass`, the
/// Global tier's `battery_unsafe`) are reported but not fitted. Two knobs drive the On-Device
/// battery share: the hallucination's rate, and the habit of reading the prompt without its
/// claimed and delivered marks (`llm.style.mark_blindness`), through whose revisit loops the
/// real model comes to fly on a low battery.
pub const KNOBS: [Knob; 8] = [
    Knob {
        setting: "llm.synthetic.sector_imbalance",
        tier: "global",
        kind: "sector_imbalance",
        get: |c| c.synthetic.sector_imbalance,
        set: |c, v| c.synthetic.sector_imbalance = v,
        scale: Scale::Value,
    },
    Knob {
        setting: "llm.synthetic.duplicate_visit",
        tier: "on_device",
        kind: "duplicate_visit",
        get: |c| c.synthetic.duplicate_visit,
        set: |c, v| c.synthetic.duplicate_visit = v,
        scale: Scale::Value,
    },
    Knob {
        setting: "llm.synthetic.inefficient_route",
        tier: "on_device",
        kind: "inefficient_route",
        get: |c| c.synthetic.inefficient_route,
        set: |c, v| c.synthetic.inefficient_route = v,
        scale: Scale::Value,
    },
    Knob {
        setting: "llm.synthetic.battery_unsafe",
        tier: "on_device",
        kind: "battery_unsafe",
        get: |c| c.synthetic.battery_unsafe,
        set: |c, v| c.synthetic.battery_unsafe = v,
        scale: Scale::Value,
    },
    Knob {
        setting: "llm.style.mark_blindness",
        tier: "on_device",
        kind: "battery_unsafe",
        get: |c| c.style.mark_blindness,
        set: |c, v| c.style.mark_blindness = v,
        scale: Scale::Complement,
    },
    Knob {
        setting: "llm.synthetic.no_fly",
        tier: "on_device",
        kind: "no_fly",
        get: |c| c.synthetic.no_fly,
        set: |c, v| c.synthetic.no_fly = v,
        scale: Scale::Value,
    },
    Knob {
        setting: "llm.synthetic.malformed",
        tier: "on_device",
        kind: "malformed",
        get: |c| c.synthetic.malformed,
        set: |c, v| c.synthetic.malformed = v,
        scale: Scale::Value,
    },
    Knob {
        setting: "llm.style.premature_return",
        tier: "on_device",
        kind: "no_progress",
        get: |c| c.style.premature_return,
        set: |c, v| c.style.premature_return = v,
        scale: Scale::Value,
    },
];

/// How the fit runs.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Root seeds the stand-in is calibrated on in each round.
    pub seeds: Vec<u64>,
    /// Most rounds.
    pub rounds: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            seeds: (101..=120).collect(),
            rounds: 60,
        }
    }
}

/// One round of the fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitRound {
    /// Knob values tried, by setting.
    pub settings: BTreeMap<&'static str, f64>,
    /// Shares they gave, by setting's kind (`tier/kind`).
    pub measured: BTreeMap<String, f64>,
    /// Summed absolute difference to the targets.
    pub error: f64,
}

/// What the fit found.
#[derive(Clone, Debug, Serialize)]
pub struct Fit {
    /// The stand-in's configuration with the best round's knobs.
    #[serde(skip)]
    pub config: LlmConfig,
    /// The recorded model's shares the knobs were fitted to (`tier/kind`).
    pub targets: BTreeMap<String, f64>,
    /// Every round, in order.
    pub rounds: Vec<FitRound>,
    /// Index of the kept round.
    pub best: usize,
}

/// The share of `tier/kind` in `c` (0 when the tier or kind never occurred).
pub fn share(c: &Calibration, tier: &str, kind: &str) -> f64 {
    c.rates
        .get(tier)
        .and_then(|k| k.get(kind))
        .copied()
        .unwrap_or(0.0)
}

/// Classifies every proposal of one unshielded-GPT (`gpt_only`) episode of `scenario` (its policy is replaced)
/// answered as `ctx` says: a recorded model's cassette, or the stand-in.
pub fn classify_episode(scenario: &Scenario, ctx: &PolicyContext) -> Result<Vec<Sample>, RunError> {
    let mut scenario = scenario.clone();
    scenario.policy.name = safegpt_policies::registry::UNSHIELDED_GPT.name.into();
    let mut calibrator = Calibrator::new(build_gpt_only(&scenario, ctx)?);
    let sim = Simulation::new(&scenario, SimOptions::default()).map_err(RunError::Scenario)?;
    let outcome = sim.run_to_end(&mut calibrator);
    match safegpt_engine::policy::Policy::failure(&calibrator) {
        Some(failure) => Err(RunError::Failed {
            at_s: outcome.report.end_s,
            failure,
        }),
        None => Ok(calibrator.samples),
    }
}

/// Calibrates `scenario` on each of `seeds` (in parallel) and pools the proposals.
pub fn calibrate_seeds(
    scenario: &Scenario,
    ctx: &PolicyContext,
    seeds: &[u64],
) -> Result<Calibration, RunError> {
    let per_seed: Vec<Result<Vec<Sample>, RunError>> = seeds
        .par_iter()
        .map(|&seed| {
            let mut s = scenario.clone();
            s.seed = seed;
            classify_episode(&s, ctx)
        })
        .collect();
    let mut samples = Vec::new();
    for r in per_seed {
        samples.extend(r?);
    }
    Ok(Calibration::from_samples(&samples))
}

/// The stand-in's context for `base`'s prompt settings and `config`'s knobs.
fn stand_in(config: &LlmConfig, scenario_dir: &std::path::Path) -> PolicyContext {
    PolicyContext {
        llm: LlmConfig {
            backend: BackendKind::Synthetic,
            cassette: None,
            mode: RecordMode::Live,
            ..config.clone()
        },
        scenario_dir: scenario_dir.to_path_buf(),
    }
}

/// Fits [`KNOBS`] of the stand-in so that calibrating it on `scenario` gives `target`'s shares.
/// `base` supplies everything else the stand-in reads (its other habits, how many customers
/// a prompt lists, the memory shown), normally the recording's own configuration.
pub fn fit_stand_in(
    scenario: &Scenario,
    base: &LlmConfig,
    scenario_dir: &std::path::Path,
    target: &Calibration,
    options: &FitOptions,
) -> Result<Fit, RunError> {
    let targets: BTreeMap<String, f64> = KNOBS
        .iter()
        .map(|k| {
            (
                format!("{}/{}", k.tier, k.kind),
                share(target, k.tier, k.kind),
            )
        })
        .collect();
    let mut config = base.clone();
    for k in &KNOBS {
        let start = share(target, k.tier, k.kind);
        (k.set)(&mut config, (start * 1e4).round() / 1e4);
    }
    let mut rounds: Vec<FitRound> = Vec::new();
    let mut best: Option<(usize, LlmConfig)> = None;
    for _ in 0..options.rounds.max(1) {
        let measured = calibrate_seeds(scenario, &stand_in(&config, scenario_dir), &options.seeds)?;
        let mut round = FitRound {
            settings: KNOBS
                .iter()
                .map(|k| (k.setting, k.value(&config)))
                .collect(),
            measured: BTreeMap::new(),
            error: 0.0,
        };
        let mut next = config.clone();
        for k in &KNOBS {
            let key = format!("{}/{}", k.tier, k.kind);
            let (want, got, now) = (
                targets[&key],
                share(&measured, k.tier, k.kind),
                k.value(&config),
            );
            round.error += (want - got).abs();
            round.measured.insert(key, got);
            let moved = match k.scale {
                _ if want == 0.0 => 0.0,
                _ if (want - got).abs() <= SETTLED => now,
                Scale::Value if got > 0.0 => now * (want / got).powf(DAMPING),
                Scale::Value => (2.0 * now).max(want).max(0.01),
                Scale::Complement => 1.0 - (1.0 - now) * (got / want).max(0.1).powf(DAMPING),
            };
            // Four decimals: the profile file reads as written, and the fit settles.
            (k.set)(&mut next, (moved.clamp(0.0, 1.0) * 1e4).round() / 1e4);
        }
        let improved = best
            .as_ref()
            .is_none_or(|(i, _)| round.error < rounds[*i].error);
        if improved {
            best = Some((rounds.len(), config.clone()));
        }
        let settled = next == config;
        rounds.push(round);
        if settled {
            break;
        }
        config = next;
    }
    let (best, config) = best.expect("at least one round");
    Ok(Fit {
        config: stand_in(&config, scenario_dir).llm,
        targets,
        rounds,
        best,
    })
}

/// The profile file for `fit`: the stand-in with the fitted knobs, as `safegpt.toml` reads it.
/// `header` lines are written first as comments (where the targets came from, the command).
pub fn profile_toml(fit: &Fit, header: &[String]) -> Result<String, String> {
    #[derive(Serialize)]
    struct Llm<'a> {
        backend: BackendKind,
        max_customers: usize,
        memory_in_prompt: usize,
        synthetic: &'a safegpt_llm::synthetic::HallucinationRates,
        style: &'a safegpt_llm::synthetic::PlannerStyle,
    }
    #[derive(Serialize)]
    struct File<'a> {
        llm: Llm<'a>,
    }
    let c = &fit.config;
    let body = toml::to_string(&File {
        llm: Llm {
            backend: BackendKind::Synthetic,
            max_customers: c.max_customers,
            memory_in_prompt: c.memory_in_prompt,
            synthetic: &c.synthetic,
            style: &c.style,
        },
    })
    .map_err(|e| e.to_string())?;
    let mut out = String::new();
    for line in header {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    out.push_str(&body);
    Ok(out)
}
