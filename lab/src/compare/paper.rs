//! The paper's own figures (its Tables II-V), printed beside ours by `compare` so that a reader
//! never has to look them up. The paper reports one GPT-only and one SafeGPT result, without
//! intervals or seeds.

/// One of the paper's methods and its reported figures.
pub struct PaperMethod {
    /// The method as the paper names it.
    pub name: &'static str,
    /// Delivery success rate, percent (Table II).
    pub success_pct: f64,
    /// Battery consumption of drones 1-10, percent of capacity (Table III).
    pub battery_by_drone: [f64; 10],
    /// Mean and standard deviation of the battery consumption, percent (Table IV).
    pub battery_mean_std: (f64, f64),
}

/// GPT-only and SafeGPT as the paper reports them.
pub const METHODS: [PaperMethod; 2] = [
    PaperMethod {
        name: "GPT-only",
        success_pct: 98.0,
        battery_by_drone: [90.0, 85.0, 88.0, 80.0, 79.0, 70.0, 72.0, 75.0, 65.0, 60.0],
        battery_mean_std: (76.4, 9.4),
    },
    PaperMethod {
        name: "SafeGPT",
        success_pct: 100.0,
        battery_by_drone: [72.0, 68.0, 70.0, 64.0, 63.0, 56.0, 58.0, 60.0, 52.0, 48.0],
        battery_mean_std: (61.1, 7.5),
    },
];

/// The paper's Table V: hallucinations by constraint, percent, keyed by our constraint
/// names. The paper gives one row, for the GPT planner inside SafeGPT; constraints it does
/// not list are absent.
pub const HALLUCINATION_PCT: [(&str, f64); 4] = [
    ("duplicate_visit", 0.64),
    ("battery_unsafe", 0.24),
    ("inefficient_route", 0.08),
    ("sector_imbalance", 0.04),
];

/// The paper's Table V figure for constraint `name`, if it reports one.
pub fn hallucination_pct(name: &str) -> Option<f64> {
    HALLUCINATION_PCT
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_iv_means_are_the_table_iii_rows() {
        for m in &METHODS {
            let mean = m.battery_by_drone.iter().sum::<f64>() / 10.0;
            // The paper rounds its per-drone figures; its means agree to 0.1 point.
            assert!(
                (mean - m.battery_mean_std.0).abs() < 0.15,
                "{}: {mean}",
                m.name
            );
        }
        assert_eq!(hallucination_pct("duplicate_visit"), Some(0.64));
        assert_eq!(hallucination_pct("no_fly"), None);
    }
}
