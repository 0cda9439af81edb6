//! A reader for TSPLIB `EUC_2D` instances and `TOUR` files.
//!
//! Only symmetric instances with `EDGE_WEIGHT_TYPE: EUC_2D` and a `NODE_COORD_SECTION` are
//! read. Distances follow TSPLIB: `nint(sqrt(dx² + dy²))`, which the official optima refer to.
//! Malformed input gives a [`TsplibError`] that names the 1-based line; the reader never
//! panics and never allocates more than the input justifies.

use super::costs::{EuclideanCosts, Rounding};

/// A parsed `EUC_2D` instance: node `i` is TSPLIB node `i + 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct TsplibInstance {
    /// The `NAME` field, or empty.
    pub name: String,
    /// x coordinates, in node order.
    pub xs: Vec<f64>,
    /// y coordinates, in node order.
    pub ys: Vec<f64>,
}

impl TsplibInstance {
    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.xs.len()
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// The TSPLIB costs: Euclidean distances rounded to the nearest integer.
    pub fn costs(&self) -> EuclideanCosts {
        EuclideanCosts::new(self.xs.clone(), self.ys.clone(), Rounding::Nint)
            .expect("coordinates were checked to be finite")
    }
}

/// Why a TSPLIB file could not be read. Line numbers are 1-based.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TsplibError {
    /// No `DIMENSION` before the coordinates.
    #[error("missing DIMENSION (it must come before NODE_COORD_SECTION)")]
    MissingDimension,
    /// `DIMENSION` is not a positive integer.
    #[error("line {line}: DIMENSION must be a positive integer, found `{found}`")]
    BadDimension {
        /// The line.
        line: usize,
        /// The value given.
        found: String,
    },
    /// No `EDGE_WEIGHT_TYPE` before the coordinates.
    #[error("missing EDGE_WEIGHT_TYPE (only EUC_2D is supported)")]
    MissingEdgeWeightType,
    /// An edge weight type other than `EUC_2D`.
    #[error("line {line}: unsupported EDGE_WEIGHT_TYPE `{found}` (only EUC_2D is supported)")]
    UnsupportedEdgeWeightType {
        /// The line.
        line: usize,
        /// The value given.
        found: String,
    },
    /// A problem type other than `TSP` (or `TOUR` for tour files).
    #[error("line {line}: unsupported TYPE `{found}`")]
    UnsupportedType {
        /// The line.
        line: usize,
        /// The value given.
        found: String,
    },
    /// The file has no `NODE_COORD_SECTION`.
    #[error("missing NODE_COORD_SECTION")]
    MissingNodeCoordSection,
    /// The file has no `TOUR_SECTION`.
    #[error("missing TOUR_SECTION")]
    MissingTourSection,
    /// A line that is neither `KEY : value`, a section name nor data.
    #[error("line {line}: unexpected `{found}`")]
    UnexpectedLine {
        /// The line.
        line: usize,
        /// Its text.
        found: String,
    },
    /// A coordinate line without exactly three fields.
    #[error("line {line}: expected `<node> <x> <y>`, found `{found}`")]
    MalformedNodeLine {
        /// The line.
        line: usize,
        /// Its text.
        found: String,
    },
    /// A field that should be a number.
    #[error("line {line}: {field} `{found}` is not a finite number")]
    NonNumeric {
        /// The line.
        line: usize,
        /// Which field (`node id`, `x`, `y`, `tour entry`).
        field: &'static str,
        /// The text.
        found: String,
    },
    /// The section's node count differs from `DIMENSION`.
    #[error("DIMENSION is {declared} but NODE_COORD_SECTION lists {found} nodes")]
    DimensionMismatch {
        /// The declared dimension.
        declared: usize,
        /// Nodes found.
        found: usize,
    },
    /// A node id outside `1..=DIMENSION`.
    #[error("line {line}: node {id} is outside 1..={dimension}")]
    NodeOutOfRange {
        /// The line.
        line: usize,
        /// The id.
        id: u64,
        /// The dimension.
        dimension: usize,
    },
    /// A node listed twice.
    #[error("line {line}: node {id} is listed twice")]
    DuplicateNode {
        /// The line.
        line: usize,
        /// The id.
        id: u64,
    },
    /// A tour that does not visit every node exactly once.
    #[error("the tour visits {found} distinct nodes, expected {expected}")]
    IncompleteTour {
        /// Distinct nodes visited.
        found: usize,
        /// Nodes expected.
        expected: usize,
    },
}

impl TsplibError {
    /// The 1-based line the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            TsplibError::BadDimension { line, .. }
            | TsplibError::UnsupportedEdgeWeightType { line, .. }
            | TsplibError::UnsupportedType { line, .. }
            | TsplibError::UnexpectedLine { line, .. }
            | TsplibError::MalformedNodeLine { line, .. }
            | TsplibError::NonNumeric { line, .. }
            | TsplibError::NodeOutOfRange { line, .. }
            | TsplibError::DuplicateNode { line, .. } => Some(*line),
            _ => None,
        }
    }
}

/// A classified line.
enum Line<'a> {
    Blank,
    Eof,
    Section(String),
    Header(String, &'a str),
    Data(&'a str),
}

fn classify(text: &str) -> Line<'_> {
    let t = text.trim();
    if t.is_empty() {
        return Line::Blank;
    }
    if t.eq_ignore_ascii_case("EOF") {
        return Line::Eof;
    }
    let starts_alpha = t.chars().next().is_some_and(|c| c.is_ascii_alphabetic());
    if !starts_alpha {
        return Line::Data(t);
    }
    if let Some((k, v)) = t.split_once(':') {
        return Line::Header(k.trim().to_ascii_uppercase(), v.trim());
    }
    Line::Section(t.to_ascii_uppercase())
}

fn truncate(s: &str) -> String {
    s.chars().take(80).collect()
}

fn number(line: usize, field: &'static str, s: &str) -> Result<f64, TsplibError> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(TsplibError::NonNumeric {
            line,
            field,
            found: truncate(s),
        }),
    }
}

fn node_id(line: usize, field: &'static str, s: &str) -> Result<u64, TsplibError> {
    s.parse::<u64>().map_err(|_| TsplibError::NonNumeric {
        line,
        field,
        found: truncate(s),
    })
}

/// Reads an `EUC_2D` instance from the text of a `.tsp` file.
pub fn parse(text: &str) -> Result<TsplibInstance, TsplibError> {
    let mut name = String::new();
    let mut dimension: Option<usize> = None;
    let mut weight_ok = false;
    let mut nodes: Vec<(usize, u64, f64, f64)> = Vec::new();
    let mut in_coords = false;
    let mut saw_coords = false;
    let mut in_other_section = false;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        match classify(raw) {
            Line::Blank => {}
            Line::Eof => break,
            Line::Header(key, value) => {
                in_coords = false;
                in_other_section = false;
                match key.as_str() {
                    "NAME" => name = value.to_string(),
                    "TYPE" if !value.eq_ignore_ascii_case("TSP") => {
                        return Err(TsplibError::UnsupportedType {
                            line,
                            found: truncate(value),
                        });
                    }
                    "DIMENSION" => match value.parse::<usize>() {
                        Ok(d) if d > 0 => dimension = Some(d),
                        _ => {
                            return Err(TsplibError::BadDimension {
                                line,
                                found: truncate(value),
                            });
                        }
                    },
                    "EDGE_WEIGHT_TYPE" => {
                        if !value.eq_ignore_ascii_case("EUC_2D") {
                            return Err(TsplibError::UnsupportedEdgeWeightType {
                                line,
                                found: truncate(value),
                            });
                        }
                        weight_ok = true;
                    }
                    _ => {}
                }
            }
            Line::Section(s) => {
                in_other_section = false;
                in_coords = false;
                if s == "NODE_COORD_SECTION" {
                    if dimension.is_none() {
                        return Err(TsplibError::MissingDimension);
                    }
                    if !weight_ok {
                        return Err(TsplibError::MissingEdgeWeightType);
                    }
                    in_coords = true;
                    saw_coords = true;
                } else if s.ends_with("_SECTION") {
                    in_other_section = true;
                } else {
                    return Err(TsplibError::UnexpectedLine {
                        line,
                        found: truncate(raw.trim()),
                    });
                }
            }
            Line::Data(d) => {
                if in_other_section {
                    continue;
                }
                if !in_coords {
                    return Err(TsplibError::UnexpectedLine {
                        line,
                        found: truncate(d),
                    });
                }
                let fields: Vec<&str> = d.split_whitespace().collect();
                if fields.len() != 3 {
                    return Err(TsplibError::MalformedNodeLine {
                        line,
                        found: truncate(d),
                    });
                }
                let id = node_id(line, "node id", fields[0])?;
                let x = number(line, "x", fields[1])?;
                let y = number(line, "y", fields[2])?;
                nodes.push((line, id, x, y));
            }
        }
    }
    if !saw_coords {
        return Err(TsplibError::MissingNodeCoordSection);
    }
    let dimension = dimension.ok_or(TsplibError::MissingDimension)?;
    if nodes.len() != dimension {
        return Err(TsplibError::DimensionMismatch {
            declared: dimension,
            found: nodes.len(),
        });
    }
    let mut xs = vec![f64::NAN; dimension];
    let mut ys = vec![f64::NAN; dimension];
    let mut seen = vec![false; dimension];
    for &(line, id, x, y) in &nodes {
        if id == 0 || id > dimension as u64 {
            return Err(TsplibError::NodeOutOfRange {
                line,
                id,
                dimension,
            });
        }
        let k = (id - 1) as usize;
        if seen[k] {
            return Err(TsplibError::DuplicateNode { line, id });
        }
        seen[k] = true;
        xs[k] = x;
        ys[k] = y;
    }
    Ok(TsplibInstance { name, xs, ys })
}

/// Reads a `TOUR` file (1-based ids ending with `-1`) as 0-based nodes, checking that it visits
/// each of `0..dimension` once.
pub fn parse_tour(text: &str, dimension: usize) -> Result<Vec<usize>, TsplibError> {
    let mut in_tour = false;
    let mut saw_tour = false;
    let mut order = Vec::new();
    let mut seen = vec![false; dimension];
    'lines: for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        match classify(raw) {
            Line::Blank => {}
            Line::Eof => break,
            Line::Header(key, value) => {
                in_tour = false;
                if key == "TYPE" && !value.eq_ignore_ascii_case("TOUR") {
                    return Err(TsplibError::UnsupportedType {
                        line,
                        found: truncate(value),
                    });
                }
            }
            Line::Section(s) => {
                in_tour = s == "TOUR_SECTION";
                saw_tour |= in_tour;
            }
            Line::Data(d) => {
                if !in_tour {
                    return Err(TsplibError::UnexpectedLine {
                        line,
                        found: truncate(d),
                    });
                }
                for f in d.split_whitespace() {
                    if f == "-1" {
                        break 'lines;
                    }
                    let id = node_id(line, "tour entry", f)?;
                    if id == 0 || id > dimension as u64 {
                        return Err(TsplibError::NodeOutOfRange {
                            line,
                            id,
                            dimension,
                        });
                    }
                    let k = (id - 1) as usize;
                    if seen[k] {
                        return Err(TsplibError::DuplicateNode { line, id });
                    }
                    seen[k] = true;
                    order.push(k);
                }
            }
        }
    }
    if !saw_tour {
        return Err(TsplibError::MissingTourSection);
    }
    if order.len() != dimension {
        return Err(TsplibError::IncompleteTour {
            found: order.len(),
            expected: dimension,
        });
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::routing::costs::Costs;

    #[test]
    fn reads_a_small_instance() {
        let text = "NAME: tiny\nTYPE : TSP\r\nDIMENSION: 3\nEDGE_WEIGHT_TYPE : EUC_2D\n\
                    NODE_COORD_SECTION\n3 0 4\n1 0 0\n2 3.0e0 0\nEOF\n";
        let inst = parse(text).unwrap();
        assert_eq!(inst.name, "tiny");
        assert_eq!(inst.xs, vec![0.0, 3.0, 0.0]);
        assert_eq!(inst.ys, vec![0.0, 0.0, 4.0]);
        let c = inst.costs();
        assert_eq!(c.cost(1, 2), 5.0);
    }

    #[test]
    fn tour_files_are_checked() {
        let text = "TYPE : TOUR\nDIMENSION : 3\nTOUR_SECTION\n1\n3\n2\n-1\nEOF\n";
        assert_eq!(parse_tour(text, 3).unwrap(), vec![0, 2, 1]);
        assert!(matches!(
            parse_tour("TOUR_SECTION\n1\n1\n-1\n", 2),
            Err(TsplibError::DuplicateNode { line: 3, id: 1 })
        ));
        assert!(matches!(
            parse_tour("TOUR_SECTION\n1\n-1\n", 2),
            Err(TsplibError::IncompleteTour { .. })
        ));
        assert_eq!(
            parse_tour("DIMENSION: 2\n", 2),
            Err(TsplibError::MissingTourSection)
        );
    }
}
