//! The decomposition JSON reader and the facts made of what it accepts (`semmap facts`).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(doc) = semmap::products::DecompositionDoc::from_json(text) {
            let _ = semmap::facts::document_facts(&doc, "https://example.org/m/");
        }
    }
});
