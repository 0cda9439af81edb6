//! Static checks of a [`Scenario`], run before any episode.

use super::{Arrivals, Placement, Scenario};
use thiserror::Error;

/// Most customers one episode may have (explicit plus generated, expected Poisson count).
pub const MAX_CUSTOMERS: f64 = 5_000_000.0;
/// Most drones one episode may have.
pub const MAX_DRONES: u64 = 100_000;
/// Most decision steps (duration / step) one episode may span.
pub const MAX_DECISION_STEPS: f64 = 10_000_000.0;

/// A scenario that the simulator cannot or must not run.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ScenarioError {
    /// A number is outside its valid range.
    #[error("{field} = {value} is out of range: {expected}")]
    OutOfRange {
        /// Dotted path of the field, e.g. `aircraft[0].cruise_speed_m_s`.
        field: String,
        /// The value found.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// The scenario references an entity that does not exist.
    #[error("{field} refers to {what} {index}, but there are only {len}")]
    BadReference {
        /// Dotted path of the field.
        field: String,
        /// Kind of entity.
        what: &'static str,
        /// The index given.
        index: usize,
        /// How many exist.
        len: usize,
    },
    /// A geometric requirement fails.
    #[error("{0}")]
    Geometry(String),
    /// The scenario is too large to run on one machine.
    #[error("{what} = {value} exceeds the limit of {limit}")]
    TooLarge {
        /// What is too large.
        what: &'static str,
        /// The requested amount.
        value: f64,
        /// The limit.
        limit: f64,
    },
}

fn check(
    errors: &mut Vec<ScenarioError>,
    field: impl FnOnce() -> String,
    value: f64,
    ok: bool,
    expected: &'static str,
) {
    if !ok || value.is_nan() {
        errors.push(ScenarioError::OutOfRange {
            field: field(),
            value,
            expected,
        });
    }
}

impl Scenario {
    /// Checks every static constraint; returns all problems found, not only the first.
    pub fn validate(&self) -> Result<(), Vec<ScenarioError>> {
        let mut e = Vec::new();
        let w = &self.world;
        let b = &w.bounds;
        check(
            &mut e,
            || "world.bounds.width_m".into(),
            b.width_m(),
            b.width_m() > 0.0 && b.width_m().is_finite(),
            "> 0 and finite",
        );
        check(
            &mut e,
            || "world.bounds.height_m".into(),
            b.height_m(),
            b.height_m() > 0.0 && b.height_m().is_finite(),
            "> 0 and finite",
        );
        if !b.contains(&w.warehouse) {
            e.push(ScenarioError::Geometry(format!(
                "the warehouse at ({}, {}) m lies outside the bounds",
                w.warehouse.x, w.warehouse.y
            )));
        }
        for z in &w.no_fly_zones {
            if z.zone.contains(&w.warehouse) {
                e.push(ScenarioError::Geometry(format!(
                    "the warehouse lies inside no-fly zone `{}`",
                    z.name
                )));
            }
        }
        if w.sectors.is_empty() {
            e.push(ScenarioError::Geometry("the world has no sector".into()));
        }
        for (i, a) in self.aircraft.iter().enumerate() {
            let f = |name: &str| format!("aircraft[{i}].{name}");
            check(
                &mut e,
                || f("cruise_speed_m_s"),
                a.cruise_speed_m_s,
                a.cruise_speed_m_s > 0.0 && a.cruise_speed_m_s < 1000.0,
                "in (0, 1000) m/s",
            );
            check(
                &mut e,
                || f("capacity_packages"),
                a.capacity_packages as f64,
                a.capacity_packages >= 1,
                ">= 1",
            );
            let bt = &a.battery;
            check(
                &mut e,
                || f("battery.capacity_j"),
                bt.capacity_j,
                bt.capacity_j > 0.0 && bt.capacity_j.is_finite(),
                "> 0 and finite",
            );
            check(
                &mut e,
                || f("battery.initial_fraction"),
                bt.initial_fraction,
                bt.initial_fraction > 0.0 && bt.initial_fraction <= 1.0,
                "in (0, 1]",
            );
            check(
                &mut e,
                || f("battery.reserve_fraction"),
                bt.reserve_fraction,
                (0.0..1.0).contains(&bt.reserve_fraction),
                "in [0, 1)",
            );
            check(
                &mut e,
                || f("battery.charge_cap_per_visit_j"),
                bt.charge_cap_per_visit_j,
                bt.charge_cap_per_visit_j > 0.0,
                "> 0",
            );
            let p = &a.phases;
            for (name, v) in [
                ("phases.takeoff_s", p.takeoff_s),
                ("phases.landing_s", p.landing_s),
                ("phases.drop_s", p.drop_s),
            ] {
                check(
                    &mut e,
                    || f(name),
                    v,
                    (0.0..=86_400.0).contains(&v),
                    "in [0, 86400] s",
                );
            }
            let r = &a.rotor;
            for (name, v) in [
                ("rotor.weight_n", r.weight_n),
                ("rotor.air_density_kg_m3", r.air_density_kg_m3),
                ("rotor.disc_area_m2", r.disc_area_m2),
                ("rotor.solidity", r.solidity),
                (
                    "rotor.blade_angular_velocity_rad_s",
                    r.blade_angular_velocity_rad_s,
                ),
                ("rotor.rotor_radius_m", r.rotor_radius_m),
                ("rotor.tip_speed_m_s", r.tip_speed_m_s),
                (
                    "rotor.induced_velocity_hover_m_s",
                    r.induced_velocity_hover_m_s,
                ),
            ] {
                check(
                    &mut e,
                    || f(name),
                    v,
                    v > 0.0 && v.is_finite(),
                    "> 0 and finite",
                );
            }
            for (name, v) in [
                ("rotor.fuselage_drag_ratio", r.fuselage_drag_ratio),
                ("rotor.profile_drag_coefficient", r.profile_drag_coefficient),
                ("rotor.induced_power_correction", r.induced_power_correction),
            ] {
                check(
                    &mut e,
                    || f(name),
                    v,
                    v >= 0.0 && v.is_finite(),
                    ">= 0 and finite",
                );
            }
        }
        if self.fleet.is_empty() {
            e.push(ScenarioError::OutOfRange {
                field: "fleet".into(),
                value: 0.0,
                expected: "at least one group",
            });
        }
        for (i, g) in self.fleet.iter().enumerate() {
            check(
                &mut e,
                || format!("fleet[{i}].count"),
                g.count as f64,
                g.count >= 1,
                ">= 1",
            );
            if g.aircraft >= self.aircraft.len() {
                e.push(ScenarioError::BadReference {
                    field: format!("fleet[{i}].aircraft"),
                    what: "aircraft",
                    index: g.aircraft,
                    len: self.aircraft.len(),
                });
            }
        }
        let drones = self.fleet_size();
        if drones > MAX_DRONES {
            e.push(ScenarioError::TooLarge {
                what: "fleet size",
                value: drones as f64,
                limit: MAX_DRONES as f64,
            });
        }
        check(
            &mut e,
            || "chargers.count".into(),
            self.chargers.count as f64,
            self.chargers.count >= 1,
            ">= 1",
        );
        check(
            &mut e,
            || "chargers.power_w".into(),
            self.chargers.power_w,
            self.chargers.power_w > 0.0 && self.chargers.power_w.is_finite(),
            "> 0 and finite",
        );
        let h = &self.horizon;
        check(
            &mut e,
            || "horizon.step_s".into(),
            h.step_s,
            h.step_s > 0.0 && h.step_s.is_finite(),
            "> 0 and finite",
        );
        check(
            &mut e,
            || "horizon.duration_s".into(),
            h.duration_s,
            h.duration_s > 0.0 && h.duration_s.is_finite(),
            "> 0 and finite",
        );
        if h.step_s > 0.0 && h.duration_s / h.step_s > MAX_DECISION_STEPS {
            e.push(ScenarioError::TooLarge {
                what: "decision steps in the horizon",
                value: h.duration_s / h.step_s,
                limit: MAX_DECISION_STEPS,
            });
        }
        let mut expected_customers = self.customers.explicit.len() as f64;
        for (i, c) in self.customers.explicit.iter().enumerate() {
            if !w.bounds.contains(&c.position) {
                e.push(ScenarioError::Geometry(format!(
                    "customer {i} at ({}, {}) m lies outside the bounds",
                    c.position.x, c.position.y
                )));
            }
            if let Some(z) = w.no_fly_zones.iter().find(|z| z.zone.contains(&c.position)) {
                e.push(ScenarioError::Geometry(format!(
                    "customer {i} lies inside no-fly zone `{}`",
                    z.name
                )));
            }
            check(
                &mut e,
                || format!("customers.explicit[{i}].arrival_s"),
                c.arrival_s,
                c.arrival_s >= 0.0 && c.arrival_s.is_finite(),
                ">= 0 and finite",
            );
        }
        for (i, g) in self.customers.generated.iter().enumerate() {
            let f = |name: &str| format!("customers.generated[{i}].{name}");
            let process_count = match g.arrivals {
                Arrivals::AtStart => {
                    if g.count.is_none() {
                        e.push(ScenarioError::OutOfRange {
                            field: f("count"),
                            value: f64::NAN,
                            expected: "a count (only Poisson arrivals may leave it open)",
                        });
                    }
                    0.0
                }
                Arrivals::Poisson {
                    rate_per_s,
                    start_s,
                    end_s,
                } => {
                    check(
                        &mut e,
                        || f("arrivals.rate_per_s"),
                        rate_per_s,
                        rate_per_s > 0.0 && rate_per_s.is_finite(),
                        "> 0 and finite",
                    );
                    check(
                        &mut e,
                        || f("arrivals.start_s"),
                        start_s,
                        start_s >= 0.0 && start_s.is_finite(),
                        ">= 0 and finite",
                    );
                    check(
                        &mut e,
                        || f("arrivals.end_s"),
                        end_s,
                        end_s > start_s && end_s.is_finite(),
                        "> start and finite",
                    );
                    rate_per_s * (end_s - start_s)
                }
            };
            expected_customers += match g.count {
                Some(n) if process_count > 0.0 => (n as f64).min(process_count * 2.0 + 100.0),
                Some(n) => n as f64,
                None => process_count,
            };
            match &g.placement {
                Placement::Uniform { sector: Some(s) } if *s >= w.sectors.len() => {
                    e.push(ScenarioError::BadReference {
                        field: f("placement.sector"),
                        what: "sector",
                        index: *s,
                        len: w.sectors.len(),
                    });
                }
                Placement::Clustered { centers, sigma_m } => {
                    if centers.is_empty() {
                        e.push(ScenarioError::OutOfRange {
                            field: f("placement.centers"),
                            value: 0.0,
                            expected: "at least one centre",
                        });
                    }
                    check(
                        &mut e,
                        || f("placement.sigma_m"),
                        *sigma_m,
                        *sigma_m > 0.0 && sigma_m.is_finite(),
                        "> 0 and finite",
                    );
                }
                Placement::SectorWeights { weights } => {
                    if weights.len() != w.sectors.len() {
                        e.push(ScenarioError::BadReference {
                            field: f("placement.weights"),
                            what: "weight list of length",
                            index: weights.len(),
                            len: w.sectors.len(),
                        });
                    }
                    let total: f64 = weights.iter().sum();
                    if weights.iter().any(|x| !(*x >= 0.0 && x.is_finite()))
                        || total.is_nan()
                        || total <= 0.0
                    {
                        e.push(ScenarioError::OutOfRange {
                            field: f("placement.weights"),
                            value: total,
                            expected: "non-negative, finite, not all zero",
                        });
                    }
                }
                Placement::Uniform { .. } => {}
            }
        }
        if expected_customers > MAX_CUSTOMERS {
            e.push(ScenarioError::TooLarge {
                what: "customers",
                value: expected_customers,
                limit: MAX_CUSTOMERS,
            });
        }
        if e.is_empty() { Ok(()) } else { Err(e) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_scenario_is_valid() {
        assert_eq!(Scenario::paper().validate(), Ok(()));
    }

    #[test]
    fn absurd_sizes_are_refused() {
        let mut s = Scenario::paper();
        s.customers.generated[0].count = Some(1_000_000_000_000);
        s.horizon.duration_s = 1e9 * s.horizon.step_s;
        let errs = s.validate().unwrap_err();
        assert!(errs.iter().any(|e| matches!(
            e,
            ScenarioError::TooLarge {
                what: "customers",
                ..
            }
        )));
        assert!(errs.iter().any(|e| matches!(
            e,
            ScenarioError::TooLarge {
                what: "decision steps in the horizon",
                ..
            }
        )));
    }

    #[test]
    fn all_errors_are_reported() {
        let mut s = Scenario::paper();
        s.aircraft[0].cruise_speed_m_s = -1.0;
        s.chargers.count = 0;
        s.world.warehouse = crate::geometry::point(900.0, 0.0);
        assert_eq!(s.validate().unwrap_err().len(), 3);
    }
}
