//! The decomposition as RDF: the vocabulary declares every term the code emits, the facts
//! load into oxigraph and answer SPARQL, and `semmap facts` writes parseable, deterministic
//! files.

mod common;

use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::Term;
use oxigraph::sparql::{QueryResults, SparqlEvaluator};
use semmap::document::DecompositionDoc;
use semmap::facts::{decomposition_facts, store_of};
use semmap::synth::Survey;
use semmap::vocab::SM;
use std::collections::BTreeSet;
use std::process::Command;

const OWL: &str = "http://www.w3.org/2002/07/owl#";
const RDFS: &str = "http://www.w3.org/2000/01/rdf-schema#";
const RDF_TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";

fn vocabulary() -> oxigraph::store::Store {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/ontologies/semmap.ttl");
    let store = oxigraph::store::Store::new().unwrap();
    store.load_from_reader(RdfParser::from_format(RdfFormat::Turtle), std::fs::read(path).unwrap().as_slice()).unwrap();
    store
}

fn select(store: &oxigraph::store::Store, q: &str) -> Vec<Vec<Option<Term>>> {
    let QueryResults::Solutions(sol) =
        SparqlEvaluator::new().parse_query(q).unwrap().on_store(store).execute().unwrap()
    else {
        panic!("not a SELECT")
    };
    let vars: Vec<_> = sol.variables().to_vec();
    sol.map(|s| {
        let s = s.unwrap();
        vars.iter().map(|v| s.get(v).cloned()).collect()
    })
    .collect()
}

fn declared() -> BTreeSet<String> {
    let v = vocabulary();
    let q = format!(
        "SELECT ?t WHERE {{ ?t a ?k . VALUES ?k {{ <{OWL}Class> <{OWL}ObjectProperty> <{OWL}DatatypeProperty> }} FILTER(STRSTARTS(STR(?t), \"{SM}\")) }}"
    );
    select(&v, &q)
        .into_iter()
        .map(|r| r[0].as_ref().unwrap().to_string().trim_matches(['<', '>']).to_string())
        .collect()
}

#[test]
fn every_vocabulary_term_has_a_label_and_a_comment() {
    let v = vocabulary();
    let terms = declared();
    assert!(terms.len() > 40, "{}", terms.len());
    for t in &terms {
        for p in ["label", "comment"] {
            let q = format!("ASK {{ <{t}> <{RDFS}{p}> ?x }}");
            let QueryResults::Boolean(b) =
                SparqlEvaluator::new().parse_query(&q).unwrap().on_store(&v).execute().unwrap()
            else {
                panic!()
            };
            assert!(b, "{t} has no rdfs:{p}");
        }
    }
}

#[test]
fn every_emitted_term_is_declared() {
    // two halls, so that regions and cuts are emitted too, and the place categories
    let p = semmap::synth::WarehouseParams { second_hall_deg: Some(25.0), ..Default::default() };
    let map = semmap::synth::warehouse(&p, 61);
    let (s, d) = common::run(&map);
    let base = "https://example.org/w61/";
    let doc = DecompositionDoc::of(&d, &s, &semmap::Params::default());
    let mut quads = semmap::facts::document_facts(&doc, base);
    let cats = semmap::places::categorise(&map.grid, &semmap::places::PlaceParams::default(), 6).unwrap();
    quads.extend(semmap::facts::category_facts(&cats, &semmap::places::annotate(&d, &cats), base));
    // rack models across the whole map: two lines 0.2 m apart about one face's centroid (a rack)
    // and two 5 m apart about another's, far from the first (an aisle, with a depth of 4 m)
    let xs = doc.faces.iter().flat_map(|f| f.polygon.iter().map(|p| p[0]));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let (a, b) = (
        doc.faces[0].centroid,
        doc.faces.iter().map(|f| f.centroid).find(|c| (c[1] - doc.faces[0].centroid[1]).abs() > 10.0).unwrap(),
    );
    let line = |y: f64| semmap::landmarks::RackModel {
        n: (x1 - x0).ceil() as usize + 1,
        d: 1.0,
        x: x0,
        y,
        theta_rad: 0.0,
        landmarks: Vec::new(),
    };
    let models = [line(a[1] - 0.1), line(a[1] + 0.1), line(b[1] - 2.5), line(b[1] + 2.5)];
    let racks = semmap::facts::rack_model_facts(&models, &doc.faces, Some(4.0), base);
    for t in ["insideRack", "inAisle", "RackModel", "RackOpening"] {
        assert!(racks.iter().any(|q| q.predicate.as_str().ends_with(t) || q.object.to_string().contains(t)), "{t}");
    }
    quads.extend(racks);
    assert!(s.regions.len() == 2, "two regions");
    let terms = declared();
    let mut used = BTreeSet::new();
    for q in &quads {
        used.insert(q.predicate.as_str().to_string());
        if q.predicate.as_str() == RDF_TYPE {
            if let Term::NamedNode(n) = &q.object {
                used.insert(n.as_str().to_string());
            }
        }
    }
    let missing: Vec<_> = used.iter().filter(|u| u.starts_with(SM) && !terms.contains(*u)).collect();
    assert!(missing.is_empty(), "emitted but not declared: {missing:?}");
    assert!(used.contains("http://www.opengis.net/ont/geosparql#asWKT"));
    for t in ["hasCategory", "inRegion", "onRegionCut", "CategoryVote", "beamMean", "meanBeamLength"] {
        assert!(used.contains(&format!("{SM}{t}")), "{t} is emitted");
    }
}

#[test]
fn a_decomposition_read_back_from_its_json_gives_the_same_facts() {
    let p = semmap::synth::WarehouseParams { second_hall_deg: Some(30.0), ..Default::default() };
    let map = semmap::synth::warehouse(&p, 63);
    let (s, d) = common::run(&map);
    let doc = DecompositionDoc::of(&d, &s, &semmap::Params::default());
    let back = DecompositionDoc::from_json(&doc.to_json()).unwrap();
    assert_eq!(back, doc);
    let base = "https://example.org/w63/";
    assert_eq!(semmap::facts::document_facts(&back, base), semmap::facts::document_facts(&doc, base));
    assert!(doc.regions.len() == 2 && doc.edges.iter().any(|e| e.carrier == semmap::document::EdgeCarrier::RegionCut));
    // what the facts say agrees with the decomposition they were made of
    assert_eq!(doc.faces.len(), d.subdivision.faces.len());
    for (f, face) in doc.faces.iter().enumerate() {
        let w = d.frame.to_world(d.face_stats[f].centroid);
        assert!((face.centroid[0] - w[0]).abs() < 1e-6 && (face.centroid[1] - w[1]).abs() < 1e-6);
        assert_eq!(face.edges, d.subdivision.faces[f].edges);
    }
    for (k, l) in doc.links.iter().enumerate() {
        assert_eq!(l.edge, d.link_edge[k]);
        assert_eq!(d.edge_link[l.edge], Some(k));
    }
}

#[test]
fn a_bad_decomposition_json_says_where() {
    let doc = |faces: &str| {
        format!(
            r#"{{"map": {{"width": 10, "height": 10, "resolution": 0.05, "origin": [0, 0, 0]}},
"vertices": [[0, 0], [1, 0], [1, 1]], "edges": [], "faces": [{faces}]}}"#
        )
    };
    let face = |vertices: &str| {
        format!(
            r#"{{"id": 0, "polygon": [[0, 0], [1, 0], [1, 1]], "vertices": {vertices}, "edges": [], "occupancy": 0,
"unknown": 0, "area": 0.5, "pixels": 200, "centroid": [0.6, 0.3], "elongation": 1, "open": true,
"place": "open", "region": 0}}"#
        )
    };
    assert!(DecompositionDoc::from_json(&doc(&face("[0, 1, 2]"))).is_ok());
    let e = DecompositionDoc::from_json(&doc(&face("[0, 1, 7]"))).unwrap_err().to_string();
    assert_eq!(e, "face 0 refers to vertex 7, but there are 3");
    let e = DecompositionDoc::from_json(&doc(&face("[0, 1, 2]").replace("\"place\": \"open\"", "\"place\": \"hall\"")))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("4:") && e.contains("unknown variant `hall`") && !e.contains("at line"), "{e}");
    let e =
        DecompositionDoc::from_json(&doc(&face("[0, 1, 2]").replace("\"area\"", "\"areas\""))).unwrap_err().to_string();
    assert!(e.contains("unknown field `areas`"), "{e}");
}

#[test]
fn facts_answer_sparql() {
    let map = common::warehouse(62, 0.0, Survey::Ideal);
    let (s, d) = common::run(&map);
    let doc = DecompositionDoc::of(&d, &s, &semmap::Params::default());
    let store = store_of(&decomposition_facts(&doc, "https://example.org/w62/")).unwrap();
    let count = |q: &str| -> usize {
        let rows =
            select(&store, &format!("PREFIX sm: <{SM}> PREFIX geo: <http://www.opengis.net/ont/geosparql#> {q}"));
        rows[0][0].as_ref().map(|t| t.to_string().split('"').nth(1).unwrap().parse().unwrap()).unwrap()
    };
    assert_eq!(count("SELECT (COUNT(?f) AS ?n) WHERE { ?f a sm:Face }"), d.subdivision.faces.len());
    assert_eq!(count("SELECT (COUNT(?e) AS ?n) WHERE { ?e a sm:Edge }"), d.subdivision.edges.len());
    assert_eq!(count("SELECT (COUNT(?l) AS ?n) WHERE { ?l a sm:Link }"), d.link_edge.len());
    // every face has a polygon, every edge one or two faces, duality is inverse
    assert_eq!(count("SELECT (COUNT(?f) AS ?n) WHERE { ?f a sm:Face FILTER NOT EXISTS { ?f geo:hasGeometry/geo:asWKT ?w FILTER(CONTAINS(STR(?w), \"POLYGON\")) } }"), 0);
    assert_eq!(count("SELECT (COUNT(?e) AS ?n) WHERE { { SELECT ?e (COUNT(?f) AS ?k) WHERE { ?e a sm:Edge ; sm:separates ?f } GROUP BY ?e } FILTER(?k < 1 || ?k > 2) }"), 0);
    assert_eq!(count("SELECT (COUNT(?f) AS ?n) WHERE { ?f sm:dualNode ?x . ?x sm:dualFace ?g FILTER(?f != ?g) }"), 0);
    assert_eq!(count("SELECT (COUNT(?e) AS ?n) WHERE { ?e sm:dualLink ?l . ?l sm:dualEdge ?g FILTER(?e != ?g) }"), 0);
    // the baseline's junctions are queryable
    let junctions =
        d.places.iter().filter(|p| matches!(p, semmap::Place::TJunction | semmap::Place::XJunction)).count();
    assert_eq!(
        count("SELECT (COUNT(?f) AS ?n) WHERE { ?f sm:templateMatch ?t FILTER(?t IN (\"T\", \"X\")) }"),
        junctions
    );
    let area: f64 = d.face_stats.iter().map(|f| f.area_m2).sum();
    let rows = select(&store, &format!("PREFIX sm: <{SM}> SELECT (SUM(?a) AS ?s) WHERE {{ ?f sm:area ?a }}"));
    let sparql_area: f64 = rows[0][0].as_ref().unwrap().to_string().split('"').nth(1).unwrap().parse().unwrap();
    assert!((sparql_area - area).abs() < 1e-3, "{sparql_area} vs {area}");
}

#[test]
fn facts_command_writes_parseable_deterministic_files() {
    let t = tempfile::tempdir().unwrap();
    let map = t.path().join("wh");
    let exe = env!("CARGO_BIN_EXE_semmap");
    let run = |args: &[&str]| Command::new(exe).args(args).output().unwrap();
    assert!(run(&[
        "synth",
        "warehouse",
        "--preset",
        "classic",
        "--sensor",
        "ideal",
        "--width",
        "30",
        "--length",
        "30",
        "--out",
        map.to_str().unwrap()
    ])
    .status
    .success());
    let yaml = map.join("map.yaml");
    let mut sizes = Vec::new();
    for (name, fmt) in [
        ("a.trig", RdfFormat::TriG),
        ("b.trig", RdfFormat::TriG),
        ("c.ttl", RdfFormat::Turtle),
        ("d.nq", RdfFormat::NQuads),
    ] {
        let out = t.path().join(name);
        let o = run(&["facts", yaml.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        let n = RdfParser::from_format(fmt).for_slice(&bytes).collect::<Result<Vec<_>, _>>().unwrap().len();
        sizes.push(n);
        assert!(
            String::from_utf8_lossy(&bytes).contains("https://w3id.org/semmap/map/wh/"),
            "default base from the folder name"
        );
    }
    assert!(sizes.iter().all(|&n| n == sizes[0] && n > 1000), "{sizes:?}");
    assert_eq!(std::fs::read(t.path().join("a.trig")).unwrap(), std::fs::read(t.path().join("b.trig")).unwrap());
    let o = run(&["facts", yaml.to_str().unwrap(), "--out", t.path().join("x.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        "facts",
        yaml.to_str().unwrap(),
        "--out",
        t.path().join("x.trig").to_str().unwrap(),
        "--base",
        "not an iri",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!t.path().join("x.trig").exists());
    let custom = t.path().join("e.ttl");
    let o = run(&[
        "facts",
        yaml.to_str().unwrap(),
        "--out",
        custom.to_str().unwrap(),
        "--base",
        "https://wms.example/site-7/",
    ]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&std::fs::read(&custom).unwrap()).contains("<https://wms.example/site-7/face/>"));
}
