//! Lagrange multipliers of the constrained MDP, one per soft constraint.
//!
//! After each training iteration every multiplier moves by dual ascent on its constraint's
//! mean episode cost `J_c` (over a window of recent episodes) against the budget `d`:
//!
//! ```text
//! λ ← clip(λ + lr · (J_c − d), 0, λ_max)
//! ```
//!
//! or, with the PID option (Stooke, Achiam and Abbeel, ICML 2020), from a proportional term on
//! a smoothed error, a clamped integral and a derivative of the smoothed cost:
//!
//! ```text
//! δ = J_c − d;  I ← max(0, I + Ki·δ);  P ← EMA(δ);  D = max(0, EMA(J_c) − EMA(J_c) k updates ago)
//! λ = clip(Kp·P + I + Kd·D, 0, λ_max)
//! ```

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How the multipliers are updated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum DualUpdate {
    /// Projected gradient ascent with step `lr` per iteration.
    Gradient {
        /// Step size per unit of cost excess.
        lr: f64,
    },
    /// PID Lagrangian.
    Pid {
        /// Proportional gain.
        kp: f64,
        /// Integral gain.
        ki: f64,
        /// Derivative gain.
        kd: f64,
        /// Smoothing factor of the proportional and derivative inputs (0.95 = slow).
        ema: f64,
        /// Updates between the two costs the derivative compares.
        delay: usize,
    },
}

impl DualUpdate {
    /// The PID defaults OmniSafe ships (Kp 0.1, Ki 0.01, Kd 0.01, EMA 0.95, delay 10).
    pub fn pid_default() -> DualUpdate {
        DualUpdate::Pid {
            kp: 0.1,
            ki: 0.01,
            kd: 0.01,
            ema: 0.95,
            delay: 10,
        }
    }
}

/// One multiplier with its update state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Multiplier {
    /// Current value, ≥ 0.
    pub value: f64,
    /// The episode cost budget `d` of this constraint.
    pub budget: f64,
    integral: f64,
    error_ema: f64,
    cost_ema: f64,
    cost_history: VecDeque<f64>,
}

/// The multipliers of every soft constraint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lagrange {
    /// Update rule.
    pub update: DualUpdate,
    /// Upper bound on every multiplier.
    pub max: f64,
    /// One per soft constraint, in the order of [`crate::learned::features::COSTS`].
    pub multipliers: Vec<Multiplier>,
}

impl Lagrange {
    /// Multipliers starting at `init` with budgets `budgets`.
    pub fn new(update: DualUpdate, budgets: &[f64], init: f64, max: f64) -> Lagrange {
        Lagrange {
            update,
            max,
            multipliers: budgets
                .iter()
                .map(|&budget| Multiplier {
                    value: init.clamp(0.0, max),
                    budget,
                    integral: init.clamp(0.0, max),
                    error_ema: 0.0,
                    cost_ema: 0.0,
                    cost_history: VecDeque::new(),
                })
                .collect(),
        }
    }

    /// Current values.
    pub fn values(&self) -> Vec<f64> {
        self.multipliers.iter().map(|m| m.value).collect()
    }

    /// Sum of the current values.
    pub fn sum(&self) -> f64 {
        self.multipliers.iter().map(|m| m.value).sum()
    }

    /// One dual update from the mean episode cost of each constraint.
    pub fn update(&mut self, mean_episode_costs: &[f64]) {
        for (m, &cost) in self.multipliers.iter_mut().zip(mean_episode_costs) {
            let error = cost - m.budget;
            m.value = match self.update {
                DualUpdate::Gradient { lr } => m.value + lr * error,
                DualUpdate::Pid {
                    kp,
                    ki,
                    kd,
                    ema,
                    delay,
                } => {
                    m.integral = (m.integral + ki * error).max(0.0);
                    m.error_ema = ema * m.error_ema + (1.0 - ema) * error;
                    m.cost_ema = ema * m.cost_ema + (1.0 - ema) * cost;
                    m.cost_history.push_back(m.cost_ema);
                    while m.cost_history.len() > delay.max(1) + 1 {
                        m.cost_history.pop_front();
                    }
                    let past = m.cost_history.front().copied().unwrap_or(m.cost_ema);
                    let derivative = (m.cost_ema - past).max(0.0);
                    kp * m.error_ema + m.integral + kd * derivative
                }
            }
            .clamp(0.0, self.max);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_ascent_rises_above_budget_and_falls_to_zero_below() {
        let mut l = Lagrange::new(DualUpdate::Gradient { lr: 0.5 }, &[1.0], 0.0, 10.0);
        l.update(&[3.0]);
        assert_eq!(l.values(), vec![1.0]);
        l.update(&[3.0]);
        assert_eq!(l.values(), vec![2.0]);
        for _ in 0..10 {
            l.update(&[0.0]);
        }
        assert_eq!(l.values(), vec![0.0], "projected onto λ ≥ 0");
        for _ in 0..100 {
            l.update(&[100.0]);
        }
        assert_eq!(l.values(), vec![10.0], "capped at λ_max");
    }

    #[test]
    fn pid_integral_accumulates_and_clamps() {
        let mut l = Lagrange::new(DualUpdate::pid_default(), &[1.0, 1.0], 0.0, 100.0);
        for _ in 0..50 {
            l.update(&[2.0, 0.0]);
        }
        let v = l.values();
        assert!(v[0] > 0.5, "persistent excess raises λ: {v:?}");
        assert_eq!(v[1], 0.0, "never negative");
    }
}
