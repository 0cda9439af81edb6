//! The rotary-wing power model of Zeng, Xu and Zhang (IEEE TWC 2019), as used by the paper.
//!
//! Power in forward flight at speed `v` (m/s) is the sum of three terms:
//!
//! - blade profile: `P0 (1 + 3 v² / U_tip²)`
//! - induced: `Pi (sqrt(1 + v⁴ / (4 v0⁴)) - v² / (2 v0²))^½`, computed in the cancellation-free
//!   form `Pi sqrt(1 / (sqrt(1 + x²) + x))` with `x = v² / (2 v0²)`
//! - parasite: `½ d0 ρ s A v³`
//!
//! with `P0 = δ/8 ρ s A Ω³ R³` and `Pi = (1 + k) W^{3/2} / sqrt(2 ρ A)`. At `v = 0` this is the
//! hover power `P0 + Pi`. See `docs/energy.md` for the paper's table and its inconsistencies.

use serde::{Deserialize, Serialize};

/// Joules in one kilowatt-hour.
pub const JOULES_PER_KWH: f64 = 3.6e6;

/// Physical parameters of one rotor system. SI units throughout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RotorParams {
    /// Aircraft weight `W = m g`, newtons (> 0).
    pub weight_n: f64,
    /// Air density `ρ`, kg/m³ (> 0; sea level 1.225).
    pub air_density_kg_m3: f64,
    /// Rotor disc area `A`, m² (> 0).
    pub disc_area_m2: f64,
    /// Rotor solidity `s`, dimensionless (> 0).
    pub solidity: f64,
    /// Blade angular velocity `Ω`, rad/s (> 0).
    pub blade_angular_velocity_rad_s: f64,
    /// Rotor radius `R`, metres (> 0).
    pub rotor_radius_m: f64,
    /// Tip speed of the blade `U_tip`, m/s (> 0). Standard value `Ω R`.
    pub tip_speed_m_s: f64,
    /// Mean rotor-induced velocity in hover `v0`, m/s (> 0). Standard value `sqrt(W / (2 ρ A))`.
    pub induced_velocity_hover_m_s: f64,
    /// Fuselage drag ratio `d0`, dimensionless (>= 0).
    pub fuselage_drag_ratio: f64,
    /// Profile drag coefficient `δ`, dimensionless (>= 0).
    pub profile_drag_coefficient: f64,
    /// Incremental correction factor to induced power `k`, dimensionless (>= 0).
    pub induced_power_correction: f64,
}

/// Power split into the model's three terms, watts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PowerTerms {
    /// Blade profile power, W.
    pub blade_profile_w: f64,
    /// Induced power, W.
    pub induced_w: f64,
    /// Parasite (fuselage drag) power, W.
    pub parasite_w: f64,
}

impl PowerTerms {
    /// The total power, W.
    pub fn total_w(&self) -> f64 {
        self.blade_profile_w + self.induced_w + self.parasite_w
    }
}

impl RotorParams {
    /// The paper's table as printed: its stated derived values `U_tip = 112.776 m/s`,
    /// `v0 = 26.45 m/s`, `d0 = 0.01`, `s = 0.2449`, `A = 6.61 m²`.
    pub fn paper_table() -> RotorParams {
        RotorParams {
            weight_n: 17_799.0,
            air_density_kg_m3: 1.225,
            disc_area_m2: 6.61,
            solidity: 0.2449,
            blade_angular_velocity_rad_s: 78.0,
            rotor_radius_m: 1.45,
            tip_speed_m_s: 112.776,
            induced_velocity_hover_m_s: 26.45,
            fuselage_drag_ratio: 0.01,
            profile_drag_coefficient: 0.045,
            induced_power_correction: 0.052,
        }
    }

    /// The paper's primitives with the derived quantities recomputed by the standard formulas:
    /// `U_tip = Ω R` (113.1 m/s) and `v0 = sqrt(W / (2 ρ A))` (33.15 m/s). The fuselage drag
    /// ratio keeps the table's 0.01 (the reading the pins use; see `docs/energy.md`).
    pub fn derived() -> RotorParams {
        let table = RotorParams::paper_table();
        RotorParams {
            tip_speed_m_s: table.blade_angular_velocity_rad_s * table.rotor_radius_m,
            induced_velocity_hover_m_s: (table.weight_n
                / (2.0 * table.air_density_kg_m3 * table.disc_area_m2))
                .sqrt(),
            ..table
        }
    }

    /// The small quadrotor of Zeng, Xu and Zhang 2019, Table I (20 N, hover about 168.5 W).
    pub fn zeng_quadrotor() -> RotorParams {
        RotorParams {
            weight_n: 20.0,
            air_density_kg_m3: 1.225,
            disc_area_m2: 0.503,
            solidity: 0.05,
            blade_angular_velocity_rad_s: 300.0,
            rotor_radius_m: 0.4,
            tip_speed_m_s: 120.0,
            induced_velocity_hover_m_s: 4.03,
            fuselage_drag_ratio: 0.6,
            profile_drag_coefficient: 0.012,
            induced_power_correction: 0.1,
        }
    }

    /// Blade profile power in hover `P0`, W.
    pub fn blade_profile_hover_w(&self) -> f64 {
        self.profile_drag_coefficient / 8.0
            * self.air_density_kg_m3
            * self.solidity
            * self.disc_area_m2
            * self.blade_angular_velocity_rad_s.powi(3)
            * self.rotor_radius_m.powi(3)
    }

    /// Induced power in hover `Pi`, W.
    pub fn induced_hover_w(&self) -> f64 {
        (1.0 + self.induced_power_correction) * self.weight_n.powf(1.5)
            / (2.0 * self.air_density_kg_m3 * self.disc_area_m2).sqrt()
    }

    /// Hover power `P_h = P0 + Pi`, W.
    pub fn hover_power_w(&self) -> f64 {
        self.blade_profile_hover_w() + self.induced_hover_w()
    }

    /// The three power terms in level forward flight at `speed_m_s` (>= 0), W.
    pub fn power_terms(&self, speed_m_s: f64) -> PowerTerms {
        let v = speed_m_s.max(0.0);
        let v2 = v * v;
        let x = v2 / (2.0 * self.induced_velocity_hover_m_s.powi(2));
        PowerTerms {
            blade_profile_w: self.blade_profile_hover_w()
                * (1.0 + 3.0 * v2 / self.tip_speed_m_s.powi(2)),
            induced_w: self.induced_hover_w() * (1.0 / ((1.0 + x * x).sqrt() + x)).sqrt(),
            parasite_w: 0.5
                * self.fuselage_drag_ratio
                * self.air_density_kg_m3
                * self.solidity
                * self.disc_area_m2
                * v2
                * v,
        }
    }

    /// Total power in level forward flight at `speed_m_s`, W.
    pub fn power_w(&self, speed_m_s: f64) -> f64 {
        self.power_terms(speed_m_s).total_w()
    }

    /// Energy per metre of cruise at `speed_m_s` (> 0), J/m.
    pub fn energy_per_metre_j(&self, speed_m_s: f64) -> f64 {
        self.power_w(speed_m_s) / speed_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    const V: f64 = 73.762;

    #[test]
    fn hover_power_is_636_9_kw_in_both_paper_sets() {
        for p in [RotorParams::paper_table(), RotorParams::derived()] {
            assert!(close(p.blade_profile_hover_w(), 16_137.5, 0.1));
            assert!(close(p.induced_hover_w(), 620_762.4, 0.1));
            assert!(close(p.hover_power_w(), 636_899.9, 0.1));
            assert!(close(p.power_w(0.0), p.hover_power_w(), 1e-6));
        }
    }

    #[test]
    fn paper_table_cruise_pins() {
        let p = RotorParams::paper_table();
        let t = p.power_terms(V);
        assert!(close(t.blade_profile_w, 36_848.0, 0.1), "{t:?}");
        assert!(close(t.induced_w, 220_807.6, 0.1), "{t:?}");
        assert!(close(t.parasite_w, 3_979.2, 0.1), "{t:?}");
        assert!(close(t.total_w(), 261_634.8, 0.1));
        let kwh_per_km = p.energy_per_metre_j(V) * 1000.0 / JOULES_PER_KWH;
        assert!(close(kwh_per_km, 0.985, 0.0005), "{kwh_per_km}");
    }

    #[test]
    fn derived_cruise_pins() {
        let p = RotorParams::derived();
        assert!(close(p.tip_speed_m_s, 113.1, 1e-9));
        assert!(close(p.induced_velocity_hover_m_s, 33.152, 0.001));
        let t = p.power_terms(V);
        assert!(close(t.blade_profile_w, 36_729.5, 0.1), "{t:?}");
        assert!(close(t.induced_w, 273_680.4, 0.1), "{t:?}");
        assert!(close(t.parasite_w, 3_979.2, 0.1), "{t:?}");
        assert!(close(t.total_w(), 314_389.1, 0.1));
        let kwh_per_km = p.energy_per_metre_j(V) * 1000.0 / JOULES_PER_KWH;
        assert!(close(kwh_per_km, 1.184, 0.0005), "{kwh_per_km}");
    }

    #[test]
    fn zeng_table_one_pins() {
        let p = RotorParams::zeng_quadrotor();
        assert!(close(p.blade_profile_hover_w(), 79.86, 0.01));
        assert!(close(p.induced_hover_w(), 88.63, 0.01));
    }

    #[test]
    fn endurance_and_range_of_150_kwh() {
        let cap_j = 150.0 * JOULES_PER_KWH;
        assert!(close(
            cap_j / RotorParams::paper_table().hover_power_w(),
            847.9,
            0.05
        ));
        let range_km = |p: RotorParams| cap_j / p.energy_per_metre_j(V) / 1000.0;
        assert!(close(range_km(RotorParams::paper_table()), 152.24, 0.01));
        assert!(close(range_km(RotorParams::derived()), 126.69, 0.01));
    }
}
