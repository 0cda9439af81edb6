//! How the synthetic planner answers when it does not hallucinate: the habits of an LLM
//! planner rather than an argmin.

use serde::{Deserialize, Serialize};

/// The stand-in's habits. Every probability is per decision of the tier it belongs to. With
/// [`PlannerStyle::argmin`] the stand-in is the greedy choice plus injected hallucinations
/// (the stand-in of earlier versions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerStyle {
    /// Sampling temperature over plausible answers, dimensionless, in [0, 5]. On-Device: a
    /// listed affordable customer `j` is chosen with weight `exp(-(d_j - d_min) / (T ·
    /// 100 m))`; Global: a sector with spare orders with weight `exp(score / T)`, its score
    /// being spare orders. 0 is the argmin. Default 0.5.
    pub temperature: f64,
    /// Position bias in the listed options, in [0, 1): the `r`-th listed option (from 0) has
    /// its weight multiplied by `(1 - bias)^r`, on top of the temperature. Default 0.2.
    pub position_bias: f64,
    /// Global: probability of repeating this drone's previous sector when it still has spare
    /// orders. Default 0.3.
    pub repeat: f64,
    /// Global: probability of choosing the drone's favourite sector (drone id modulo the
    /// sector count) whenever it has any unclaimed order. Default 0.15.
    pub sector_favouritism: f64,
    /// On-Device: probability of returning to base with packages aboard although an
    /// affordable customer waits. Default 0.03.
    pub premature_return: f64,
    /// Each override of this drone with a given reason that its memory shows multiplies the
    /// rate of that kind of hallucination by this factor, in [0, 1] (1: the memory is not
    /// read). Default 0.5. Showing no memory (`memory = 0`) switches the effect off.
    pub memory_factor: f64,
    /// On-Device: probability of answering `follow_route()` when the prompt offers it (the
    /// fleet plan is on) and no hallucination or early return fires, in [0, 1]. Assumed, not
    /// measured: the prompt asks the model to prefer the route. Default 0.9.
    pub follow_route: f64,
    /// How strongly deadlines weigh, per minute, in [0, 10]: an option due one minute sooner
    /// than the most relaxed one (On-Device: a listed customer; Global: a sector's most urgent
    /// order) has its weight multiplied by `e^urgency`, on top of the temperature and position
    /// bias. Only scenarios with deadlines show due times. Default 0: the stand-in ignores
    /// them, as the draws of earlier versions did.
    pub urgency: f64,
    /// On-Device: the probability per decision of reading the prompt without its marks, as a
    /// small model does, in [0, 1]: it picks among the listed customers as if none were
    /// claimed by another drone (so drones flock to the same customer), and with no customer
    /// listed it names the last delivered one again (and, the next prompt hardly differing,
    /// again: a loop that hovers the battery down). Its rate is lowered by the memory like a
    /// duplicate visit's. Drawn after the fixed draws, only when positive, so at 0 the draws
    /// are those of earlier versions. Default 0.
    pub mark_blindness: f64,
}

impl Default for PlannerStyle {
    fn default() -> Self {
        PlannerStyle {
            temperature: 0.5,
            position_bias: 0.2,
            repeat: 0.3,
            sector_favouritism: 0.15,
            premature_return: 0.03,
            memory_factor: 0.5,
            follow_route: 0.9,
            urgency: 0.0,
            mark_blindness: 0.0,
        }
    }
}

impl PlannerStyle {
    /// No habits: the greedy choice whenever no hallucination fires, and the memory unread.
    pub fn argmin() -> PlannerStyle {
        PlannerStyle {
            temperature: 0.0,
            position_bias: 0.0,
            repeat: 0.0,
            sector_favouritism: 0.0,
            premature_return: 0.0,
            memory_factor: 1.0,
            follow_route: 0.0,
            urgency: 0.0,
            mark_blindness: 0.0,
        }
    }

    /// Each field with its name, its value and its allowed range `(low, high, high_included)`.
    pub fn ranges(&self) -> [(&'static str, f64, f64, f64, bool); 9] {
        [
            ("temperature", self.temperature, 0.0, 5.0, true),
            ("position_bias", self.position_bias, 0.0, 1.0, false),
            ("repeat", self.repeat, 0.0, 1.0, true),
            (
                "sector_favouritism",
                self.sector_favouritism,
                0.0,
                1.0,
                true,
            ),
            ("premature_return", self.premature_return, 0.0, 1.0, true),
            ("memory_factor", self.memory_factor, 0.0, 1.0, true),
            ("follow_route", self.follow_route, 0.0, 1.0, true),
            ("urgency", self.urgency, 0.0, 10.0, true),
            ("mark_blindness", self.mark_blindness, 0.0, 1.0, true),
        ]
    }
}

/// Weight factors for options due in `left_s` seconds (`None`: no deadline): `e^(urgency ·
/// minutes sooner than the latest due)`, all 1 when `urgency` is 0 or nothing is due.
pub(super) fn urgency_factors(urgency: f64, left_s: &[Option<i64>]) -> Vec<f64> {
    let latest = left_s.iter().flatten().max().copied();
    left_s
        .iter()
        .map(|l| match (l, latest) {
            (Some(l), Some(latest)) if urgency > 0.0 => {
                (urgency * (latest - l) as f64 / 60.0).min(700.0).exp()
            }
            _ => 1.0,
        })
        .collect()
}

/// Index drawn from `weights` (non-negative, at least one positive) with the uniform `u` in
/// [0, 1); the last positive index if rounding leaves `u` past the total.
pub(super) fn draw(weights: &[f64], u: f64) -> Option<usize> {
    let total: f64 = weights.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let mut left = u * total;
    let mut last = None;
    for (i, &w) in weights.iter().enumerate() {
        if w <= 0.0 {
            continue;
        }
        if left < w {
            return Some(i);
        }
        left -= w;
        last = Some(i);
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_follow_the_weights() {
        let w = [1.0, 0.0, 3.0];
        assert_eq!(draw(&w, 0.0), Some(0));
        assert_eq!(draw(&w, 0.24), Some(0));
        assert_eq!(draw(&w, 0.26), Some(2));
        assert_eq!(draw(&w, 0.999_999), Some(2));
        assert_eq!(draw(&[0.0, 0.0], 0.5), None);
    }
}
