//! Means, standard deviations and 95 % confidence intervals over seeds.

use serde::Serialize;

/// Two-sided 97.5 % quantiles of Student's t for 1 to 30 degrees of freedom.
const T_975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// The t quantile for a 95 % interval with `df` degrees of freedom (normal beyond 30).
pub fn t_quantile(df: usize) -> f64 {
    match df {
        0 => f64::NAN,
        1..=30 => T_975[df - 1],
        _ => 1.96,
    }
}

/// Mean, sample standard deviation and 95 % confidence half-width of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for one value.
    pub std: f64,
    /// Half-width of the 95 % t interval of the mean; `None` for fewer than two values.
    pub ci95: Option<f64>,
    /// Sample size.
    pub n: usize,
}

impl Estimate {
    /// From a sample (an empty one gives NaN).
    pub fn of(xs: &[f64]) -> Estimate {
        let n = xs.len();
        if n == 0 {
            return Estimate {
                mean: f64::NAN,
                std: f64::NAN,
                ci95: None,
                n,
            };
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let ci95 = (n > 1).then(|| t_quantile(n - 1) * std / (n as f64).sqrt());
        Estimate { mean, std, ci95, n }
    }

    /// `mean ± ci` with `digits` decimals (just the mean when there is no interval).
    pub fn show(&self, digits: usize) -> String {
        match self.ci95 {
            Some(ci) => format!("{:.*} ± {:.*}", digits, self.mean, digits, ci),
            None => format!("{:.*}", digits, self.mean),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_sample() {
        let e = Estimate::of(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(e.mean, 3.0);
        assert!((e.std - 1.5811388).abs() < 1e-6);
        // t(4) = 2.776; 2.776 · 1.58114 / √5 = 1.96293
        assert!((e.ci95.unwrap() - 1.96293).abs() < 1e-4);
        assert_eq!(Estimate::of(&[7.0]).ci95, None);
        assert!(Estimate::of(&[]).mean.is_nan());
    }
}
