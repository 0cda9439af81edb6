//! Fuzz target `scn_parse`: see `safegpt_lab::fuzzing::scn_parse` for what it feeds and checks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| safegpt_lab::fuzzing::scn_parse(data));
