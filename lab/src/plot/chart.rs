//! What a figure shows, as plain data: line charts with confidence bands and grouped bar
//! charts with error bars. The builders (`comparison`, `training`, `sweep`) produce these;
//! `render` draws them.

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// Okabe-Ito colours (distinguishable with the common colour-vision deficiencies), then a few
/// more for long lists.
const PALETTE: [Rgb; 10] = [
    Rgb(0, 114, 178),   // blue
    Rgb(213, 94, 0),    // vermilion
    Rgb(0, 158, 115),   // bluish green
    Rgb(204, 121, 167), // reddish purple
    Rgb(230, 159, 0),   // orange
    Rgb(86, 180, 233),  // sky blue
    Rgb(0, 0, 0),       // black
    Rgb(160, 140, 0),   // dark yellow
    Rgb(120, 120, 120), // grey
    Rgb(140, 80, 40),   // brown
];

/// The `i`-th colour of the palette (it repeats after ten).
pub fn colour(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// The colour of a policy: the registry's, so that a policy looks the same in every figure;
/// other names take colours after the palette's first six, by their position `i`.
pub fn policy_colour(name: &str, i: usize) -> Rgb {
    match safegpt_policies::descriptor(name) {
        Some(d) => Rgb(d.colour.0, d.colour.1, d.colour.2),
        None => colour(6 + i),
    }
}

/// The style index of a policy (marker and dash, see [`LineSeries::style`]): its place in
/// the registry, so that a policy looks the same in every figure; other names follow the
/// registry's policies by their position `i`.
pub fn policy_style(name: &str, i: usize) -> usize {
    let names = safegpt_policies::registry::names();
    names
        .iter()
        .position(|n| *n == name)
        .unwrap_or(names.len() + i)
}

/// Whether `policy` has the quantity `metric` at all: hallucinations only for policies that
/// ask a GPT, overrides only for those with a shield or a learned layer. Figures leave the
/// others out instead of drawing them as a flat zero.
pub fn applies(metric: &str, policy: &str) -> bool {
    let Some(d) = safegpt_policies::descriptor(policy) else {
        return true;
    };
    if metric.starts_with("hallucination") || metric == "proposals" {
        d.uses_llm()
    } else if metric == "override_pct" || metric == "false_overrides" {
        d.hard_layer() || d.learned()
    } else {
        true
    }
}

/// How the x axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XScale {
    /// Linear.
    Linear,
    /// Logarithmic (every x must be positive).
    Log,
}

/// The values a quantity can take: a confidence band or error bar is cut at these limits, so
/// a count's band never reaches below 0 and a share's never above 100 %.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueRange {
    /// Smallest possible value (`None`: unbounded).
    pub min: Option<f64>,
    /// Largest possible value (`None`: unbounded).
    pub max: Option<f64>,
}

impl ValueRange {
    /// Any value.
    pub const ANY: ValueRange = ValueRange {
        min: None,
        max: None,
    };
    /// Counts, distances, energies, times: never negative.
    pub const NON_NEGATIVE: ValueRange = ValueRange {
        min: Some(0.0),
        max: None,
    };
    /// A share of a whole, in percent.
    pub const PERCENT: ValueRange = ValueRange {
        min: Some(0.0),
        max: Some(100.0),
    };

    /// `v` moved into the range.
    pub fn clamp(self, v: f64) -> f64 {
        let v = self.min.map_or(v, |m| v.max(m));
        self.max.map_or(v, |m| v.min(m))
    }
}

/// The range of a metric of the sweep and comparison tables: the return may be negative,
/// shares of decisions and of orders lie in 0-100 %, everything else is a non-negative count
/// or amount (energy used per drone can pass 100 % of one battery after recharging).
pub fn metric_range(metric: &str) -> ValueRange {
    match metric {
        "episode_return" => ValueRange::ANY,
        "battery_pct" | "battery_std_pct" => ValueRange::NON_NEGATIVE,
        m if m.ends_with("_pct") => ValueRange::PERCENT,
        _ => ValueRange::NON_NEGATIVE,
    }
}

/// One point of a line, with the half-width of its band (none: no band there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinePoint {
    /// x value.
    pub x: f64,
    /// y value.
    pub y: f64,
    /// Half-width of the shaded band around `y` (the 95 % confidence half-width).
    pub band: Option<f64>,
}

/// One line.
#[derive(Clone, Debug, PartialEq)]
pub struct LineSeries {
    /// Legend entry (`None`: not in the legend).
    pub label: Option<String>,
    /// Colour.
    pub colour: Rgb,
    /// Stroke width, pixels.
    pub width: u32,
    /// Opacity of the line, 0 to 1 (bands are drawn at a fifth of it).
    pub opacity: f64,
    /// Draw a marker at each point.
    pub markers: bool,
    /// Marker shape and dash pattern: one per policy ([`policy_style`]) or per channel, so
    /// that lines that coincide stay distinguishable.
    pub style: usize,
    /// Points in x order.
    pub points: Vec<LinePoint>,
}

/// A line chart.
#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// x axis label, with unit.
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// x scale.
    pub x_scale: XScale,
    /// Where the ticks of a logarithmic x axis go (`None`: chosen by plotters, which puts
    /// them at powers of ten only). Linear axes choose their own.
    pub log_ticks: Option<Vec<f64>>,
    /// Lines, drawn in order (the last on top).
    pub series: Vec<LineSeries>,
    /// The values y can take; bands are cut there.
    pub y_range: ValueRange,
}

/// One bar: its height and the half-width of its error bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bar {
    /// Height.
    pub value: f64,
    /// Half-width of the error bar (the 95 % confidence half-width).
    pub ci: Option<f64>,
}

/// One series of bars, one value per group (`None`: no bar in that group, and no slot).
#[derive(Clone, Debug, PartialEq)]
pub struct BarSeries {
    /// Legend entry (`None`: not in the legend).
    pub label: Option<String>,
    /// Colour.
    pub colour: Rgb,
    /// Bars by group.
    pub values: Vec<Option<Bar>>,
}

/// A grouped bar chart: the groups along x, within each group one bar per series that has a
/// value there.
#[derive(Clone, Debug, PartialEq)]
pub struct BarChart {
    /// Title above the plot.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// Group names, in x order.
    pub groups: Vec<String>,
    /// Series, in slot order within a group.
    pub series: Vec<BarSeries>,
    /// The values a bar can take; error bars are cut there.
    pub y_range: ValueRange,
}

/// Any chart.
#[derive(Clone, Debug, PartialEq)]
pub enum Chart {
    /// Lines (with bands).
    Line(LineChart),
    /// Bars (with error bars).
    Bar(BarChart),
}

/// A named chart: the files are `<name>.svg` and `<name>.png`.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File stem (letters, digits, `.`, `_`, `-`, `=`).
    pub name: String,
    /// What it shows.
    pub chart: Chart,
}

impl Figure {
    /// A figure whose name is made safe for a file name.
    pub fn new(name: &str, chart: Chart) -> Figure {
        Figure {
            name: file_stem(name),
            chart,
        }
    }
}

/// A file stem from a figure name: `%` becomes `pct`, every other character that is not a
/// letter, a digit, `.`, `-` or `=` becomes `_`, and runs of `_` shrink to one
/// (`duplicate_visit=20 %` gives `duplicate_visit=20_pct`).
pub fn file_stem(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        let piece = if c == '%' {
            "pct".to_string()
        } else if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '=') {
            c.to_string()
        } else {
            "_".to_string()
        };
        if piece == "_" && out.ends_with('_') {
            continue;
        }
        if piece == "pct" && !out.is_empty() && !out.ends_with(['_', '=', '-']) {
            out.push('_');
        }
        out.push_str(&piece);
    }
    out.trim_end_matches('_').to_string()
}

/// The unit of a metric, from its name: `_pct` → %, `_km` → km, `_s` → s, `kwh` → kWh.
pub fn unit(metric: &str) -> Option<&'static str> {
    if metric.contains("kwh") {
        Some("kWh")
    } else if metric.ends_with("_pct") {
        Some("%")
    } else if metric.ends_with("_km") {
        Some("km")
    } else if metric.ends_with("_m") {
        Some("m")
    } else if metric.ends_with("_s") {
        Some("s")
    } else {
        None
    }
}

/// A readable axis label for a metric, with its unit in brackets.
pub fn metric_label(metric: &str) -> String {
    let known = match metric {
        "success_pct" => Some("delivery success [%]"),
        "delivered" => Some("packages delivered [per episode]"),
        "distance_km" => Some("distance flown [km per episode]"),
        "closed_distance_km" => Some("closed-trip distance [km per episode]"),
        "battery_pct" => Some("energy used per drone [% of one battery capacity]"),
        "battery_std_pct" => Some("spread of energy use over drones [% of capacity]"),
        "kwh_per_delivery" => Some("energy per delivered package [kWh]"),
        "min_soc_pct" => Some("lowest state of charge [%]"),
        "makespan_s" => Some("makespan [s]"),
        "lost_drones" => Some("drones lost [per episode]"),
        "duplicate_visits" => Some("duplicate visits [per episode]"),
        "decisions" => Some("decisions [per episode]"),
        "hallucination_pct" => Some("hallucinations [% of decisions]"),
        "override_pct" => Some("overrides [% of decisions]"),
        "executed_safety_violations" => {
            Some("executed safety violations, the shield's view [per episode]")
        }
        "safety_total" => Some("executed safety violations, engine's ledger [per episode]"),
        "episode_return" => Some("return [per episode]"),
        "episode_cost" => Some("soft cost [per episode]"),
        _ => None,
    };
    if let Some(k) = known {
        return k.to_string();
    }
    if let Some(kind) = metric.strip_prefix("safety_") {
        return format!("{}, engine's ledger [per episode]", kind.replace('_', " "));
    }
    if let Some(c) = metric
        .strip_prefix("hallucination_")
        .and_then(|m| m.strip_suffix("_pct"))
    {
        return format!("{} hallucinations [% of decisions]", c.replace('_', " "));
    }
    let stem = ["_pct", "_km", "_m", "_s"]
        .iter()
        .find_map(|s| metric.strip_suffix(s))
        .unwrap_or(metric);
    let words = stem.replace('_', " ");
    match unit(metric) {
        Some(u) => format!("{words} [{u}]"),
        None => words,
    }
}

/// A readable label for a sweep axis.
pub fn axis_label(path: &str) -> String {
    match path {
        "fleet.size" => "fleet size [drones]".into(),
        "customers.generate.count" | "customers.count" => "customers".into(),
        "chargers.count" => "chargers".into(),
        _ => path.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_and_labels_come_from_the_metric_name() {
        assert_eq!(unit("success_pct"), Some("%"));
        assert_eq!(unit("distance_km"), Some("km"));
        assert_eq!(unit("makespan_s"), Some("s"));
        assert_eq!(unit("kwh_per_delivery"), Some("kWh"));
        assert_eq!(unit("delivered"), None);
        assert_eq!(
            metric_label("hallucination_duplicate_visit_pct"),
            "duplicate visit hallucinations [% of decisions]"
        );
        assert_eq!(metric_label("mystery_time_s"), "mystery time [s]");
        assert_eq!(file_stem("a b/c=1"), "a_b_c=1");
        assert_eq!(
            file_stem("battery_pct--policy.hallucination.duplicate_visit=20 %"),
            "battery_pct--policy.hallucination.duplicate_visit=20_pct"
        );
        assert_eq!(
            metric_label("safety_no_fly_entries"),
            "no fly entries, engine's ledger [per episode]"
        );
        assert!(metric_label("distance_km").contains("per episode"));
    }
}
