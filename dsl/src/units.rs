//! Units of measure: each unit a user may write, its dimension and its factor to SI.
//!
//! Units are looked up whole (`m/s`, `kg/m^3`, `/min`) rather than parsed algebraically: the
//! table is small and an unknown unit gets a precise "did you mean" instead of an algebra
//! error. Angles are a dimension of their own so that `rad/s` and a bare rate `/s` cannot be
//! mixed up.

/// Exponents of length, mass, time and angle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dim {
    /// Length exponent (metre).
    pub l: i8,
    /// Mass exponent (kilogram).
    pub m: i8,
    /// Time exponent (second).
    pub t: i8,
    /// Angle exponent (radian).
    pub a: i8,
    /// Whether this is a fraction written in percent (dimensionless but explicit).
    pub percent: bool,
}

const fn dim(l: i8, m: i8, t: i8, a: i8) -> Dim {
    Dim {
        l,
        m,
        t,
        a,
        percent: false,
    }
}

/// Length, m.
pub const LENGTH: Dim = dim(1, 0, 0, 0);
/// Area, m².
pub const AREA: Dim = dim(2, 0, 0, 0);
/// Speed, m/s.
pub const SPEED: Dim = dim(1, 0, -1, 0);
/// Time, s.
pub const TIME: Dim = dim(0, 0, 1, 0);
/// Rate (events per time), 1/s.
pub const RATE: Dim = dim(0, 0, -1, 0);
/// Power, W.
pub const POWER: Dim = dim(2, 1, -3, 0);
/// Energy, J.
pub const ENERGY: Dim = dim(2, 1, -2, 0);
/// Mass, kg.
pub const MASS: Dim = dim(0, 1, 0, 0);
/// Force, N.
pub const FORCE: Dim = dim(1, 1, -2, 0);
/// Density, kg/m³.
pub const DENSITY: Dim = dim(-3, 1, 0, 0);
/// Angular velocity, rad/s.
pub const ANGULAR_VELOCITY: Dim = dim(0, 0, -1, 1);
/// A fraction written in percent.
pub const FRACTION: Dim = Dim {
    l: 0,
    m: 0,
    t: 0,
    a: 0,
    percent: true,
};

/// A unit the language knows.
#[derive(Clone, Copy, Debug)]
pub struct Unit {
    /// The symbol as written.
    pub symbol: &'static str,
    /// What it measures.
    pub dim: Dim,
    /// Multiply by this to get SI.
    pub to_si: f64,
}

const fn u(symbol: &'static str, dim: Dim, to_si: f64) -> Unit {
    Unit { symbol, dim, to_si }
}

/// Every unit, grouped by dimension.
pub const UNITS: &[Unit] = &[
    u("m", LENGTH, 1.0),
    u("km", LENGTH, 1000.0),
    u("cm", LENGTH, 0.01),
    u("mm", LENGTH, 0.001),
    u("m^2", AREA, 1.0),
    u("cm^2", AREA, 1e-4),
    u("km^2", AREA, 1e6),
    u("m/s", SPEED, 1.0),
    u("km/h", SPEED, 1.0 / 3.6),
    u("s", TIME, 1.0),
    u("ms", TIME, 0.001),
    u("min", TIME, 60.0),
    u("h", TIME, 3600.0),
    u("/s", RATE, 1.0),
    u("/min", RATE, 1.0 / 60.0),
    u("/h", RATE, 1.0 / 3600.0),
    u("W", POWER, 1.0),
    u("kW", POWER, 1e3),
    u("MW", POWER, 1e6),
    u("J", ENERGY, 1.0),
    u("kJ", ENERGY, 1e3),
    u("MJ", ENERGY, 1e6),
    u("Wh", ENERGY, 3600.0),
    u("kWh", ENERGY, 3.6e6),
    u("MWh", ENERGY, 3.6e9),
    u("kg", MASS, 1.0),
    u("g", MASS, 0.001),
    u("N", FORCE, 1.0),
    u("kN", FORCE, 1e3),
    u("kg/m^3", DENSITY, 1.0),
    u("rad/s", ANGULAR_VELOCITY, 1.0),
    u("rpm", ANGULAR_VELOCITY, std::f64::consts::PI / 30.0),
    u("%", FRACTION, 0.01),
];

/// The unit with this exact symbol.
pub fn lookup(symbol: &str) -> Option<&'static Unit> {
    // Length first: this runs for every quantity of a 10,000-customer list.
    UNITS
        .iter()
        .find(|u| u.symbol.len() == symbol.len() && u.symbol == symbol)
}

/// The closest known symbol to an unknown one: a case-insensitive match first, then the
/// nearest by edit distance (at most 2 edits).
pub fn suggest(symbol: &str) -> Option<&'static str> {
    if let Some(u) = UNITS.iter().find(|u| u.symbol.eq_ignore_ascii_case(symbol)) {
        return Some(u.symbol);
    }
    crate::suggest::closest(symbol, UNITS.iter().map(|u| u.symbol))
}

/// The name of a dimension, for messages ("a speed").
pub fn dim_name(d: Dim) -> &'static str {
    match d {
        LENGTH => "length",
        AREA => "area",
        SPEED => "speed",
        TIME => "duration",
        RATE => "rate",
        POWER => "power",
        ENERGY => "energy",
        MASS => "mass",
        FORCE => "force",
        DENSITY => "density",
        ANGULAR_VELOCITY => "angular velocity",
        FRACTION => "fraction",
        _ => "quantity",
    }
}

/// The symbols accepted for a dimension, comma-separated with backticks.
pub fn symbols_for(d: Dim) -> String {
    UNITS
        .iter()
        .filter(|u| u.dim == d)
        .map(|u| format!("`{}`", u.symbol))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The first (canonical) symbol for a dimension.
pub fn canonical_symbol(d: Dim) -> &'static str {
    UNITS
        .iter()
        .find(|u| u.dim == d)
        .map(|u| u.symbol)
        .unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_to_si() {
        assert_eq!(lookup("kWh").map(|u| u.to_si), Some(3.6e6));
        assert!((lookup("km/h").map(|u| u.to_si).unwrap_or(0.0) * 36.0 - 10.0).abs() < 1e-12);
        assert_eq!(lookup("kWh").map(|u| u.dim), Some(ENERGY));
        assert_eq!(lookup("kwh").map(|u| u.symbol), None);
    }

    #[test]
    fn suggestions() {
        assert_eq!(suggest("kwh"), Some("kWh"));
        assert_eq!(suggest("mps"), Some("m/s"));
        assert_eq!(suggest("furlong"), None);
        assert_eq!(suggest("mins"), Some("min"));
    }

    #[test]
    fn symbols_are_unique_and_named() {
        for (i, a) in UNITS.iter().enumerate() {
            assert!(
                UNITS[i + 1..].iter().all(|b| b.symbol != a.symbol),
                "{}",
                a.symbol
            );
            assert_ne!(dim_name(a.dim), "quantity", "{}", a.symbol);
        }
    }
}
