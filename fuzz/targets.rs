//! What each fuzz target does with one input. Shared by the libFuzzer targets of
//! `fuzz/fuzz_targets` (coverage-guided, nightly) and by `tests/fuzz_smoke.rs`, which runs the
//! same functions on a fixed number of mutations of the seeds (stable, in every CI run).
//!
//! A target returns normally whatever the input; a panic, an abort, a hang or runaway memory
//! is the bug being looked for.

use std::path::PathBuf;
use std::sync::OnceLock;

/// A target: what it does with one input.
pub type Target = fn(&[u8]);

/// The targets by name, as `fuzz/run` and `fuzz/seeds/NAME` name them.
pub const TARGETS: &[(&str, Target)] = &[
    ("rules", rules),
    ("map", map),
    ("landmarks", landmarks),
    ("suite", suite),
    ("decomposition", decomposition),
    ("query", query),
];

/// A folder of this thread's own for the targets that read files (removed by the harness that
/// made it: libFuzzer's processes leave theirs to `fuzz/run`).
pub fn scratch() -> PathBuf {
    thread_local! {
        static DIR: PathBuf = {
            let thread = format!("{:?}", std::thread::current().id()).replace(|c: char| !c.is_ascii_digit(), "");
            let dir = std::env::temp_dir().join(format!("semmap-fuzz-{}-{thread}", std::process::id()));
            std::fs::create_dir_all(&dir).expect("a scratch folder for the fuzz targets");
            dir
        };
    }
    DIR.with(PathBuf::clone)
}

/// The rule language: parser, checks and compiler to SPARQL, on any text.
pub fn rules(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Err(d) = semmap::rules::load_str("fuzz.rules", text) {
            // every diagnostic renders, whatever characters stand before its position
            let _ = d.to_string();
        }
    }
}

/// The map loader: a YAML (its first part, up to a NUL byte) naming an image (the rest),
/// both read from files as `semmap` reads them.
pub fn map(data: &[u8]) {
    let dir = &scratch();
    let (yaml, image) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &b""[..]),
    };
    std::fs::write(dir.join("map.yaml"), yaml).expect("the scratch YAML");
    std::fs::write(dir.join("map.pgm"), image).expect("the scratch image");
    let _ = semmap::grid::load_map(&dir.join("map.yaml"), None);
    let _ = semmap::grid::load_map(&dir.join("map.pgm"), Some(&semmap::grid::LoadOptions::default()));
}

/// The landmark and bearing readers, and the modelling of what they accept when it is small.
pub fn landmarks(data: &[u8]) {
    let path = scratch().join("landmarks.csv");
    std::fs::write(&path, data).expect("the scratch landmark file");
    if let Ok(lms) = semmap::landmarks::read(&path) {
        if lms.len() <= 64 {
            let _ = semmap::landmarks::model(&lms, &semmap::landmarks::LandmarkParams::default());
        }
    }
    let _ = semmap::landmarks::read_observations(&path);
}

/// The regression-suite reader (`semmap test`): a TOML file whose cases name files that are
/// not there, so that a case fails fast instead of running a pipeline.
pub fn suite(data: &[u8]) {
    let path = scratch().join("suite.toml");
    std::fs::write(&path, data).expect("the scratch suite");
    // a suite that asks to synthesise a map would run the whole pipeline: read only
    if !String::from_utf8_lossy(data).contains("synth") {
        let _ = semmap::suite::run_suite(&path, false, &mut |_| {});
    }
}

/// The decomposition JSON reader and the facts made of what it accepts (`semmap facts`).
pub fn decomposition(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(doc) = semmap::document::DecompositionDoc::from_json(text) {
            let _ = semmap::facts::document_facts(&doc, "https://example.org/m/");
        }
    }
}

/// What the SPARQL endpoint does with a request's query: the complexity check, the parser and
/// the evaluation on a small store.
pub fn query(data: &[u8]) {
    use semmap::sparql::{self, GraphSelection, Limits, Output};
    static STORE: OnceLock<oxigraph::store::Store> = OnceLock::new();
    let store = STORE.get_or_init(|| {
        let s = oxigraph::store::Store::new().expect("an in-memory store");
        let data = "@prefix sm: <https://w3id.org/semmap#> . @prefix f: <https://example.org/m/face/> .\n\
                    f:1 a sm:Face ; sm:area 2.5 ; sm:dualNode f:n1 . f:2 a sm:Face ; sm:area 7 .\n\
                    <https://example.org/g> { f:1 sm:hasLabel <https://example.org/r#corridor> }";
        s.load_from_slice(oxigraph::io::RdfFormat::TriG, data.as_bytes()).expect("the fuzz store's data");
        s
    });
    let Ok(text) = std::str::from_utf8(data) else { return };
    let prefixes = [("sm".to_string(), "https://w3id.org/semmap#".to_string())];
    let Ok(q) = sparql::parse(text, &prefixes) else { return };
    let limits = Limits { max_rows: 100, ..Limits::default() };
    let output = match q.form {
        sparql::Form::Graph => Output::Graph(oxigraph::io::RdfFormat::Turtle),
        _ => Output::Table,
    };
    let _ = sparql::evaluate(store, &q, &GraphSelection::default(), output, &prefixes, &limits);
}
