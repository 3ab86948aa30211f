//! The engine on chains: a label that spreads from face to face reaches the end of a
//! 400-face corridor in one pass (a property path over a temporary graph of steps, not one
//! round per face), with the same result as the round-by-round fixpoint.

use semmap::document::DecompositionDoc;
use semmap::facts::{decomposition_facts, store_of};
use semmap::grid::{MapFrame, OccupancyGrid, FREE, OCCUPIED};
use semmap::{decompose, DecompositionParams, Line, Orientations};

fn chain(n: usize) -> (OccupancyGrid, Vec<Line>) {
    // a corridor 5 px high, cut into n cells 4 px wide (the first one 2 px), walls above
    let (w, h) = (2 + 4 * (n - 1), 9);
    let frame = MapFrame { resolution: 0.1, origin: [0.0; 3], width: w, height: h };
    let mut cells = vec![FREE; w * h];
    for c in 0..w {
        for r in 0..2 {
            cells[r * w + c] = OCCUPIED;
            cells[(h - 1 - r) * w + c] = OCCUPIED;
        }
    }
    let mut lines = vec![Line { theta: 0.0, rho: 2.0, importance: 1.0, width: 1.0, orientation: 0 }];
    lines.push(Line { theta: 0.0, rho: 7.0, importance: 1.0, width: 1.0, orientation: 0 });
    for k in 0..n - 1 {
        let x = 2.0 + 4.0 * k as f64;
        lines.push(Line { theta: -std::f64::consts::FRAC_PI_2, rho: x, importance: 1.0, width: 1.0, orientation: 1 });
    }
    (OccupancyGrid::new(frame, cells), lines)
}

fn labelled(rules: &str, n: usize) -> (usize, Vec<semmap::rules::RuleRun>) {
    labelled_marking(rules, n, None)
}

/// As [`labelled`], the face whose centroid is nearest `mark` (metres along the chain)
/// given the fact `ex:stop true`.
fn labelled_marking(rules: &str, n: usize, mark: Option<f64>) -> (usize, Vec<semmap::rules::RuleRun>) {
    let (g, lines) = chain(n);
    let d = decompose(&g, &lines, &DecompositionParams { clip_to_known: false, ..Default::default() });
    let o = Orientations { angles: vec![], strengths: vec![], histogram: vec![], smoothed: vec![] };
    let base = "https://example.org/chain/";
    let doc = DecompositionDoc::new(&d, &o, &[], &semmap::Params::default());
    let store = store_of(&decomposition_facts(&doc, base)).unwrap();
    if let Some(x) = mark {
        let f = doc
            .faces
            .iter()
            .filter(|f| f.open)
            .min_by(|a, b| (a.centroid[0] - x).abs().total_cmp(&(b.centroid[0] - x).abs()))
            .unwrap();
        store
            .update(&format!(
                "PREFIX ex: <https://example.org/vocab#> INSERT DATA {{ <{base}face/{}> ex:stop true }}",
                f.id
            ))
            .unwrap();
    }
    let program = semmap::rules::load_str("chain.rules", rules).unwrap();
    let report = semmap::rules::run(&program, &store).unwrap();
    let inf = semmap::rules::read_inferred(&store, &d, &program, base).unwrap();
    let reached = inf.face_label.iter().filter(|l| l.is_some_and(|k| program.labels[k].name == "reached")).count();
    (reached, report.rules)
}

const HEAD: &str = "label reached connects reached; label other connects none;\n";

#[test]
fn a_label_spreads_along_400_faces_in_one_pass() {
    let rules = format!("{HEAD}classify {{ reached when open and area < 0.15; reached when open and any neighbour is reached; otherwise other; }}");
    let (reached, runs) = labelled(&rules, 400);
    assert_eq!(reached, 400, "every cell of the corridor");
    let spread = runs.iter().find(|r| r.title.contains("any neighbour is reached")).unwrap();
    assert_eq!(spread.iterations, 1, "one pass, not one round per face");
    assert_eq!(spread.triples, 399);
}

#[test]
fn one_pass_equals_the_round_by_round_fixpoint() {
    // `or` keeps the clause out of the one-pass form: it runs round by round
    let naive = format!("{HEAD}classify {{ reached when open and area < 0.15; reached when open and (any neighbour is reached or area < 0); otherwise other; }}");
    let fast = format!("{HEAD}classify {{ reached when open and area < 0.15; reached when open and any neighbour is reached; otherwise other; }}");
    let (a, runs) = labelled(&naive, 40);
    let (b, _) = labelled(&fast, 40);
    assert_eq!(a, b);
    let spread = runs.iter().find(|r| r.title.contains("or area")).unwrap();
    assert!(spread.iterations > 10, "{}", spread.iterations);
}

/// A spreading clause's other conditions hold on each face of a step: `no connected
/// neighbour is stop` keeps the label from the faces beside the stop, in one pass as round
/// by round (the one-pass form once left such a condition on the clause's own face
/// variable, unbound there, so that nothing stopped the label).
#[test]
fn a_spreading_clause_keeps_its_local_conditions_on_every_step() {
    let head = format!("prefix ex: <https://example.org/vocab#>\n{HEAD}label stop connects none;\n");
    let start = "reached when open and area < 0.15; stop when has ex:stop;";
    let fast = format!("{head}classify {{ {start} reached when open and no connected neighbour is stop and any connected neighbour is reached; otherwise other; }}");
    let naive = format!("{head}classify {{ {start} reached when open and no connected neighbour is stop and (any connected neighbour is reached or area < 0); otherwise other; }}");
    let (a, runs) = labelled_marking(&fast, 40, Some(8.0));
    let (b, _) = labelled_marking(&naive, 40, Some(8.0));
    assert!(runs.iter().any(|r| r.title.contains("and any connected neighbour is reached") && r.iterations == 1));
    assert_eq!(a, b, "one pass and round by round");
    // the first cell ends at 0.2 m and each is 0.4 m long: the stop at 8 m is the 21st; the
    // label reaches the 19 before the one beside it
    assert_eq!(a, 19);
}

/// A fault in a spreading clause's own conditions is said once, though the one-pass form
/// writes those conditions on each face of a step.
#[test]
fn a_fault_in_a_spreading_clause_is_said_once() {
    let rules = format!("{HEAD}classify {{ reached when open and area < 0.15; reached when open and area < nope and any neighbour is reached; otherwise other; }}");
    let err = semmap::rules::load_str("spread.rules", &rules).unwrap_err().to_string();
    assert_eq!(err.matches("unknown parameter `nope`").count(), 1, "{err}");
}

/// The decomposition of a chain of five cells, its document and a store of its facts.
fn chain_facts() -> (semmap::Decomposition, DecompositionDoc, oxigraph::store::Store) {
    let (g, lines) = chain(5);
    let d = decompose(&g, &lines, &DecompositionParams { clip_to_known: false, ..Default::default() });
    let o = Orientations { angles: vec![], strengths: vec![], histogram: vec![], smoothed: vec![] };
    let doc = DecompositionDoc::new(&d, &o, &[], &semmap::Params::default());
    let store = store_of(&decomposition_facts(&doc, CHAIN_BASE)).unwrap();
    (d, doc, store)
}

const CHAIN_BASE: &str = "https://example.org/chain/";

/// `has PREFIX:PROPERTY` reads any fact about a face: here one added to the facts by hand,
/// as `semmap run --landmarks` adds `sm:insideRack`; in a negation it excludes the face.
#[test]
fn has_reads_a_fact_about_the_face() {
    let (d, doc, store) = chain_facts();
    let base = CHAIN_BASE;
    let marked = doc.faces.iter().find(|f| f.open).unwrap().id;
    store
        .update(&format!(
            "PREFIX ex: <https://example.org/vocab#> INSERT DATA {{ <{base}face/{marked}> ex:marked true }}"
        ))
        .unwrap();
    let rules = format!(
        "prefix ex: <https://example.org/vocab#>\n{HEAD}classify {{ reached when open and has ex:marked; other when open and not has ex:marked; }}"
    );
    let program = semmap::rules::load_str("has.rules", &rules).unwrap();
    semmap::rules::run(&program, &store).unwrap();
    let inf = semmap::rules::read_inferred(&store, &d, &program, base).unwrap();
    let named = |k: Option<usize>| k.map(|k| program.labels[k].name.as_str());
    let open: Vec<usize> = doc.faces.iter().filter(|f| f.open).map(|f| f.id).collect();
    assert!(open.len() >= 5);
    for f in open {
        let want = if f == marked { "reached" } else { "other" };
        assert_eq!(named(inf.face_label[f]), Some(want), "face {f}");
    }
    let bad = format!("{HEAD}classify {{ reached when has nowhere:marked; }}");
    let err = semmap::rules::load_str("bad.rules", &bad).unwrap_err().to_string();
    assert!(err.contains("unknown prefix `nowhere:`") && err.contains("bad.rules:2:"), "{err}");
}

/// `width`, `length` and `exterior` read the face's `sm:width`, `sm:length` and
/// `sm:exteriorFraction`.
#[test]
fn width_length_and_exterior_read_their_facts() {
    let (d, doc, store) = chain_facts();
    let base = CHAIN_BASE;
    let median = |v: &[f64]| {
        let mut sorted = v.to_vec();
        sorted.sort_by(f64::total_cmp);
        sorted[sorted.len() / 2]
    };
    let widths: Vec<f64> = doc.faces.iter().map(|f| (f.area / f.elongation).sqrt()).collect();
    let lengths: Vec<f64> = doc.faces.iter().map(|f| (f.area * f.elongation).sqrt()).collect();
    let (cut, long) = (median(&widths), median(&lengths));
    let rules = format!(
        "{HEAD}label long connects none;\nclassify {{ reached when exterior > 0.5; long when length > {long}; \
         reached when width >= {cut}; otherwise other; }}"
    );
    let program = semmap::rules::load_str("width.rules", &rules).unwrap();
    semmap::rules::run(&program, &store).unwrap();
    let inf = semmap::rules::read_inferred(&store, &d, &program, base).unwrap();
    let mut longs = 0;
    for (f, (w, l)) in widths.iter().zip(&lengths).enumerate() {
        let want = if doc.faces[f].exterior > 0.5 {
            "reached"
        } else if *l > long {
            longs += 1;
            "long"
        } else if *w >= cut - 1e-9 {
            "reached"
        } else {
            "other"
        };
        let got = inf.face_label[f].map(|k| program.labels[k].name.as_str());
        assert_eq!(got, Some(want), "face {f}: width {w}, length {l}, exterior {}", doc.faces[f].exterior);
    }
    assert!(longs > 0 && longs < widths.len(), "{longs} of {} faces are long", widths.len());
}
