//! The learned layer's integration tests: the actor's and critics' gradients against finite
//! differences, and the override rules.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-shield --test it MODULE::`.

mod gradients;
mod override_rules;
