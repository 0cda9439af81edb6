//! The LLM layer's integration tests: the OpenAI-compatible client against a scripted fake
//! server, the reply parsers against random text, and the deadlines in both tiers' prompts.
//!
//! One binary for the crate, one module per concern; run one with
//! `cargo test -p safegpt-llm --test it MODULE::`.

mod client;
mod deadline_prompts;
mod faults;
mod mark_blindness;
mod parse_fuzz;
mod urgency;
