//! Figures of a sweep: each metric against the first numeric point axis, the mean over seeds
//! as a line with a shaded 95 % band, one line per policy. Every combination of the other
//! point axes' values gets its own figure (`<metric>--<axis>=<value>…`). A sweep without a
//! numeric point axis gets grouped bars (points × policies) instead.

use super::chart::{
    Bar, BarChart, BarSeries, Chart, Figure, LineChart, LinePoint, LineSeries, XScale, applies,
    axis_label, metric_label, metric_range, policy_colour, policy_style,
};
use super::results::Sweep;
use super::{PlotError, SWEEP_METRICS};

/// The metric's label without its unit, for titles.
fn metric_title(metric: &str) -> String {
    let l = metric_label(metric);
    match l.find(" [") {
        Some(i) => l[..i].to_string(),
        None => l,
    }
}

fn chosen(s: &Sweep, metrics: Option<&[String]>) -> Result<Vec<String>, PlotError> {
    let have = s.metrics();
    match metrics {
        Some(list) => {
            for m in list {
                if !have.contains(m) {
                    return Err(PlotError::UnknownMetric {
                        metric: m.clone(),
                        available: have.join(", "),
                    });
                }
            }
            Ok(list.to_vec())
        }
        None => Ok(SWEEP_METRICS
            .iter()
            .filter(|m| have.iter().any(|h| h == *m))
            .map(|m| m.to_string())
            .collect()),
    }
}

/// The figures of a sweep (the metrics asked for, or the default set).
pub(super) fn figures(s: &Sweep, metrics: Option<&[String]>) -> Result<Vec<Figure>, PlotError> {
    let metrics = chosen(s, metrics)?;
    let policies = s.policies();
    let points = s.points();
    let seeds = s.rows.iter().map(|r| r.n).max().unwrap_or(0);
    let numeric = (0..s.point_axes.len()).find(|&i| {
        points
            .iter()
            .all(|p| p[i].trim().parse::<f64>().is_ok_and(f64::is_finite))
    });
    let mut out = Vec::new();
    let Some(xi) = numeric else {
        // No numeric axis: one group per point.
        let groups: Vec<String> = if s.point_axes.is_empty() {
            vec![s.manifest.scenario.clone()]
        } else {
            points
                .iter()
                .map(|p| {
                    s.point_axes
                        .iter()
                        .zip(p)
                        .map(|(a, v)| format!("{a}={v}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .collect()
        };
        for m in &metrics {
            let series = policies
                .iter()
                .enumerate()
                .filter(|(_, pol)| applies(m, pol))
                .map(|(i, pol)| BarSeries {
                    label: Some(pol.clone()),
                    colour: policy_colour(pol, i),
                    values: points
                        .iter()
                        .map(|p| {
                            s.get(p, pol, m).map(|r| Bar {
                                value: r.mean,
                                ci: r.ci95,
                            })
                        })
                        .collect(),
                })
                .collect();
            out.push(Figure::new(
                m,
                Chart::Bar(BarChart {
                    title: format!(
                        "{}: {} ({seeds} seeds, 95 % CI)",
                        s.manifest.scenario,
                        metric_title(m)
                    ),
                    x_label: if s.point_axes.is_empty() {
                        "scenario".into()
                    } else {
                        "point".into()
                    },
                    y_label: metric_label(m),
                    y_range: metric_range(m),
                    groups: groups.clone(),
                    series,
                }),
            ));
        }
        return Ok(out);
    };
    let others: Vec<usize> = (0..s.point_axes.len()).filter(|&i| i != xi).collect();
    let mut combos: Vec<Vec<String>> = Vec::new();
    for p in &points {
        let c: Vec<String> = others.iter().map(|&i| p[i].clone()).collect();
        if !combos.contains(&c) {
            combos.push(c);
        }
    }
    let xs: Vec<f64> = points
        .iter()
        .filter_map(|p| p[xi].trim().parse().ok())
        .collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let x_scale = if lo > 0.0 && hi / lo >= 20.0 {
        XScale::Log
    } else {
        XScale::Linear
    };
    let axis = &s.point_axes[xi];
    // Ticks at the swept values, when there are few.
    let mut ticks = xs.clone();
    ticks.sort_by(f64::total_cmp);
    ticks.dedup();
    for m in &metrics {
        for combo in &combos {
            let fixed: Vec<String> = others
                .iter()
                .zip(combo)
                .map(|(&i, v)| format!("{}={v}", s.point_axes[i]))
                .collect();
            let series = policies
                .iter()
                .enumerate()
                .filter(|(_, pol)| applies(m, pol))
                .map(|(i, pol)| {
                    let mut pts: Vec<LinePoint> = points
                        .iter()
                        .filter(|p| others.iter().zip(combo).all(|(&k, v)| &p[k] == v))
                        .filter_map(|p| {
                            let r = s.get(p, pol, m)?;
                            Some(LinePoint {
                                x: p[xi].trim().parse().ok()?,
                                y: r.mean,
                                band: r.ci95,
                            })
                        })
                        .collect();
                    pts.sort_by(|a, b| a.x.total_cmp(&b.x));
                    LineSeries {
                        label: Some(pol.clone()),
                        colour: policy_colour(pol, i),
                        width: 3,
                        opacity: 1.0,
                        markers: true,
                        style: policy_style(pol, i),
                        points: pts,
                    }
                })
                .collect();
            let mut name = m.clone();
            let mut title = format!(
                "{}: {} by {} ({seeds} seeds, band 95 % CI)",
                s.manifest.scenario,
                metric_title(m),
                axis_label(axis).split(" [").next().unwrap_or(axis.as_str())
            );
            if !fixed.is_empty() {
                name = format!("{name}--{}", fixed.join("--"));
                title = format!("{title}, {}", fixed.join(", "));
            }
            out.push(Figure::new(
                &name,
                Chart::Line(LineChart {
                    title,
                    x_label: if x_scale == XScale::Log {
                        format!("{} (log scale)", axis_label(axis))
                    } else {
                        axis_label(axis)
                    },
                    y_label: metric_label(m),
                    y_range: metric_range(m),
                    x_scale,
                    log_ticks: (ticks.len() <= 12).then(|| ticks.clone()),
                    series,
                }),
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(extra_axis: bool) -> Sweep {
        let manifest = r#"{"format":"safegpt-sweep/1","scenario":"paper","axes":[
            {"path":"fleet.size","values":["5","100"]},{"path":"mode","values":["a","b"]}],
            "point_axes":["fleet.size","mode"],"policies":["greedy","safegpt"]}"#;
        let mut csv = String::from("fleet.size,mode,policy,metric,n,mean,std,ci95\n");
        for size in ["5", "100"] {
            for mode in if extra_axis {
                &["a", "b"][..]
            } else {
                &["a"][..]
            } {
                for p in ["greedy", "safegpt"] {
                    csv.push_str(&format!("{size},{mode},{p},success_pct,3,90,1,2\n"));
                }
            }
        }
        Sweep::parse(manifest, &csv).unwrap()
    }

    #[test]
    fn one_figure_per_other_axis_value_and_log_x_over_20x() {
        let figs = figures(&sweep(true), None).unwrap();
        let names: Vec<&str> = figs.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["success_pct--mode=a", "success_pct--mode=b"]);
        let Chart::Line(c) = &figs[0].chart else {
            panic!("a line chart")
        };
        assert_eq!(c.x_scale, XScale::Log);
        assert_eq!(c.series.len(), 2);
        assert_eq!(c.series[1].points.len(), 2);
        assert_eq!(c.series[1].points[0].band, Some(2.0));
        let err = figures(&sweep(false), Some(&["nope".to_string()])).unwrap_err();
        assert!(err.to_string().contains("success_pct"), "{err}");
    }
}
