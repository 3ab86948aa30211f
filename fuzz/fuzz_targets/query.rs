//! What the SPARQL endpoint does with a request's query: the complexity check, the parser and
//! the evaluation on a small store, in every answer format.
#![no_main]
use semmap::sparql::{self, GraphSelection, Limits, Output};
use std::sync::OnceLock;

fn store() -> &'static oxigraph::store::Store {
    static STORE: OnceLock<oxigraph::store::Store> = OnceLock::new();
    STORE.get_or_init(|| {
        let s = oxigraph::store::Store::new().unwrap();
        let data = "@prefix sm: <https://w3id.org/semmap#> . @prefix f: <https://example.org/m/face/> .\n\
                    f:1 a sm:Face ; sm:area 2.5 ; sm:dualNode f:n1 . f:2 a sm:Face ; sm:area 7 .\n\
                    <https://example.org/g> { f:1 sm:hasLabel <https://example.org/r#corridor> }";
        s.load_from_slice(oxigraph::io::RdfFormat::TriG, data.as_bytes()).unwrap();
        s
    })
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let prefixes = [("sm".to_string(), "https://w3id.org/semmap#".to_string())];
    let Ok(q) = sparql::parse(text, &prefixes) else { return };
    let limits = Limits { max_rows: 100, ..Limits::default() };
    let output = match q.form {
        sparql::Form::Graph => Output::Graph(oxigraph::io::RdfFormat::Turtle),
        _ => Output::Table,
    };
    let _ = sparql::evaluate(store(), &q, &GraphSelection::default(), output, &prefixes, &limits);
});
