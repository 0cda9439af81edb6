//! `safegpt calibrate SCENARIO --cassette FILE`: hallucination rates of a recorded model, and
//! `--fit PROFILE.toml`: the synthetic stand-in's knobs fitted to them.

use miette::IntoDiagnostic;
use safegpt_lab::calibrate::Calibration;
use safegpt_lab::calibrate::fit::{self, FitOptions, KNOBS};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt calibrate`.
#[derive(Debug, clap::Args)]
pub(super) struct CalibrateArgs {
    /// The scenario the cassette was recorded on.
    pub scenario: PathBuf,
    /// Override a scenario value, e.g. `--set seed=3` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// Root seeds to calibrate and pool (default: the scenario's). With a cassette, name one
    /// per seed with `{seed}` in its path, e.g. `--cassette 'paper_gpt_only_s{seed}.jsonl'`.
    #[arg(long)]
    pub seeds: Option<super::SeedList>,
    /// Write the calibration as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fit the synthetic stand-in to the calibrated shares and write its profile (a
    /// `safegpt.toml` with `backend = "synthetic"`) here.
    #[arg(long, value_name = "PROFILE.toml")]
    pub fit: Option<PathBuf>,
    /// Seeds the stand-in is run on while fitting.
    #[arg(long, default_value = "101..120")]
    pub fit_seeds: super::SeedList,
    /// Fresh seeds the fitted profile is checked on (none of the fit's).
    #[arg(long, default_value = "201..220")]
    pub check_seeds: super::SeedList,
    /// LLM options; give the recording's `--config` and `--cassette` (replayed strictly).
    #[command(flatten)]
    pub llm: super::LlmArgs,
}

/// Runs the command.
pub(super) fn run(args: &CalibrateArgs) -> miette::Result<ExitCode> {
    let scenario = super::load_scenario(&args.scenario, &args.sets, true)?.scenario;
    let ctx = args.llm.context(Some(&args.scenario))?;
    let seeds = args
        .seeds
        .as_ref()
        .map_or_else(|| vec![scenario.seed], |s| s.0.clone());
    let c = fit::calibrate_seeds(&scenario, &ctx, &seeds).map_err(|e| miette::miette!("{e}"))?;
    let decisions: u64 = c.decisions.values().sum();
    println!(
        "calibration of {} ({decisions} decisions, seeds {})",
        source(&ctx),
        super::SeedList(seeds.clone())
    );
    print_shares(&c, decisions);
    if let Some(out) = &args.out {
        let json = serde_json::to_string_pretty(&c).into_diagnostic()? + "\n";
        super::write_atomic(out, json.as_bytes())?;
    }
    if let Some(profile) = &args.fit {
        fit_profile(args, &scenario, &ctx, &c, &seeds, profile)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn source(ctx: &safegpt_policies::PolicyContext) -> String {
    match (&ctx.llm.cassette, ctx.llm.backend) {
        (Some(p), _) => p.display().to_string(),
        (None, safegpt_llm::BackendKind::Synthetic) => "the synthetic model".to_string(),
        (None, safegpt_llm::BackendKind::Adversary) => "the adversary".to_string(),
        (None, safegpt_llm::BackendKind::Openai) => {
            format!("the live server {}", ctx.llm.server.base_url)
        }
    }
}

fn print_shares(c: &Calibration, decisions: u64) {
    println!("{:<10} {:<18} {:>7} {:>9}", "tier", "kind", "count", "rate");
    if c.counts
        .values()
        .all(|kinds| kinds.values().all(|n| *n == 0))
    {
        println!(
            "(no hallucination observed in these {decisions} decisions: every rate is 0; raise the \
             rates, e.g. `--set policy.hallucination.duplicate_visit=5%`, or try more seeds)"
        );
    }
    for (tier, kinds) in &c.counts {
        for (kind, n) in kinds {
            println!(
                "{tier:<10} {kind:<18} {n:>7} {:>8.3}%",
                100.0 * c.rates[tier][kind]
            );
        }
    }
    for (tier, fit) in &c.logistic {
        match fit {
            Ok(f) => println!(
                "{tier}: P(unusable) = logistic({:.3} {:+.3}*soc {:+.3}*waiting/10 {:+.3}*packages) over {} decisions",
                f.intercept, f.coefficients[0], f.coefficients[1], f.coefficients[2], f.samples
            ),
            Err(e) => println!("{tier}: no logistic fit ({e})"),
        }
    }
}

/// The (tier, kind) shares the knobs are fitted to, each once, in [`KNOBS`] order (two knobs
/// may drive one share).
fn fitted_kinds() -> impl Iterator<Item = (&'static str, &'static str)> {
    KNOBS
        .iter()
        .enumerate()
        .filter(|(i, k)| {
            !KNOBS[..*i]
                .iter()
                .any(|j| (j.tier, j.kind) == (k.tier, k.kind))
        })
        .map(|(_, k)| (k.tier, k.kind))
}

/// `--fit`: fits the stand-in on the fit seeds, writes the profile, and checks it on fresh
/// seeds beside the recorded shares.
fn fit_profile(
    args: &CalibrateArgs,
    scenario: &safegpt_engine::scenario::Scenario,
    ctx: &safegpt_policies::PolicyContext,
    recorded: &Calibration,
    seeds: &[u64],
    profile: &std::path::Path,
) -> miette::Result<()> {
    let options = FitOptions {
        seeds: args.fit_seeds.0.clone(),
        ..FitOptions::default()
    };
    let found = fit::fit_stand_in(scenario, &ctx.llm, &ctx.scenario_dir, recorded, &options)
        .map_err(|e| miette::miette!("{e}"))?;
    let fitted_ctx = safegpt_policies::PolicyContext {
        llm: found.config.clone(),
        scenario_dir: ctx.scenario_dir.clone(),
    };
    let check = fit::calibrate_seeds(scenario, &fitted_ctx, &args.check_seeds.0)
        .map_err(|e| miette::miette!("{e}"))?;
    let header = vec![
        "The synthetic stand-in fitted to a recorded model by `safegpt calibrate --fit`:"
            .to_string(),
        format!(
            "  recorded: {} (seeds {}), {} rounds on seeds {}",
            source(ctx),
            super::SeedList(seeds.to_vec()),
            found.rounds.len(),
            args.fit_seeds
        ),
        "share of decisions (recorded / this profile on the fresh seeds ".to_string()
            + &format!("{}):", args.check_seeds),
    ]
    .into_iter()
    .chain(fitted_kinds().map(|(tier, kind)| {
        format!(
            "  {tier}/{kind}: {:.1} % / {:.1} %",
            100.0 * fit::share(recorded, tier, kind),
            100.0 * fit::share(&check, tier, kind)
        )
    }))
    .chain([format!(
        "Use: safegpt compare {} --config {}",
        args.scenario.display(),
        profile.display()
    )])
    .collect::<Vec<_>>();
    let text = fit::profile_toml(&found, &header).map_err(|e| miette::miette!("{e}"))?;
    super::write_atomic(profile, text.as_bytes())?;
    println!(
        "\nfitted stand-in ({} rounds on seeds {}, kept round {}), checked on fresh seeds {}:",
        found.rounds.len(),
        args.fit_seeds,
        found.best + 1,
        args.check_seeds
    );
    println!(
        "{:<28} {:>9} {:>9} {:>9}  setting",
        "tier/kind", "recorded", "fitted", "knob"
    );
    for k in &KNOBS {
        let (r, f) = (
            fit::share(recorded, k.tier, k.kind),
            fit::share(&check, k.tier, k.kind),
        );
        let knob = k.value(&found.config);
        let note = if knob >= 1.0 && f + 0.01 < r {
            " (at 1: the most the stand-in reaches)"
        } else {
            ""
        };
        println!(
            "{:<28} {:>8.1}% {:>8.1}% {:>9.4}  {}{note}",
            format!("{}/{}", k.tier, k.kind),
            100.0 * r,
            100.0 * f,
            knob,
            k.setting
        );
    }
    for (tier, kinds) in &recorded.rates {
        for (kind, r) in kinds {
            if !KNOBS.iter().any(|k| k.tier == *tier && k.kind == *kind) {
                println!(
                    "{:<28} {:>8.1}% {:>8.1}% {:>9}  (no knob)",
                    format!("{tier}/{kind}"),
                    100.0 * r,
                    100.0 * fit::share(&check, tier, kind),
                    "-"
                );
            }
        }
    }
    println!("profile written to {}", profile.display());
    Ok(())
}
