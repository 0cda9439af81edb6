//! Fuzz target `llm_reply`: see `safegpt::fuzzing::llm_reply` for what it feeds and checks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| safegpt::fuzzing::llm_reply(data));
