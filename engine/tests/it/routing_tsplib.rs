//! The TSPLIB reader: real instances, their optimal tours, and malformed input.

use safegpt_engine::routing::tsplib::{self, TsplibError};
use safegpt_engine::routing::{SolverOptions, is_permutation, solve_closed, tour_length};
use std::path::PathBuf;

/// The copies kept in the repository (public TSPLIB data).
fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/tsplib")
}

/// The shared originals, next to the repository when it is checked out beside `shared/`.
fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/tsplib")
}

fn read(name: &str) -> String {
    std::fs::read_to_string(data_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

const OPTIMA: [(&str, usize, f64); 5] = [
    ("berlin52", 52, 7542.0),
    ("kroA100", 100, 21282.0),
    ("ch150", 150, 6528.0),
    ("a280", 280, 2579.0),
    ("pcb442", 442, 50778.0),
];

#[test]
fn instances_parse_with_their_dimension() {
    for (name, n, _) in OPTIMA {
        let inst = tsplib::parse(&read(&format!("{name}.tsp"))).unwrap();
        assert_eq!(inst.len(), n, "{name}");
        assert_eq!(inst.name.to_ascii_lowercase(), name.to_ascii_lowercase());
    }
}

#[test]
fn optimal_tours_evaluate_to_the_published_optima() {
    for (name, n, opt) in OPTIMA {
        if name == "a280" {
            continue; // No optimal tour is stored for a280.
        }
        let inst = tsplib::parse(&read(&format!("{name}.tsp"))).unwrap();
        let tour = tsplib::parse_tour(&read(&format!("{name}.opt.tour")), n).unwrap();
        assert!(is_permutation(&tour, n));
        assert_eq!(tour_length(&inst.costs(), &tour, true), opt, "{name}");
    }
}

#[test]
fn repository_copies_match_the_shared_originals_when_present() {
    let shared = shared_dir();
    if !shared.is_dir() {
        eprintln!("{} not found; skipping the comparison", shared.display());
        return;
    }
    for (name, _, _) in OPTIMA {
        for ext in ["tsp", "opt.tour"] {
            let file = format!("{name}.{ext}");
            let Ok(original) = std::fs::read(shared.join(&file)) else {
                continue;
            };
            assert_eq!(
                std::fs::read(data_dir().join(&file)).unwrap(),
                original,
                "{file}"
            );
        }
    }
}

#[test]
fn berlin52_is_solved_close_to_optimal_quickly() {
    let inst = tsplib::parse(&read("berlin52.tsp")).unwrap();
    let costs = inst.costs();
    let local = solve_closed(&costs, &SolverOptions::default());
    assert!(is_permutation(local.order(), 52));
    assert!(local.length() <= 7542.0 * 1.05, "{}", local.length());
    let ils = solve_closed(
        &costs,
        &SolverOptions {
            iterations: Some(3000),
            seed: 1,
            ..SolverOptions::default()
        },
    );
    assert!(ils.length() <= 7542.0 * 1.01, "{}", ils.length());
    assert!(ils.length() >= 7542.0);
}

const HEAD: &str = "NAME : t\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\n";

#[test]
fn malformed_inputs_give_clear_errors() {
    let coords = "NODE_COORD_SECTION\n1 0 0\n2 3 0\n3 0 4\nEOF\n";
    let cases: Vec<(String, TsplibError)> = vec![
        (String::new(), TsplibError::MissingNodeCoordSection),
        (
            "NAME : t\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nEOF\n".into(),
            TsplibError::MissingNodeCoordSection,
        ),
        (
            "EDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n".into(),
            TsplibError::MissingDimension,
        ),
        (
            "DIMENSION : 3\nNODE_COORD_SECTION\n1 0 0\n".into(),
            TsplibError::MissingEdgeWeightType,
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n2 3 0\nEOF\n"),
            TsplibError::DimensionMismatch {
                declared: 3,
                found: 2,
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n2 3 0\n3 0 4\n4 1 1\nEOF\n"),
            TsplibError::DimensionMismatch {
                declared: 3,
                found: 4,
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n2 abc 0\n3 0 4\n"),
            TsplibError::NonNumeric {
                line: 7,
                field: "x",
                found: "abc".into(),
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n2 1 NaN\n3 0 4\n"),
            TsplibError::NonNumeric {
                line: 7,
                field: "y",
                found: "NaN".into(),
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n2 1 inf\n3 0 4\n"),
            TsplibError::NonNumeric {
                line: 7,
                field: "y",
                found: "inf".into(),
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\nx 0 0\n2 1 1\n3 0 4\n"),
            TsplibError::UnexpectedLine {
                line: 6,
                found: "x 0 0".into(),
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1.5 0 0\n2 1 1\n3 0 4\n"),
            TsplibError::NonNumeric {
                line: 6,
                field: "node id",
                found: "1.5".into(),
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0\n2 1 1\n3 0 4\n"),
            TsplibError::MalformedNodeLine {
                line: 6,
                found: "1 0".into(),
            },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n1 1 1\n3 0 4\n"),
            TsplibError::DuplicateNode { line: 7, id: 1 },
        ),
        (
            format!("{HEAD}NODE_COORD_SECTION\n1 0 0\n9 1 1\n3 0 4\n"),
            TsplibError::NodeOutOfRange {
                line: 7,
                id: 9,
                dimension: 3,
            },
        ),
        (
            "NAME : t\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : GEO\n".into(),
            TsplibError::UnsupportedEdgeWeightType {
                line: 4,
                found: "GEO".into(),
            },
        ),
        (
            "TYPE : ATSP\n".into(),
            TsplibError::UnsupportedType {
                line: 1,
                found: "ATSP".into(),
            },
        ),
        (
            "DIMENSION : -4\n".into(),
            TsplibError::BadDimension {
                line: 1,
                found: "-4".into(),
            },
        ),
        (
            "DIMENSION : 0\n".into(),
            TsplibError::BadDimension {
                line: 1,
                found: "0".into(),
            },
        ),
        (
            "DIMENSION : 99999999999999999999999\n".into(),
            TsplibError::BadDimension {
                line: 1,
                found: "99999999999999999999999".into(),
            },
        ),
        (
            "HELLO WORLD\n".into(),
            TsplibError::UnexpectedLine {
                line: 1,
                found: "HELLO WORLD".into(),
            },
        ),
        (
            "12 13 14\n".into(),
            TsplibError::UnexpectedLine {
                line: 1,
                found: "12 13 14".into(),
            },
        ),
    ];
    for (text, expected) in cases {
        let got = tsplib::parse(&text);
        assert_eq!(got.as_ref().err(), Some(&expected), "input:\n{text}");
        // Every message names the problem; line errors name the line.
        let message = expected.to_string();
        if let Some(line) = expected.line() {
            assert!(message.starts_with(&format!("line {line}:")), "{message}");
        }
    }
    // The well-formed variant of the same input parses.
    assert_eq!(tsplib::parse(&format!("{HEAD}{coords}")).unwrap().len(), 3);
}

#[test]
fn huge_dimensions_do_not_allocate_up_front() {
    let text =
        "DIMENSION : 1000000000000\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\nEOF\n";
    assert_eq!(
        tsplib::parse(text),
        Err(TsplibError::DimensionMismatch {
            declared: 1_000_000_000_000,
            found: 1
        })
    );
}

#[test]
fn arbitrary_bytes_never_panic() {
    // A cheap fuzz: mutate a real file byte by byte and truncate it at every length class.
    let base = read("berlin52.tsp");
    let bytes = base.as_bytes();
    let mut s = 7u64;
    for round in 0..400 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut b = bytes.to_vec();
        let at = (s >> 33) as usize % b.len();
        b[at] = (s >> 20) as u8;
        b.truncate(b.len() - (round * 7) % b.len().min(700));
        let text = String::from_utf8_lossy(&b);
        let _ = tsplib::parse(&text);
        let _ = tsplib::parse_tour(&text, 52);
    }
}
