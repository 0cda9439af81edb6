//! The policies' integration tests: the registry against the scenario language, and the
//! learned layer's parameters.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-policies --test it MODULE::`.

mod learned_params;
mod registry;
