//! Figures of training runs: return, distance, battery and success over episodes (each run
//! per iteration, faint, and as a centred moving mean, bold), and per run the override rates,
//! the multipliers λ and the soft costs.

use super::chart::{
    Chart, Figure, LineChart, LinePoint, LineSeries, Rgb, ValueRange, XScale, colour, policy_colour,
};
use super::results::{TrainingPoint, TrainingRun};
use safegpt_shield::learned::features::COSTS;

/// Iterations per moving-mean window: a 25th of the run, at least one.
fn window(n: usize) -> usize {
    (n / 25).max(1)
}

/// Centred moving mean over `w` values (shorter at the ends).
fn smooth(ys: &[f64], w: usize) -> Vec<f64> {
    let half = w / 2;
    (0..ys.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + w - half).min(ys.len());
            ys[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
        })
        .collect()
}

fn points(xs: &[f64], ys: &[f64]) -> Vec<LinePoint> {
    xs.iter()
        .zip(ys)
        .map(|(&x, &y)| LinePoint { x, y, band: None })
        .collect()
}

/// A run's colour: that of the policy its name mentions, else by position.
fn run_colour(name: &str, i: usize) -> Rgb {
    // The longest policy name the run's name contains (`gpt_rules` before `gpt`-anything).
    safegpt_policies::POLICIES
        .iter()
        .filter(|p| name.contains(p.name))
        .max_by_key(|p| p.name.len())
        .map_or_else(|| colour(i), |p| policy_colour(p.name, i))
}

/// Episodes per iteration (from the first iteration).
fn per_iteration(run: &TrainingRun) -> u64 {
    run.points.first().map_or(1, |p| p.episodes.max(1))
}

/// The raw and the smoothed line of `ys`; labels say which is which when `name` is `None`
/// (one run), else the smoothed line carries the run's name.
fn raw_and_smooth(
    run: &TrainingRun,
    ys: &[f64],
    colour: Rgb,
    style: usize,
    name: Option<&str>,
) -> Vec<LineSeries> {
    let xs: Vec<f64> = run.points.iter().map(|p| p.episodes as f64).collect();
    let w = window(ys.len());
    if w == 1 {
        return vec![LineSeries {
            label: Some(name.unwrap_or("per iteration").to_string()),
            colour,
            width: 2,
            opacity: 1.0,
            markers: ys.len() <= 30,
            style,
            points: points(&xs, ys),
        }];
    }
    let episodes = w as u64 * per_iteration(run);
    vec![
        LineSeries {
            label: name
                .is_none()
                .then(|| format!("per iteration ({} episodes)", per_iteration(run))),
            colour,
            width: 1,
            opacity: 0.4,
            markers: false,
            style,
            points: points(&xs, ys),
        },
        LineSeries {
            label: Some(match name {
                Some(n) => n.to_string(),
                None => format!("moving mean over {episodes} episodes"),
            }),
            colour,
            width: 3,
            opacity: 1.0,
            markers: false,
            style,
            points: points(&xs, &smooth(ys, w)),
        },
    ]
}

fn line(name: &str, title: String, y_label: &str, series: Vec<LineSeries>) -> Figure {
    Figure::new(
        name,
        Chart::Line(LineChart {
            title,
            x_label: "training episodes".into(),
            y_label: y_label.into(),
            y_range: ValueRange::ANY,
            x_scale: XScale::Linear,
            log_ticks: None,
            series,
        }),
    )
}

/// One figure of a scalar over every run.
fn scalar(
    runs: &[TrainingRun],
    name: &str,
    title: &str,
    y_label: &str,
    f: fn(&TrainingPoint) -> f64,
) -> Figure {
    // Every run's raw line first, so that no raw line hides another run's mean.
    let (mut raw, mut bold) = (Vec::new(), Vec::new());
    for (i, run) in runs.iter().enumerate() {
        let ys: Vec<f64> = run.points.iter().map(f).collect();
        let label = (runs.len() > 1).then_some(run.name.as_str());
        for s in raw_and_smooth(run, &ys, run_colour(&run.name, i), i, label) {
            if s.width == 1 {
                raw.push(s)
            } else {
                bold.push(s)
            }
        }
    }
    let mut series = raw;
    series.extend(bold);
    let title = if runs.len() == 1 {
        format!("{title} ({})", runs[0].name)
    } else {
        format!("{title} (thin: per iteration, bold: moving mean)")
    };
    line(name, title, y_label, series)
}

/// One figure of several channels of one run (smoothed, raw faint behind).
fn channels(
    run: &TrainingRun,
    name: &str,
    title: &str,
    y_label: &str,
    labelled: &[(&str, Vec<f64>)],
    smoothed: bool,
) -> Figure {
    let xs: Vec<f64> = run.points.iter().map(|p| p.episodes as f64).collect();
    let mut series = Vec::new();
    for (k, (label, ys)) in labelled.iter().enumerate() {
        let c = colour(k);
        let w = if smoothed { window(ys.len()) } else { 1 };
        if w > 1 {
            series.push(LineSeries {
                label: None,
                colour: c,
                width: 1,
                opacity: 0.25,
                markers: false,
                style: k,
                points: points(&xs, ys),
            });
        }
        series.push(LineSeries {
            label: Some(label.to_string()),
            colour: c,
            width: 3,
            opacity: 1.0,
            markers: false,
            style: k,
            points: points(&xs, &smooth(ys, w)),
        });
    }
    let note = if smoothed && window(xs.len()) > 1 {
        format!(
            "; moving mean over {} episodes",
            window(xs.len()) as u64 * per_iteration(run)
        )
    } else {
        String::new()
    };
    line(
        name,
        format!("{title} ({}{note})", run.name),
        y_label,
        series,
    )
}

/// The figures of training runs.
pub(super) fn figures(runs: &[TrainingRun]) -> Vec<Figure> {
    let runs: Vec<TrainingRun> = runs
        .iter()
        .filter(|r| !r.points.is_empty())
        .cloned()
        .collect();
    if runs.is_empty() {
        return Vec::new();
    }
    let mut out = vec![
        scalar(
            &runs,
            "reward",
            "Training reward",
            "mean episode return",
            |p| p.mean_return,
        ),
        scalar(
            &runs,
            "distance",
            "Travel distance over training",
            "distance flown per episode [km]",
            |p| p.distance_m / 1000.0,
        ),
        scalar(
            &runs,
            "battery",
            "Battery consumption over training",
            "energy used per drone [% of one battery capacity]",
            |p| p.battery_pct,
        ),
        scalar(
            &runs,
            "success",
            "Delivery success over training",
            "delivery success [%]",
            |p| 100.0 * p.success_rate,
        ),
    ];
    for run in &runs {
        let suffix = if runs.len() > 1 {
            format!("-{}", run.name)
        } else {
            String::new()
        };
        let col = |f: fn(&TrainingPoint) -> f64| run.points.iter().map(f).collect::<Vec<_>>();
        out.push(channels(
            run,
            &format!("overrides{suffix}"),
            "Override rates",
            "overrides [% of decisions]",
            &[
                ("learned layer", col(|p| 100.0 * p.learned_override_rate)),
                (
                    "safety critic (Q_c > b)",
                    col(|p| 100.0 * p.critic_override_rate),
                ),
                (
                    "hard layer (% of proposals)",
                    col(|p| 100.0 * p.rule_override_rate),
                ),
            ],
            true,
        ));
        let nth = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
        let lambda: Vec<(&str, Vec<f64>)> = COSTS
            .iter()
            .enumerate()
            .map(|(k, c)| (*c, run.points.iter().map(|p| nth(&p.lambda, k)).collect()))
            .collect();
        out.push(channels(
            run,
            &format!("lambda{suffix}"),
            "Lagrange multipliers λ",
            "multiplier λ",
            &lambda,
            false,
        ));
        let cost: Vec<(&str, Vec<f64>)> = COSTS
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    *c,
                    run.points.iter().map(|p| nth(&p.mean_cost, k)).collect(),
                )
            })
            .collect();
        out.push(channels(
            run,
            &format!("cost{suffix}"),
            "Soft costs",
            "mean episode cost",
            &cost,
            true,
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_mean_is_centred_and_shorter_at_the_ends() {
        assert_eq!(smooth(&[1.0, 2.0, 3.0, 4.0], 1), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(smooth(&[0.0, 3.0, 6.0, 9.0], 3), [1.5, 3.0, 6.0, 7.5]);
        assert_eq!(window(1250), 50);
        assert_eq!(window(8), 1);
    }
}
