//! `safegpt plot`: the paper's figures from an output folder, as SVG and PNG.
//!
//! - a comparison (`safegpt compare --out DIR`): battery consumption per drone per policy
//!   (grouped bars, the paper's figure), success, distance, battery and energy per package per
//!   policy with 95 % error bars, hallucinations per constraint;
//! - a training run (`safegpt train --log DIR/…jsonl`): return, distance, battery and success
//!   over episodes (per iteration and a moving mean), overrides, multipliers λ and soft costs;
//! - a sweep (`safegpt sweep --out DIR`): each metric against the first numeric point axis
//!   (log x when it spans 20× or more), the mean over seeds with a shaded 95 % band, one line
//!   per policy; one figure per combination of the other point axes' values.
//!
//! Everything here works on values: [`results`] parses the folder's files from strings,
//! [`figures`] turns them into [`Figure`]s (plain data), and `Figure::svg` / `Figure::png`
//! draw them (with the crate's `plot` feature, which the CLI turns on). The same input gives
//! the same bytes.
//!
//! ```
//! use safegpt_lab::plot::results::{Results, Sweep};
//! use safegpt_lab::plot::{PlotOptions, figures};
//!
//! let manifest = r#"{"format": "safegpt-sweep/1", "scenario": "paper",
//!     "axes": [{"path": "fleet.size", "values": ["5", "10"]}],
//!     "point_axes": ["fleet.size"], "policies": ["greedy"]}"#;
//! let summary = "fleet.size,policy,metric,n,mean,std,ci95\n\
//!                5,greedy,success_pct,3,80,2,5\n\
//!                10,greedy,success_pct,3,100,0,0\n";
//! let sweep = Results::Sweep(Sweep::parse(manifest, summary).unwrap());
//! let figs = figures(&sweep, &PlotOptions::default()).unwrap();
//! assert_eq!(figs[0].name, "success_pct");
//! # #[cfg(feature = "plot")]
//! assert!(figs[0].svg().unwrap().contains("fleet size [drones]"));
//! ```

pub mod chart;
mod comparison;
#[cfg(feature = "plot")]
mod render;
pub mod results;
mod sweep;
mod training;

pub use chart::{Chart, Figure};
#[cfg(feature = "plot")]
pub use render::{HEIGHT, Look, WIDTH};
pub use results::{Kind, Results};

/// What can go wrong reading results or drawing them.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A results file does not parse.
    #[error("{file}{}: {message}", line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Parse {
        /// File name.
        file: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// `--metrics` names a metric the sweep does not have.
    #[error("the sweep has no metric `{metric}`; it has: {available}")]
    UnknownMetric {
        /// The name asked for.
        metric: String,
        /// The sweep's metrics, comma-separated.
        available: String,
    },
    /// plotters failed.
    #[error("cannot draw the figure: {0}")]
    Draw(String),
    /// The PNG encoder failed.
    #[error("cannot encode the PNG: {0}")]
    Encode(String),
}

impl PlotError {
    pub(crate) fn parse(file: &str, line: Option<usize>, message: impl Into<String>) -> Self {
        PlotError::Parse {
            file: file.to_string(),
            line,
            message: message.into(),
        }
    }
}

/// The sweep metrics plotted when none are asked for (those the sweep has).
pub const SWEEP_METRICS: [&str; 8] = [
    "success_pct",
    "battery_pct",
    "distance_km",
    "kwh_per_delivery",
    "hallucination_pct",
    "override_pct",
    "makespan_s",
    "safety_total",
];

/// Choices for [`figures`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlotOptions {
    /// Sweep metrics to plot (default: those of [`SWEEP_METRICS`] the sweep has). Ignored for
    /// comparisons and training runs.
    pub metrics: Option<Vec<String>>,
}

/// Every figure for the results, in a fixed order.
pub fn figures(results: &Results, opts: &PlotOptions) -> Result<Vec<Figure>, PlotError> {
    match results {
        Results::Comparison(c) => Ok(comparison::figures(c)),
        Results::Training(runs) => Ok(training::figures(runs)),
        Results::Sweep(s) => sweep::figures(s, opts.metrics.as_deref()),
    }
}

#[cfg(feature = "plot")]
impl Figure {
    /// The figure as an SVG document.
    pub fn svg(&self) -> Result<String, PlotError> {
        render::svg(&self.chart, &Look::default())
    }

    /// The figure as a PNG image of [`WIDTH`] × [`HEIGHT`] pixels.
    pub fn png(&self) -> Result<Vec<u8>, PlotError> {
        render::png(&self.chart, &Look::default())
    }

    /// The figure as an SVG document, drawn with `look` (size factor, title).
    pub fn svg_with(&self, look: &Look) -> Result<String, PlotError> {
        render::svg(&self.chart, look)
    }

    /// The figure as a PNG image of `look.scale` × ([`WIDTH`] × [`HEIGHT`]) pixels.
    pub fn png_with(&self, look: &Look) -> Result<Vec<u8>, PlotError> {
        render::png(&self.chart, look)
    }
}
