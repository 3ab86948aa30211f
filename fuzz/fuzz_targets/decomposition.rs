//! libFuzzer's entry to `targets::decomposition` (fuzz/targets.rs says what it exercises).
#![no_main]
// each target binary calls one of the shared functions
#[allow(dead_code)]
#[path = "../targets.rs"]
mod targets;

libfuzzer_sys::fuzz_target!(|data: &[u8]| targets::decomposition(data));
