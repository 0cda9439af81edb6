//! Fuzz target `geojson_import`: see `safegpt_lab::fuzzing::geojson_import` for what it feeds and checks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| safegpt_lab::fuzzing::geojson_import(data));
