//! The scenario language's integration tests: the shipped scenarios and the docs' examples load,
//! the formatter keeps meaning, and random input never panics. The malformed corpus is the
//! root's `scenario_malformed`: its diagnostics name the registry's policies.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-dsl --test it MODULE::`.

mod docs_examples;
mod format;
mod geojson;
mod robustness;
mod scenarios;
mod sectors;
