//! `safegpt plot DIR [--out PLOTS] [--format svg|png|both] [--metrics a,b]`.

use miette::IntoDiagnostic;
use rayon::prelude::*;
use safegpt_lab::plot::results::{Kind, Results, Sweep, TrainingRun, parse_comparison};
use safegpt_lab::plot::{PlotOptions, figures};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Which image files to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum PlotFormat {
    /// SVG only.
    Svg,
    /// PNG only.
    Png,
    /// Both.
    Both,
}

/// Arguments of `safegpt plot`.
#[derive(Debug, clap::Args)]
pub(super) struct PlotArgs {
    /// A results folder: of `compare --out`, `sweep --out`, or holding `train --log` files
    /// (a training log file itself also works).
    pub dir: PathBuf,
    /// Where to write the images (default: `DIR/plots`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which image files.
    #[arg(long, value_enum, default_value_t = PlotFormat::Both)]
    pub format: PlotFormat,
    /// Sweep metrics to plot (default: success, battery, distance, energy per package,
    /// hallucinations, overrides, makespan, executed violations).
    #[arg(long, value_delimiter = ',')]
    pub metrics: Vec<String>,
}

fn read(path: &Path) -> miette::Result<String> {
    std::fs::read_to_string(path)
        .map_err(|e| miette::miette!("cannot read {}: {e}", path.display()))
}

fn in_dir(dir: &Path, e: safegpt_lab::plot::PlotError) -> miette::Report {
    miette::miette!("{}: {e}", dir.display())
}

/// Reads a results folder (or one training log / `comparison.json` file).
pub(crate) fn load(path: &Path) -> miette::Result<Results> {
    if path.is_file() {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let text = read(path)?;
        let parent = path.parent().unwrap_or(Path::new("."));
        return if name.ends_with(".jsonl") {
            Ok(Results::Training(vec![
                TrainingRun::parse(&name, &text).map_err(|e| in_dir(parent, e))?,
            ]))
        } else if name.ends_with(".json") {
            Ok(Results::Comparison(Box::new(
                parse_comparison(&text).map_err(|e| in_dir(parent, e))?,
            )))
        } else {
            miette::bail!(
                "{} is neither a results folder, a training log (.jsonl) nor comparison.json",
                path.display()
            )
        };
    }
    let mut names: Vec<String> = std::fs::read_dir(path)
        .map_err(|e| miette::miette!("cannot list {}: {e}", path.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let none = || {
        miette::miette!(
            "{} holds no results: expected manifest.json + summary.csv (safegpt sweep), \
             comparison.json (safegpt compare --out) or a training log *.jsonl \
             (safegpt train --log)",
            path.display()
        )
    };
    match Kind::of(&names).ok_or_else(none)? {
        Kind::Sweep => Ok(Results::Sweep(
            Sweep::parse(
                &read(&path.join("manifest.json"))?,
                &read(&path.join("summary.csv"))?,
            )
            .map_err(|e| in_dir(path, e))?,
        )),
        Kind::Comparison => Ok(Results::Comparison(Box::new(
            parse_comparison(&read(&path.join("comparison.json"))?).map_err(|e| in_dir(path, e))?,
        ))),
        Kind::Training => {
            let mut runs = Vec::new();
            for n in names.iter().filter(|n| n.ends_with(".jsonl")) {
                let text = read(&path.join(n))?;
                if TrainingRun::looks_like(&text) {
                    runs.push(TrainingRun::parse(n, &text).map_err(|e| in_dir(path, e))?);
                }
            }
            if runs.is_empty() {
                return Err(none());
            }
            Ok(Results::Training(runs))
        }
    }
}

/// Runs the command.
pub(super) fn run(args: &PlotArgs) -> miette::Result<ExitCode> {
    let results = load(&args.dir)?;
    let opts = PlotOptions {
        metrics: (!args.metrics.is_empty()).then(|| args.metrics.clone()),
    };
    let figs = figures(&results, &opts).map_err(|e| in_dir(&args.dir, e))?;
    if figs.is_empty() {
        miette::bail!("{}: nothing to plot", args.dir.display());
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let base = if args.dir.is_file() {
            args.dir.parent().unwrap_or(Path::new(".")).to_path_buf()
        } else {
            args.dir.clone()
        };
        base.join("plots")
    });
    std::fs::create_dir_all(&out).into_diagnostic()?;
    let (svg, png) = match args.format {
        PlotFormat::Svg => (true, false),
        PlotFormat::Png => (false, true),
        PlotFormat::Both => (true, true),
    };
    let written: Vec<Vec<PathBuf>> = figs
        .par_iter()
        .map(|f| -> miette::Result<Vec<PathBuf>> {
            let mut files = Vec::new();
            if svg {
                let p = out.join(format!("{}.svg", f.name));
                let text = f.svg().map_err(|e| miette::miette!("{}: {e}", f.name))?;
                super::write_atomic(&p, text.as_bytes())?;
                files.push(p);
            }
            if png {
                let p = out.join(format!("{}.png", f.name));
                let bytes = f.png().map_err(|e| miette::miette!("{}: {e}", f.name))?;
                super::write_atomic(&p, &bytes)?;
                files.push(p);
            }
            Ok(files)
        })
        .collect::<miette::Result<_>>()?;
    for p in written.iter().flatten() {
        println!("{}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
