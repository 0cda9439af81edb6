//! `safegpt fmt FILE... [--check]`: rewrite scenario files in the canonical layout, or with
//! `--check` name the files that would change and exit 1.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt fmt`.
#[derive(Debug, clap::Args)]
pub(super) struct FmtArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Change nothing; exit 1 if a file is not in the canonical layout.
    #[arg(long)]
    pub check: bool,
}

/// Runs the command.
pub(super) fn run(args: &FmtArgs) -> miette::Result<ExitCode> {
    let mut failed = false;
    for file in &args.files {
        let source = match std::fs::read_to_string(file) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", file.display());
                failed = true;
                continue;
            }
        };
        let name = file.display().to_string();
        let formatted = match safegpt_dsl::format_named(&name, &source) {
            Ok(f) => f,
            Err(diagnostics) => {
                eprint!("{}", diagnostics.render_human());
                failed = true;
                continue;
            }
        };
        if formatted == source {
            continue;
        }
        if args.check {
            println!("would reformat {name}");
            failed = true;
        } else if let Err(e) = safegpt_lab::io::write_atomic(file, formatted.as_bytes()) {
            // Atomic: a crash while formatting never leaves half a scenario file.
            eprintln!("error: {e}");
            failed = true;
        } else {
            println!("formatted {name}");
        }
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
