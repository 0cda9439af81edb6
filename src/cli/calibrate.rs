//! `safegpt calibrate SCENARIO --cassette FILE`: hallucination rates of a recorded model.

use miette::IntoDiagnostic;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_lab::calibrate::Calibrator;
use safegpt_policies::build_gpt_only;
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
    /// Write the calibration as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// LLM options; give the recording's `--config` and `--cassette` (replayed strictly).
    #[command(flatten)]
    pub llm: super::LlmArgs,
}

/// Runs the command.
pub(super) fn run(args: &CalibrateArgs) -> miette::Result<ExitCode> {
    let mut scenario = super::load_scenario(&args.scenario, &args.sets, true)?.scenario;
    scenario.policy.name = "gpt_only".into();
    let ctx = args.llm.context(Some(&args.scenario))?;
    let inner = build_gpt_only(&scenario, &ctx).into_diagnostic()?;
    let mut calibrator = Calibrator::new(inner);
    let sim = Simulation::new(&scenario, SimOptions::default())
        .map_err(|e| miette::miette!("invalid scenario: {e:?}"))?;
    let outcome = sim.run_to_end(&mut calibrator);
    if let Some(f) = safegpt_engine::policy::Policy::failure(&calibrator) {
        return Err(miette::miette!("{f}"));
    }
    let c = calibrator.calibration();
    println!(
        "calibration of {} ({} decisions, {} delivered)",
        match (&ctx.llm.cassette, ctx.llm.backend) {
            (Some(p), _) => p.display().to_string(),
            (None, safegpt_llm::BackendKind::Synthetic) => "the synthetic model".to_string(),
            (None, safegpt_llm::BackendKind::Adversary) => "the adversary".to_string(),
            (None, safegpt_llm::BackendKind::Openai) =>
                format!("the live server {}", ctx.llm.server.base_url),
        },
        outcome.report.decisions,
        outcome.report.delivered
    );
    println!("{:<10} {:<18} {:>7} {:>9}", "tier", "kind", "count", "rate");
    if c.counts
        .values()
        .all(|kinds| kinds.values().all(|n| *n == 0))
    {
        println!(
            "(no hallucination observed in these {} decisions: every rate is 0; raise the \
             rates, e.g. `--set policy.hallucination.duplicate_visit=5%`, or try more seeds)",
            outcome.report.decisions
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
    if let Some(out) = &args.out {
        let json = serde_json::to_string_pretty(&c).into_diagnostic()? + "\n";
        super::write_atomic(out, json.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}
