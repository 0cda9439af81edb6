//! Simulation time as integer ticks.
//!
//! One tick is one microsecond. Durations computed by the float physics (flight time, hover,
//! charging) are converted to ticks exactly once, when an event is scheduled, by
//! [`SimDuration::from_secs_f64`], which rounds to the nearest tick (ties away from zero) and
//! never returns zero for a strictly positive duration.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::{Add, AddAssign, Sub};

/// Ticks per second: the tick is one microsecond.
pub const TICKS_PER_SECOND: u64 = 1_000_000;

/// An instant of simulated time, in microseconds since the episode start.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct SimTime(pub u64);

/// A span of simulated time, in microseconds.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct SimDuration(pub u64);

impl SimTime {
    /// The episode start.
    pub const ZERO: SimTime = SimTime(0);

    /// This instant in seconds since the start (for reports, never for ordering).
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / TICKS_PER_SECOND as f64
    }

    /// The span from `earlier` to `self`, zero if `earlier` is later.
    pub fn saturating_since(self, earlier: SimTime) -> SimDuration {
        SimDuration(self.0.saturating_sub(earlier.0))
    }
}

impl SimDuration {
    /// No time at all.
    pub const ZERO: SimDuration = SimDuration(0);

    /// Whole seconds.
    pub const fn from_secs(secs: u64) -> SimDuration {
        SimDuration(secs * TICKS_PER_SECOND)
    }

    /// Converts a physical duration in seconds to ticks: the one rounding rule of the engine.
    ///
    /// Rounds to the nearest microsecond; a positive duration is at least one tick, so an event
    /// scheduled after real work always lies strictly in the future. Negative, NaN and zero map
    /// to zero; values beyond the `u64` range saturate.
    pub fn from_secs_f64(secs: f64) -> SimDuration {
        if secs.is_nan() || secs <= 0.0 {
            return SimDuration::ZERO;
        }
        let ticks = (secs * TICKS_PER_SECOND as f64).round();
        if ticks >= u64::MAX as f64 {
            SimDuration(u64::MAX)
        } else {
            SimDuration((ticks as u64).max(1))
        }
    }

    /// The part of this span that `fraction` (clamped to [0, 1]) of it covers, rounded down
    /// to whole ticks: the engine's second rounding rule, for the instant a phase runs out of
    /// battery part-way, so that instant never falls after the true exhaustion.
    pub fn fraction_floor(self, fraction: f64) -> SimDuration {
        let fraction = if fraction.is_nan() {
            0.0
        } else {
            fraction.clamp(0.0, 1.0)
        };
        SimDuration((self.0 as f64 * fraction).floor() as u64)
    }

    /// This span in seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / TICKS_PER_SECOND as f64
    }
}

impl Add<SimDuration> for SimTime {
    type Output = SimTime;
    fn add(self, rhs: SimDuration) -> SimTime {
        SimTime(self.0.saturating_add(rhs.0))
    }
}

impl AddAssign<SimDuration> for SimTime {
    fn add_assign(&mut self, rhs: SimDuration) {
        *self = *self + rhs;
    }
}

impl Sub for SimTime {
    type Output = SimDuration;
    fn sub(self, rhs: SimTime) -> SimDuration {
        self.saturating_since(rhs)
    }
}

impl Add for SimDuration {
    type Output = SimDuration;
    fn add(self, rhs: SimDuration) -> SimDuration {
        SimDuration(self.0.saturating_add(rhs.0))
    }
}

impl fmt::Display for SimTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.6}s", self.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_rule_is_nearest_and_never_zero_for_positive() {
        assert_eq!(SimDuration::from_secs_f64(1.0), SimDuration(1_000_000));
        assert_eq!(SimDuration::from_secs_f64(0.0000004), SimDuration(1));
        assert_eq!(SimDuration::from_secs_f64(0.0000015), SimDuration(2));
        assert_eq!(SimDuration::from_secs_f64(0.0), SimDuration::ZERO);
        assert_eq!(SimDuration::from_secs_f64(-3.0), SimDuration::ZERO);
        assert_eq!(SimDuration::from_secs_f64(f64::NAN), SimDuration::ZERO);
        assert_eq!(SimDuration::from_secs_f64(1e300), SimDuration(u64::MAX));
    }

    #[test]
    fn time_arithmetic_saturates() {
        assert_eq!(SimTime(u64::MAX) + SimDuration(5), SimTime(u64::MAX));
        assert_eq!(SimTime(3) - SimTime(10), SimDuration::ZERO);
    }
}
