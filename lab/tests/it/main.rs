//! The lab's integration tests: the fuzz corpora replayed on stable Rust, and the
//! comparison's meter.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-lab --test it MODULE::`.

mod fuzz_corpus;
mod meter;
