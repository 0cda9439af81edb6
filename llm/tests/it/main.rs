//! The LLM layer's integration tests: the OpenAI-compatible client against a scripted fake
//! server, and the reply parsers against random text.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-llm --test it MODULE::`.

mod client;
mod faults;
mod parse_fuzz;
