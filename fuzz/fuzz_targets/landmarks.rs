//! The landmark and bearing readers, and the modelling of what they accept when it is small.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("semmap-fuzz-landmarks-{}.csv", std::process::id()));
    std::fs::write(&path, data).unwrap();
    if let Ok(lms) = semmap::landmarks::read(&path) {
        if lms.len() <= 64 {
            let _ = semmap::landmarks::model(&lms, &semmap::landmarks::LandmarkParams::default());
        }
    }
    let _ = semmap::landmarks::read_observations(&path);
});
