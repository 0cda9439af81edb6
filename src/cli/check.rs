//! `safegpt check FILE... [--set k=v]... [--message-format human|json]`.
//!
//! Parses, resolves and validates each file (and its imports). With `human`, problems go to
//! stderr as miette reports and a one-line summary per file goes to stdout; with `json`, one
//! JSON object per problem per line goes to stdout. Exit status 0 when every file is valid,
//! 1 otherwise.

use std::path::PathBuf;
use std::process::ExitCode;

/// How diagnostics are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum MessageFormat {
    /// Reports for people, on stderr.
    Human,
    /// JSON lines on stdout.
    Json,
}

/// Arguments of `safegpt check`.
#[derive(Debug, clap::Args)]
pub(super) struct CheckArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Override a parameter or a dotted path, e.g. `--set fleet.size=20` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// How to print problems.
    #[arg(long, value_enum, default_value_t = MessageFormat::Human)]
    pub message_format: MessageFormat,
}

/// Runs the command.
pub(super) fn run(args: &CheckArgs) -> miette::Result<ExitCode> {
    let mut failed = false;
    for file in &args.files {
        match safegpt_lab::load::load_scenario(file, &args.sets, &[], false) {
            Ok(loaded) => {
                let warnings = &loaded.warnings;
                if !warnings.problems().is_empty() {
                    match args.message_format {
                        MessageFormat::Human => eprint!("{}", warnings.render_human()),
                        MessageFormat::Json => print!("{}", warnings.to_json()),
                    }
                }
                if args.message_format == MessageFormat::Human {
                    let runs = loaded.sweep.as_ref().map_or(1, |s| s.len());
                    println!(
                        "{}: ok ({} drones, {} run{}, source {})",
                        file.display(),
                        loaded.scenario.fleet_size(),
                        runs,
                        if runs == 1 { "" } else { "s" },
                        &loaded.source_hash[..12]
                    );
                }
            }
            Err(diagnostics) => {
                failed = true;
                match args.message_format {
                    MessageFormat::Human => eprint!("{}", diagnostics.render_human()),
                    MessageFormat::Json => print!("{}", diagnostics.to_json()),
                }
            }
        }
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
