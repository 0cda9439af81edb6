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
    /// Size factor for print, 0.5 to 8: every length and font grows with it (`--scale 2`
    /// gives 1920 × 1200 PNGs, as at 192 dpi for a 10-inch figure).
    #[arg(long, default_value_t = 1.0, value_parser = parse_scale)]
    pub scale: f64,
    /// Leave the title out (for a figure whose caption says it).
    #[arg(long)]
    pub no_title: bool,
}

fn parse_scale(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .parse()
        .map_err(|_| format!("`{text}` is not a number; write e.g. `--scale 2`"))?;
    if (0.5..=8.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("a scale of {v} is outside 0.5 to 8"))
    }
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
    let has = |n: &str| names.iter().any(|x| x == n);
    if has("manifest.json") && !has("summary.csv") && path.join("runs").is_dir() {
        // An interrupted sweep: summarise the runs it finished.
        let records = safegpt_lab::sweep::store::read_records(&path.join("runs"))
            .map_err(|e| miette::miette!("{}: {e}", path.display()))?;
        if records.is_empty() {
            miette::bail!(
                "{}: the sweep was interrupted before its first run finished; run the same \
                 `safegpt sweep` command again with `--resume`",
                path.display()
            );
        }
        let manifest = read(&path.join("manifest.json"))?;
        let sweep = Sweep::parse_partial(&manifest, &records).map_err(|e| in_dir(path, e))?;
        eprintln!(
            "{}: partial: {} of {} runs; continue with `--resume`",
            path.display(),
            records.len(),
            sweep.manifest.runs_total
        );
        return Ok(Results::Sweep(sweep));
    }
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
    let look = safegpt_lab::plot::Look {
        scale: args.scale,
        title: !args.no_title,
    };
    let written: Vec<Vec<PathBuf>> = figs
        .par_iter()
        .map(|f| -> miette::Result<Vec<PathBuf>> {
            let mut files = Vec::new();
            if svg {
                let p = out.join(format!("{}.svg", f.name));
                let text = f
                    .svg_with(&look)
                    .map_err(|e| miette::miette!("{}: {e}", f.name))?;
                super::write_atomic(&p, text.as_bytes())?;
                files.push(p);
            }
            if png {
                let p = out.join(format!("{}.png", f.name));
                let bytes = f
                    .png_with(&look)
                    .map_err(|e| miette::miette!("{}: {e}", f.name))?;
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
