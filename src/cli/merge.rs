//! `safegpt merge DIR... --out DIR`: joins shard folders into one sweep folder.

use miette::IntoDiagnostic;
use safegpt_lab::sweep::store::per_run_files;
use safegpt_lab::sweep::{merge, write_outputs};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt merge`.
#[derive(Debug, clap::Args)]
pub(super) struct MergeArgs {
    /// Folders written by `safegpt sweep --shard K/N`.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged folder (the same files one run of the whole sweep writes).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
pub(super) fn run(args: &MergeArgs) -> miette::Result<ExitCode> {
    let (manifest, records) = merge(&args.dirs).into_diagnostic()?;
    let runs = args.out.join("runs");
    std::fs::create_dir_all(&runs).into_diagnostic()?;
    // Per-run records and traces are copied as they are; chunked records are written anew
    // from the records by `write_outputs`.
    for (rec, from) in &records {
        for src in per_run_files(from, &rec.id) {
            if let Some(name) = src.file_name() {
                let bytes = std::fs::read(&src).into_diagnostic()?;
                super::write_atomic(&runs.join(name), &bytes)?;
            }
        }
    }
    let records: Vec<_> = records.into_iter().map(|(r, _)| r).collect();
    let times = write_outputs(&args.out, &manifest, &records).into_diagnostic()?;
    eprintln!(
        "merged {} run(s) from {} folder(s) into {} (tables: {times})",
        records.len(),
        args.dirs.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
