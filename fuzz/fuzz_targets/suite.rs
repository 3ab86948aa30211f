//! The regression-suite reader (`semmap test`): a TOML file whose cases name files that are
//! not there, so that a case fails fast instead of running a pipeline.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("semmap-fuzz-suite-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("suite.toml");
    std::fs::write(&path, data).unwrap();
    let text = String::from_utf8_lossy(data);
    // a suite that asks to synthesise a map would run the whole pipeline: read only
    if !text.contains("synth") {
        let _ = semmap::suite::run_suite(&path, false, &mut |_| {});
    }
});
