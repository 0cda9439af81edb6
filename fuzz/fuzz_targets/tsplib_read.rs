//! Fuzz target `tsplib_read`: see `safegpt_lab::fuzzing::tsplib_read` for what it feeds and checks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| safegpt_lab::fuzzing::tsplib_read(data));
