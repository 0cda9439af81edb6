//! A reader for CVRPLIB instances (`TYPE : CVRP`, `EDGE_WEIGHT_TYPE : EUC_2D`).
//!
//! Reads `DIMENSION`, `CAPACITY`, `NODE_COORD_SECTION`, `DEMAND_SECTION` and `DEPOT_SECTION`
//! (one depot). The depot becomes node 0, the other nodes keep their file order, and costs are
//! TSPLIB's `nint` Euclidean distances, to which the published best-known solutions refer.
//! Malformed input gives a [`CvrplibError`] naming the 1-based line; the reader never panics.

use crate::routing::costs::{EuclideanCosts, Rounding};

/// A parsed instance; node 0 is the depot.
#[derive(Clone, Debug, PartialEq)]
pub struct CvrpInstance {
    /// The `NAME` field, or empty.
    pub name: String,
    /// Vehicle capacity.
    pub capacity: u32,
    /// x coordinates by node.
    pub xs: Vec<f64>,
    /// y coordinates by node.
    pub ys: Vec<f64>,
    /// Demand by node (the depot's is 0).
    pub demands: Vec<u32>,
    /// Each node's id in the file (1-based).
    pub ids: Vec<usize>,
}

impl CvrpInstance {
    /// The instance's costs: Euclidean distances rounded to the nearest integer.
    pub fn costs(&self) -> EuclideanCosts {
        EuclideanCosts::new(self.xs.clone(), self.ys.clone(), Rounding::Nint)
            .expect("coordinates were checked to be finite")
    }
}

/// Why a CVRPLIB file could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CvrplibError {
    /// A required field or section is absent.
    #[error("missing {0}")]
    Missing(&'static str),
    /// A value that is not what the field needs.
    #[error("line {line}: {what}, found `{found}`")]
    Bad {
        /// The 1-based line.
        line: usize,
        /// What was expected.
        what: &'static str,
        /// The text found.
        found: String,
    },
    /// Counts or ids that do not agree.
    #[error("{0}")]
    Inconsistent(String),
}

impl CvrplibError {
    /// The 1-based line the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            CvrplibError::Bad { line, .. } => Some(*line),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Section {
    None,
    Coords,
    Demands,
    Depots,
}

/// Parses a CVRPLIB instance.
pub fn parse(text: &str) -> Result<CvrpInstance, CvrplibError> {
    let mut name = String::new();
    let mut dimension: Option<usize> = None;
    let mut capacity: Option<u32> = None;
    let mut coords: Vec<Option<(f64, f64)>> = Vec::new();
    let mut demands: Vec<Option<u32>> = Vec::new();
    let mut depots: Vec<usize> = Vec::new();
    let mut section = Section::None;
    let bad = |line: usize, what: &'static str, found: &str| CvrplibError::Bad {
        line,
        what,
        found: found.chars().take(80).collect(),
    };
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t = raw.trim();
        if t.is_empty() {
            continue;
        }
        if t.eq_ignore_ascii_case("EOF") {
            break;
        }
        let alpha = t.chars().next().is_some_and(|c| c.is_ascii_alphabetic());
        if alpha {
            if let Some((k, v)) = t.split_once(':') {
                let (k, v) = (k.trim().to_ascii_uppercase(), v.trim());
                section = Section::None;
                match k.as_str() {
                    "NAME" => name = v.to_string(),
                    "TYPE" if !v.eq_ignore_ascii_case("CVRP") => {
                        return Err(bad(line, "TYPE must be CVRP", v));
                    }
                    "EDGE_WEIGHT_TYPE" if !v.eq_ignore_ascii_case("EUC_2D") => {
                        return Err(bad(line, "only EDGE_WEIGHT_TYPE EUC_2D is read", v));
                    }
                    "DIMENSION" => {
                        let d = v
                            .parse::<usize>()
                            .ok()
                            .filter(|&d| (2..=1_000_000).contains(&d))
                            .ok_or_else(|| {
                                bad(line, "DIMENSION must be an integer in 2..=1000000", v)
                            })?;
                        dimension = Some(d);
                        coords = vec![None; d];
                        demands = vec![None; d];
                    }
                    "CAPACITY" => {
                        capacity =
                            Some(v.parse::<u32>().ok().filter(|&c| c > 0).ok_or_else(|| {
                                bad(line, "CAPACITY must be a positive integer", v)
                            })?);
                    }
                    _ => {}
                }
            } else {
                section = match t.to_ascii_uppercase().as_str() {
                    "NODE_COORD_SECTION" => Section::Coords,
                    "DEMAND_SECTION" => Section::Demands,
                    "DEPOT_SECTION" => Section::Depots,
                    _ => return Err(bad(line, "an unknown section", t)),
                };
                if section != Section::Depots && dimension.is_none() {
                    return Err(CvrplibError::Missing("DIMENSION before the sections"));
                }
            }
            continue;
        }
        let fields: Vec<&str> = t.split_whitespace().collect();
        let d = dimension.unwrap_or(0);
        let id = |s: &str| -> Result<usize, CvrplibError> {
            s.parse::<usize>()
                .ok()
                .filter(|&k| (1..=d).contains(&k))
                .ok_or_else(|| bad(line, "a node id in 1..=DIMENSION", s))
        };
        match section {
            Section::Coords => {
                let [k, x, y] = fields[..] else {
                    return Err(bad(line, "`<node> <x> <y>`", t));
                };
                let k = id(k)?;
                let num = |s: &str| {
                    s.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(line, "a finite coordinate", s))
                };
                if coords[k - 1].replace((num(x)?, num(y)?)).is_some() {
                    return Err(bad(line, "each node once", t));
                }
            }
            Section::Demands => {
                let [k, q] = fields[..] else {
                    return Err(bad(line, "`<node> <demand>`", t));
                };
                let k = id(k)?;
                let q = q
                    .parse::<u32>()
                    .map_err(|_| bad(line, "a non-negative integer demand", q))?;
                if demands[k - 1].replace(q).is_some() {
                    return Err(bad(line, "each node once", t));
                }
            }
            Section::Depots => {
                let [k] = fields[..] else {
                    return Err(bad(line, "one depot id per line, ending with -1", t));
                };
                if k == "-1" {
                    section = Section::None;
                } else {
                    depots.push(id(k)?);
                }
            }
            Section::None => return Err(bad(line, "data inside a section", t)),
        }
    }
    let dimension = dimension.ok_or(CvrplibError::Missing("DIMENSION"))?;
    let capacity = capacity.ok_or(CvrplibError::Missing("CAPACITY"))?;
    let depot = match depots[..] {
        [] => 1,
        [d] => d,
        _ => {
            return Err(CvrplibError::Inconsistent(format!(
                "{} depots; only one is supported",
                depots.len()
            )));
        }
    };
    let order: Vec<usize> = std::iter::once(depot)
        .chain((1..=dimension).filter(|&k| k != depot))
        .collect();
    let (mut xs, mut ys, mut qs) = (Vec::new(), Vec::new(), Vec::new());
    for &k in &order {
        let (x, y) = coords[k - 1]
            .ok_or_else(|| CvrplibError::Inconsistent(format!("node {k} has no coordinates")))?;
        let q = demands[k - 1]
            .ok_or_else(|| CvrplibError::Inconsistent(format!("node {k} has no demand")))?;
        if k != depot && q > capacity {
            return Err(CvrplibError::Inconsistent(format!(
                "node {k} demands {q}, more than the capacity {capacity}"
            )));
        }
        xs.push(x);
        ys.push(y);
        qs.push(if k == depot { 0 } else { q });
    }
    Ok(CvrpInstance {
        name,
        capacity,
        xs,
        ys,
        demands: qs,
        ids: order,
    })
}
