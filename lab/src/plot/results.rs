//! The contents of an output folder, parsed from text: a comparison (`comparison.json`), a
//! training run (`*.jsonl` logs of `safegpt train`) or a sweep (`manifest.json` +
//! `summary.csv`). The CLI reads the files; everything here takes strings.

use super::PlotError;
use crate::compare::Comparison;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Which kind of output folder, from the files it holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `manifest.json` and `summary.csv` of `safegpt sweep`.
    Sweep,
    /// `comparison.json` of `safegpt compare --out`.
    Comparison,
    /// One or more `*.jsonl` training logs of `safegpt train --log`.
    Training,
}

impl Kind {
    /// The kind of a folder holding these file names (a sweep wins over a comparison, a
    /// comparison over training logs); `None` if it holds none of them.
    pub fn of<S: AsRef<str>>(names: &[S]) -> Option<Kind> {
        let has = |n: &str| names.iter().any(|x| x.as_ref() == n);
        if has("manifest.json") && has("summary.csv") {
            Some(Kind::Sweep)
        } else if has("comparison.json") {
            Some(Kind::Comparison)
        } else if names.iter().any(|n| n.as_ref().ends_with(".jsonl")) {
            Some(Kind::Training)
        } else {
            None
        }
    }
}

/// A parsed output folder. (One value per command run, so the variants' sizes do not matter.)
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Results {
    /// A comparison.
    Comparison(Box<Comparison>),
    /// Training runs, one per log, in file-name order.
    Training(Vec<TrainingRun>),
    /// A sweep.
    Sweep(Sweep),
}

/// The `comparison` part of `comparison.json`.
pub fn parse_comparison(text: &str) -> Result<Comparison, PlotError> {
    #[derive(Deserialize)]
    struct File {
        comparison: Comparison,
    }
    serde_json::from_str::<File>(text)
        .map(|f| f.comparison)
        .map_err(|e| PlotError::parse("comparison.json", Some(e.line()), e.to_string()))
}

/// One line of a training log: the format `train` writes.
pub use crate::train::IterationLog as TrainingPoint;

/// One training log.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingRun {
    /// The log's file name without `.log.jsonl` / `.jsonl`.
    pub name: String,
    /// Its iterations in order.
    pub points: Vec<TrainingPoint>,
}

impl TrainingRun {
    /// Whether a `.jsonl` file is a training log (its first line has `mean_return` and
    /// `episodes`); traces and cassettes are not.
    pub fn looks_like(text: &str) -> bool {
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        serde_json::from_str::<serde_json::Value>(first)
            .is_ok_and(|v| v.get("mean_return").is_some() && v.get("episodes").is_some())
    }

    /// Parses the log in file `file_name`.
    pub fn parse(file_name: &str, text: &str) -> Result<TrainingRun, PlotError> {
        let mut points = Vec::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let p: TrainingPoint = serde_json::from_str(line)
                .map_err(|e| PlotError::parse(file_name, Some(i + 1), e.to_string()))?;
            points.push(p);
        }
        let name = file_name
            .strip_suffix(".log.jsonl")
            .or_else(|| file_name.strip_suffix(".jsonl"))
            .unwrap_or(file_name)
            .to_string();
        Ok(TrainingRun { name, points })
    }
}

pub use crate::sweep::manifest::{AxisEntry as ManifestAxis, Manifest};

/// One line of `summary.csv`: one metric of one policy at one point, over seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryRow {
    /// Values of the point axes, in `Sweep::point_axes` order.
    pub point: Vec<String>,
    /// Policy.
    pub policy: String,
    /// Metric name (`success_pct`, …).
    pub metric: String,
    /// Seeds averaged.
    pub n: usize,
    /// Mean over seeds.
    pub mean: f64,
    /// Sample standard deviation over seeds.
    pub std: f64,
    /// Half-width of the 95 % t interval; `None` for fewer than two seeds.
    pub ci95: Option<f64>,
}

/// A sweep's manifest and summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The manifest.
    pub manifest: Manifest,
    /// Point axes, from the summary's header.
    pub point_axes: Vec<String>,
    /// Every row.
    pub rows: Vec<SummaryRow>,
    /// Runs finished when the sweep is incomplete (its folder has no `summary.csv` yet, and
    /// the summary was rebuilt from the runs on disk); `None` for a finished sweep.
    pub partial: Option<usize>,
}

/// Splits one CSV line (RFC 4180 quoting; no line breaks inside fields).
fn csv_fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if field.is_empty() => quoted = true,
            (',', false) => out.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    out.push(field);
    out
}

impl Sweep {
    /// Parses `manifest.json` and `summary.csv`.
    pub fn parse(manifest: &str, summary: &str) -> Result<Sweep, PlotError> {
        let manifest: Manifest = serde_json::from_str(manifest)
            .map_err(|e| PlotError::parse("manifest.json", Some(e.line()), e.to_string()))?;
        if manifest.format != "safegpt-sweep/1" {
            return Err(PlotError::parse(
                "manifest.json",
                None,
                format!(
                    "format is `{}`; this safegpt reads `safegpt-sweep/1`",
                    manifest.format
                ),
            ));
        }
        let bad = |line: usize, m: String| PlotError::parse("summary.csv", Some(line), m);
        let mut lines = summary
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(bad(1, "empty file".into()));
        };
        let header = csv_fields(header);
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| bad(1, format!("no `{name}` column in the header")))
        };
        let policy = col("policy")?;
        let [metric, n, mean, std, ci95] = ["metric", "n", "mean", "std", "ci95"].map(col);
        let (metric, n, mean, std, ci95) = (metric?, n?, mean?, std?, ci95?);
        let point_axes = header[..policy].to_vec();
        let mut rows = Vec::new();
        for (i, line) in lines {
            let f = csv_fields(line);
            if f.len() != header.len() {
                return Err(bad(
                    i + 1,
                    format!("{} fields, the header has {}", f.len(), header.len()),
                ));
            }
            let num = |c: usize| {
                f[c].trim()
                    .parse::<f64>()
                    .map_err(|_| bad(i + 1, format!("`{}` is not a number ({})", f[c], header[c])))
            };
            rows.push(SummaryRow {
                point: f[..policy].to_vec(),
                policy: f[policy].clone(),
                metric: f[metric].clone(),
                n: f[n]
                    .trim()
                    .parse()
                    .map_err(|_| bad(i + 1, format!("`{}` is not a count (n)", f[n])))?,
                mean: num(mean)?,
                std: num(std)?,
                ci95: if f[ci95].trim().is_empty() {
                    None
                } else {
                    Some(num(ci95)?)
                },
            });
        }
        Ok(Sweep {
            manifest,
            point_axes,
            rows,
            partial: None,
        })
    }

    /// An interrupted sweep: its manifest and the runs finished so far (their summary is
    /// computed here, as `sweep` would at the end).
    pub fn parse_partial(
        manifest: &str,
        records: &[crate::sweep::RunRecord],
    ) -> Result<Sweep, PlotError> {
        let m: Manifest = serde_json::from_str(manifest)
            .map_err(|e| PlotError::parse("manifest.json", Some(e.line()), e.to_string()))?;
        let summary = crate::sweep::tables::summary_csv(&m.point_axes, &m.policies, records);
        let mut s = Sweep::parse(manifest, &summary)?;
        s.partial = Some(records.len());
        Ok(s)
    }

    /// Policies: the manifest's order, then any others in order of appearance.
    pub fn policies(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .manifest
            .policies
            .iter()
            .filter(|p| self.rows.iter().any(|r| &r.policy == *p))
            .cloned()
            .collect();
        for r in &self.rows {
            if !out.contains(&r.policy) {
                out.push(r.policy.clone());
            }
        }
        out
    }

    /// Metric names in order of appearance.
    pub fn metrics(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for r in &self.rows {
            if !out.contains(&r.metric) {
                out.push(r.metric.clone());
            }
        }
        out
    }

    /// The distinct values of point axis `i`, in the manifest's order (others after, in order
    /// of appearance).
    pub fn axis_values(&self, i: usize) -> Vec<String> {
        let mut out: Vec<String> = self
            .manifest
            .axes
            .iter()
            .find(|a| a.path == self.point_axes[i])
            .map(|a| a.values.clone())
            .unwrap_or_default();
        out.retain(|v| self.rows.iter().any(|r| &r.point[i] == v));
        for r in &self.rows {
            if !out.contains(&r.point[i]) {
                out.push(r.point[i].clone());
            }
        }
        out
    }

    /// Every point, ordered by the axes' value order (the first axis slowest).
    pub fn points(&self) -> Vec<Vec<String>> {
        let orders: Vec<Vec<String>> = (0..self.point_axes.len())
            .map(|i| self.axis_values(i))
            .collect();
        let key = |p: &Vec<String>| -> Vec<usize> {
            p.iter()
                .zip(&orders)
                .map(|(v, o)| o.iter().position(|x| x == v).unwrap_or(usize::MAX))
                .collect()
        };
        let mut seen: BTreeMap<Vec<usize>, Vec<String>> = BTreeMap::new();
        for r in &self.rows {
            seen.entry(key(&r.point)).or_insert_with(|| r.point.clone());
        }
        seen.into_values().collect()
    }

    /// The row for a point, policy and metric.
    pub fn get(&self, point: &[String], policy: &str, metric: &str) -> Option<&SummaryRow> {
        self.rows
            .iter()
            .find(|r| r.point == point && r.policy == policy && r.metric == metric)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quotes_and_empty_fields() {
        assert_eq!(
            csv_fields("a,\"b,c\",,\"d\"\"e\""),
            ["a", "b,c", "", "d\"e"]
        );
    }

    #[test]
    fn kinds_by_file_names() {
        assert_eq!(
            Kind::of(&["manifest.json", "summary.csv", "runs.csv"]),
            Some(Kind::Sweep)
        );
        assert_eq!(Kind::of(&["comparison.json"]), Some(Kind::Comparison));
        assert_eq!(Kind::of(&["ck.json", "log.jsonl"]), Some(Kind::Training));
        assert_eq!(Kind::of(&["manifest.json"]), None);
    }

    #[test]
    fn summary_rows_and_point_order() {
        let manifest = r#"{"format":"safegpt-sweep/1","scenario":"s","axes":[{"path":"fleet.size","values":["10","5"]}],"point_axes":["fleet.size"],"policies":["b","a"]}"#;
        let summary = "fleet.size,policy,metric,n,mean,std,ci95\n\
                       5,a,success_pct,3,90,1.5,3.7\n\
                       10,a,success_pct,1,95,0,\n\
                       5,b,success_pct,3,NaN,0,1\n";
        let s = Sweep::parse(manifest, summary).unwrap();
        assert_eq!(s.point_axes, ["fleet.size"]);
        assert_eq!(s.points(), [vec!["10".to_string()], vec!["5".to_string()]]);
        assert_eq!(s.policies(), ["b", "a"]);
        let r = s.get(&["10".into()], "a", "success_pct").unwrap();
        assert_eq!((r.n, r.mean, r.ci95), (1, 95.0, None));
        assert!(
            s.get(&["5".into()], "b", "success_pct")
                .unwrap()
                .mean
                .is_nan()
        );
        let e = Sweep::parse(
            manifest,
            "fleet.size,policy,metric,n,mean,std,ci95\n5,a,x,1,y,0,\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("summary.csv line 2"), "{e}");
    }
}
