//! Fuzz target `llm_reply`: see `safegpt_lab::fuzzing::llm_reply` for what it feeds and checks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| safegpt_lab::fuzzing::llm_reply(data));
