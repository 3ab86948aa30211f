//! The map loader: a YAML (its first part, up to a NUL byte) naming an image (the rest),
//! both read from files as `semmap` reads them.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("semmap-fuzz-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (yaml, image) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &b""[..]),
    };
    std::fs::write(dir.join("map.yaml"), yaml).unwrap();
    std::fs::write(dir.join("map.pgm"), image).unwrap();
    let _ = semmap::grid::load_map(&dir.join("map.yaml"), None);
    let _ = semmap::grid::load_map(&dir.join("map.pgm"), Some(&semmap::grid::LoadOptions::default()));
});
