//! The rule language: parser, checks and compiler to SPARQL, on any text.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Err(d) = semmap::rules::load_str("fuzz.rules", text) {
            // every diagnostic renders, whatever characters stand before its position
            let _ = d.to_string();
        }
    }
});
