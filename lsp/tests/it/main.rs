//! The language server's integration tests: the protocol driven in memory, and the hover
//! tables against the shipped scenarios.
//!
//! One binary for the crate; run one module with `cargo test -p safegpt-lsp --test it MODULE::`.

mod client;
mod grammar;
mod protocol;
mod tables;
