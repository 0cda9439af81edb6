//! The formatter: idempotent, meaning-preserving, comment-keeping; on the shipped scenarios
//! and on generated trees.

use proptest::prelude::*;
use safegpt_dsl::ast::*;
use safegpt_dsl::source::Span;
use safegpt_dsl::{format_source, parse_tree, print};
use safegpt_test_support::repo_root;
use std::path::{Path as FsPath, PathBuf};

fn same_tree(a: &str, b: &str) {
    let ta = strip_spans(&parse_tree(a).unwrap());
    let tb = strip_spans(&parse_tree(b).unwrap());
    assert_eq!(ta, tb, "trees differ:\n{a}\n---\n{b}");
}

fn scn_files(dir: &FsPath, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            scn_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "scn") {
            out.push(p);
        }
    }
}

#[test]
fn shipped_scenarios_round_trip() {
    let mut files = Vec::new();
    scn_files(&repo_root().join("scenarios"), &mut files);
    assert!(files.len() >= 8);
    for f in files {
        let src = std::fs::read_to_string(&f).unwrap();
        let once = format_source(&src).unwrap();
        assert_eq!(once, src, "{} is not in canonical form", f.display());
        same_tree(&src, &once);
        assert_eq!(format_source(&once).unwrap(), once);
    }
}

#[test]
fn ugly_input_gets_the_canonical_layout() {
    let src = "# head\nworld{bounds=square(1000m);warehouse=(0m,0m)} # trailing\n\n\n\nfleet { size = 10 ;aircraft=paper_table }\nsweep{seed=1..3;policy=[greedy,safegpt]}\n";
    let out = format_source(src).unwrap();
    let expected = "# head\nworld {\n    bounds = square(1000 m)\n    warehouse = (0 m, 0 m)\n}  # trailing\n\nfleet {\n    size = 10\n    aircraft = paper_table\n}\nsweep {\n    seed = 1..3\n    policy = [greedy, safegpt]\n}\n";
    assert_eq!(out, expected);
    same_tree(src, &out);
    assert_eq!(format_source(&out).unwrap(), out);
}

#[test]
fn geographic_syntax_round_trips() {
    let ugly = "world{origin=latlon( 52.5163 ,13.3777 );bounds=box(latlon(52.51,13.37),latlon(52.52,13.39))\n\
                geojson city=file( \"city.geojson\" ,kind=no_fly,name_key=\"label\" )}\n\
                customers{customer museum=( latlon(52.5185,13.371) ,2 min)}\n";
    let canonical = "world {\n    origin = latlon(52.5163, 13.3777)\n    \
                     bounds = box(latlon(52.51, 13.37), latlon(52.52, 13.39))\n    \
                     geojson city = file(\"city.geojson\", kind = no_fly, name_key = \"label\")\n}\n\
                     customers {\n    customer museum = (latlon(52.5185, 13.371), 2 min)\n}\n";
    let once = format_source(ugly).unwrap();
    assert_eq!(once, canonical);
    same_tree(ugly, &once);
    assert_eq!(format_source(&once).unwrap(), once);
}

#[test]
fn comments_inside_lists_stay_with_their_elements() {
    let src = "customers {\n    list = [ # first ones\n        (1 m, 2 m), # a\n        # b next\n        (3 m, 4 m, 5 min)\n    ]\n    generate { count = 3 # inside\n    }\n}\n";
    let out = format_source(src).unwrap();
    for c in ["# first ones", "# a", "# b next", "# inside"] {
        assert!(out.contains(c), "{c} lost:\n{out}");
    }
    assert!(out.contains("        (1 m, 2 m),  # a\n"), "{out}");
    same_tree(src, &out);
    assert_eq!(format_source(&out).unwrap(), out);
}

#[test]
fn long_lists_break_one_element_per_line() {
    let items: Vec<String> = (0..30).map(|i| format!("({i} m, {i} m)")).collect();
    let src = format!("customers {{ list = [{}] }}\n", items.join(", "));
    let out = format_source(&src).unwrap();
    assert!(out.lines().count() > 30, "{out}");
    assert!(out.lines().all(|l| l.len() <= 100));
    same_tree(&src, &out);
    assert_eq!(format_source(&out).unwrap(), out);
}

// --- generated trees ---

fn sp() -> Span {
    Span::default()
}

fn ident_s() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "alpha", "beta", "gamma", "count", "size", "east", "quad", "x_1", "policy", "list",
    ])
    .prop_map(str::to_string)
}

fn num_s() -> impl Strategy<Value = Num> {
    prop::sample::select(vec![
        "0", "1", "10", "-3", "2.5", "73.762", "1_000", "1e3", "0.001",
    ])
    .prop_map(|t| Num {
        text: t.to_string(),
        value: t.replace('_', "").parse().unwrap(),
    })
}

fn value_s() -> impl Strategy<Value = Value> {
    let unit = prop::sample::select(
        safegpt_dsl::units::UNITS
            .iter()
            .map(|u| u.symbol)
            .collect::<Vec<_>>(),
    );
    let leaf = prop_oneof![
        num_s().prop_map(ValueKind::Number),
        (num_s(), unit).prop_map(|(number, u)| ValueKind::Quantity {
            number,
            unit: u.to_string(),
            unit_span: sp()
        }),
        "[a-z ]{0,8}".prop_map(|s| ValueKind::Str(Str {
            raw: format!("\"{s}\""),
            value: s,
            span: sp()
        })),
        ident_s().prop_map(ValueKind::Ident),
        (1u32..50, num_s()).prop_map(|(n, s)| ValueKind::StepsOf {
            steps: Num {
                text: n.to_string(),
                value: n as f64
            },
            unit: "steps".into(),
            step: Box::new(Value {
                kind: ValueKind::Quantity {
                    number: s,
                    unit: "s".into(),
                    unit_span: sp()
                },
                span: sp()
            }),
        }),
    ]
    .prop_map(|kind| Value { kind, span: sp() });
    leaf.prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(ValueKind::List),
            prop::collection::vec(inner.clone(), 2..4).prop_map(ValueKind::Tuple),
            (
                ident_s(),
                prop::collection::vec((prop::option::of(ident_s()), inner), 0..3)
            )
                .prop_map(|(n, args)| ValueKind::Call {
                    name: Ident {
                        name: n,
                        span: sp()
                    },
                    args: args
                        .into_iter()
                        .map(|(name, value)| Arg {
                            name: name.map(|n| Ident {
                                name: n,
                                span: sp()
                            }),
                            value
                        })
                        .collect(),
                }),
        ]
        .prop_map(|kind| Value { kind, span: sp() })
    })
}

fn id(name: String) -> Ident {
    Ident { name, span: sp() }
}

fn stmt_s() -> impl Strategy<Value = Stmt> {
    let leaf = prop_oneof![
        (ident_s(), value_s()).prop_map(|(k, v)| StmtKind::Assignment {
            key: id(k),
            value: v
        }),
        (ident_s(), ident_s(), value_s()).prop_map(|(k, l, v)| StmtKind::Definition {
            kind: id(k),
            label: id(l),
            value: v
        }),
        (ident_s(), value_s()).prop_map(|(k, v)| StmtKind::Param {
            name: id(k),
            value: v
        }),
        "[a-z/]{1,8}\\.scn".prop_map(|p| StmtKind::Import {
            path: Str {
                raw: format!("\"{p}\""),
                value: p,
                span: sp()
            }
        }),
        (ident_s(), num_s()).prop_map(|(k, n)| StmtKind::Require {
            condition: Condition::Compare {
                lhs: Operand::Path(Path {
                    segments: vec![k, "size".into()],
                    span: sp()
                }),
                op: CmpOp::Ge,
                rhs: Operand::Value(Value {
                    kind: ValueKind::Number(n),
                    span: sp()
                }),
            },
            message: None,
        }),
        prop::collection::vec((ident_s(), value_s()), 0..3).prop_map(|axes| StmtKind::Sweep {
            axes: axes
                .into_iter()
                .map(|(k, v)| Axis {
                    path: Path {
                        segments: vec!["fleet".into(), k],
                        span: sp()
                    },
                    values: v,
                    span: sp()
                })
                .collect(),
        }),
    ]
    .prop_map(|kind| Stmt { kind, span: sp() });
    leaf.prop_recursive(3, 16, 4, |inner| {
        (
            ident_s(),
            prop::option::of(ident_s()),
            prop::collection::vec(inner, 0..4),
        )
            .prop_map(|(k, l, body)| Stmt {
                kind: StmtKind::Block {
                    kind: id(k),
                    label: l.map(id),
                    body,
                },
                span: sp(),
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn generated_trees_print_parse_and_format_stably(stmts in prop::collection::vec(stmt_s(), 0..6)) {
        let file = File { stmts };
        let text = print(&file, "");
        let parsed = parse_tree(&text).map_err(|d| TestCaseError::fail(format!("{}\n{text}", d.render_human())))?;
        prop_assert_eq!(strip_spans(&parsed), file.clone());
        let formatted = format_source(&text).unwrap();
        prop_assert_eq!(&formatted, &text);
        prop_assert_eq!(format_source(&formatted).unwrap(), formatted);
    }
}
