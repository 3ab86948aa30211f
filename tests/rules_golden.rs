//! Golden tests of inference: small hand-made decompositions (an X-junction, T-junctions at
//! a wall and at a pallet cell, a corridor between pallet cells, an office with a door) run
//! through both rule files; the inferred triples must equal `tests/golden/<case>.<rules>.nt`,
//! compared as sets of triples (graphs without blank nodes). `SEMMAP_BLESS=1 cargo test --test rules_golden` rewrites
//! the goldens. A parking garage works from a rule file written here, with no Rust change.

use semmap::document::DecompositionDoc;
use semmap::facts::{decomposition_facts, store_of};
use semmap::grid::{MapFrame, OccupancyGrid, FREE, OCCUPIED};
use semmap::vocab::SM;
use semmap::{decompose, DecompositionParams, Line, Orientations};
use std::collections::BTreeSet;

const BASE: &str = "https://example.org/case/";

fn vline(x: f64) -> Line {
    Line {
        theta: std::f64::consts::FRAC_PI_2 - std::f64::consts::PI,
        rho: x,
        importance: 1.0,
        width: 1.0,
        orientation: 0,
    }
}
fn hline(y: f64) -> Line {
    Line { theta: 0.0, rho: y, importance: 1.0, width: 1.0, orientation: 1 }
}

/// A grid of `w` × `h` pixels at 0.2 m/px whose cell at grid-frame pixel (x, y) is occupied
/// where `occupied(x, y)`.
fn grid(w: usize, h: usize, occupied: impl Fn(usize, usize) -> bool) -> OccupancyGrid {
    let frame = MapFrame { resolution: 0.2, origin: [0.0, 0.0, 0.0], width: w, height: h };
    let mut cells = vec![FREE; w * h];
    for r in 0..h {
        for c in 0..w {
            if occupied(c, h - 1 - r) {
                cells[r * w + c] = OCCUPIED;
            }
        }
    }
    OccupancyGrid::new(frame, cells)
}

fn case(name: &str) -> (OccupancyGrid, Vec<Line>) {
    let inside = |v: usize, a: usize, b: usize| v >= a && v < b;
    match name {
        "x_junction" => (
            grid(60, 60, |x, y| !(inside(x, 20, 40) || inside(y, 20, 40))),
            vec![vline(20.0), vline(40.0), hline(20.0), hline(40.0)],
        ),
        "t_junction" => (
            grid(60, 60, |x, y| !(inside(y, 20, 40) || (inside(x, 20, 40) && y < 40))),
            vec![vline(20.0), vline(40.0), hline(20.0), hline(40.0)],
        ),
        "t_wall" => (
            // the same T with a wall, one pixel thick, across the top of its bar
            grid(60, 41, |x, y| y == 40 || !(inside(y, 20, 40) || (inside(x, 20, 40) && y < 40))),
            vec![vline(20.0), vline(40.0), hline(20.0), hline(40.0)],
        ),
        "corridor_pallets" => (
            // a corridor between two blocked rows, cut into 4 m cells by lines
            grid(80, 50, |_, y| !inside(y, 15, 35)),
            vec![vline(20.0), vline(40.0), vline(60.0), hline(15.0), hline(35.0)],
        ),
        "office_door" => (
            // a corridor along the bottom crossed by another, a room above behind a 1-px wall
            // with a door where the cross corridor meets it; walls elsewhere are solid
            grid(60, 60, |x, y| {
                let corridor = inside(y, 8, 16) || (inside(x, 28, 32) && y < 20);
                let wall = y == 20 && !inside(x, 28, 32);
                let room = y >= 21;
                !(corridor || room) || wall
            }),
            vec![hline(8.0), hline(16.0), hline(20.0), hline(21.0), vline(28.0), vline(32.0)],
        ),
        _ => unreachable!(),
    }
}

/// Decomposes a case by its lines, emits its facts and runs `program` on them.
fn run_program(
    name: &str,
    program: &semmap::rules::Program,
) -> (oxigraph::store::Store, semmap::Decomposition, semmap::rules::RunReport) {
    let (g, lines) = case(name);
    let d = decompose(&g, &lines, &DecompositionParams { clip_to_known: false, ..Default::default() });
    let o = Orientations { angles: vec![], strengths: vec![], histogram: vec![], smoothed: vec![] };
    let doc = DecompositionDoc::new(&d, &o, &[], &semmap::Params::default());
    let store = store_of(&decomposition_facts(&doc, BASE)).unwrap();
    let report = semmap::rules::run(program, &store).unwrap();
    (store, d, report)
}

fn inferred(name: &str, rules: &str) -> BTreeSet<String> {
    let path = format!("{}/rules/{rules}.rules", env!("CARGO_MANIFEST_DIR"));
    let program = semmap::rules::load(std::path::Path::new(&path)).unwrap();
    let (store, _, _) = run_program(name, &program);
    let keep = [format!("{SM}hasLabel"), format!("{SM}hasCogency"), format!("{SM}hasConnectivity")];
    store
        .iter()
        .map(|q| q.unwrap())
        .filter(|q| keep.contains(&q.predicate.as_str().to_string()))
        .map(|q| format!("{} {} {} .", q.subject, q.predicate, q.object))
        .collect()
}

fn golden(name: &str, rules: &str) -> BTreeSet<String> {
    let got = inferred(name, rules);
    let path = format!("{}/tests/golden/{name}.{rules}.nt", env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os("SEMMAP_BLESS").is_some() {
        std::fs::write(&path, got.iter().cloned().collect::<Vec<_>>().join("\n") + "\n").unwrap();
    }
    let want: BTreeSet<String> = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("{path} is missing: run with SEMMAP_BLESS=1"))
        .lines()
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect();
    let missing: Vec<_> = want.difference(&got).collect();
    let unexpected: Vec<_> = got.difference(&want).collect();
    assert!(
        missing.is_empty() && unexpected.is_empty(),
        "{name} with {rules}.rules\nmissing: {missing:#?}\nunexpected: {unexpected:#?}"
    );
    got
}

fn label_of(triples: &BTreeSet<String>, face: usize) -> String {
    let s = format!("<{BASE}face/{face}> <{SM}hasLabel> ");
    triples
        .iter()
        .find_map(|t| t.strip_prefix(&s))
        .map(|o| o.trim_end_matches(" .").rsplit('#').next().unwrap().trim_end_matches('>').to_string())
        .unwrap_or_default()
}

/// The face containing a grid-frame point.
fn face_at(name: &str, p: [f64; 2]) -> usize {
    let (g, lines) = case(name);
    let d = decompose(&g, &lines, &DecompositionParams { clip_to_known: false, ..Default::default() });
    let (r, c) = g.frame().cell_at(p).unwrap();
    d.face_raster()[r * g.width() + c] as usize
}

#[test]
fn x_junction() {
    for rules in ["warehouse", "office"] {
        let t = golden("x_junction", rules);
        assert_eq!(label_of(&t, face_at("x_junction", [30.0, 30.0])), "junction", "{rules}");
    }
    let t = golden("x_junction", "warehouse");
    assert_eq!(label_of(&t, face_at("x_junction", [30.0, 5.0])), "corridor");
    assert_eq!(label_of(&t, face_at("x_junction", [5.0, 5.0])), "pallet_cell");
    // the office table knows no storage: an occupied corner is unidentified and walled off
    let t = golden("x_junction", "office");
    assert_eq!(label_of(&t, face_at("x_junction", [5.0, 5.0])), "unidentified");
    assert!(!t.iter().any(|x| x.contains("storage_access")));
}

#[test]
fn t_junction() {
    let t = golden("t_wall", "warehouse");
    assert_eq!(label_of(&t, face_at("t_wall", [30.0, 30.0])), "junction");
    // opposite the stem a blocked face small enough for a pallet cell opens onto the bar: the
    // table gives a junction no storage access, so the bar is corridor there, serving the cell
    let t = golden("t_junction", "warehouse");
    assert_eq!(label_of(&t, face_at("t_junction", [30.0, 50.0])), "pallet_cell");
    assert_eq!(label_of(&t, face_at("t_junction", [30.0, 30.0])), "corridor");
    golden("t_wall", "office");
    // Table IV's junctions are X-type only: the T's centre is open floor of the office table
    let t = golden("t_junction", "office");
    assert_ne!(label_of(&t, face_at("t_junction", [30.0, 30.0])), "unidentified");
}

#[test]
fn corridor_between_pallet_cells() {
    let t = golden("corridor_pallets", "warehouse");
    assert_eq!(label_of(&t, face_at("corridor_pallets", [30.0, 25.0])), "corridor");
    assert_eq!(label_of(&t, face_at("corridor_pallets", [30.0, 5.0])), "pallet_cell");
    assert_eq!(label_of(&t, face_at("corridor_pallets", [50.0, 45.0])), "pallet_cell");
    assert!(
        t.iter().any(|x| x.ends_with("#storage_access> .") && x.contains("hasCogency")),
        "corridor beside pallet cell is storage access"
    );
    golden("corridor_pallets", "office");
}

#[test]
fn office_with_a_door() {
    let t = golden("office_door", "office");
    assert_eq!(label_of(&t, face_at("office_door", [30.0, 12.0])), "junction");
    assert_eq!(label_of(&t, face_at("office_door", [5.0, 12.0])), "corridor");
    assert_eq!(label_of(&t, face_at("office_door", [30.0, 18.0])), "corridor");
    assert_eq!(label_of(&t, face_at("office_door", [30.0, 40.0])), "office", "no spreading through the door");
    assert_eq!(label_of(&t, face_at("office_door", [5.0, 40.0])), "office");
    golden("office_door", "warehouse");
}

#[test]
fn a_parking_garage_needs_only_a_rule_file() {
    let text = r##"
namespace <https://example.org/garage#>
param bay_min = 0.5
label lane   code la colour "#3366cc" functions drivable, parking_access connects lane, bay, ramp;
label bay    code ba colour "#cc9933" functions parking connects lane;
label ramp   code ra colour "#993399" functions drivable connects lane;
label wall   code wa connects none;
classify {
  ramp when open and template = "X";
  lane when open;
  bay when blocked >= bay_min and any neighbour is lane;
  otherwise wall;
}
cogency {
  cogent when sides are ramp and bay;
}
connectivity {
  disconnected when cogent;
  otherwise connected;
}
"##;
    let program = semmap::rules::load_str("garage.rules", text).unwrap();
    let (store, d, report) = run_program("x_junction", &program);
    assert!(report.inferred > 0);
    let inf = semmap::rules::read_inferred(&store, &d, &program, BASE).unwrap();
    let name = |f: usize| inf.face_label[f].map(|k| program.labels[k].name.clone()).unwrap_or_default();
    assert_eq!(name(face_at("x_junction", [30.0, 30.0])), "ramp");
    assert_eq!(name(face_at("x_junction", [30.0, 5.0])), "lane");
    assert_eq!(name(face_at("x_junction", [5.0, 5.0])), "bay");
    // connectivity comes from this file's table, not from Paper C's
    assert!(
        inf.link_connectivity.iter().all(|c| matches!(c.as_deref(), Some("connected" | "disconnected"))),
        "{:?}",
        inf.link_connectivity
    );
    assert!(inf.edge_cogency.iter().all(Option::is_some));
}

#[test]
fn counting_neighbours() {
    let text = r##"
label hub connects hub, arm;
label arm connects hub, arm;
label other connects none;
classify {
  hub when open and at least 4 open neighbours;
  arm when open and at least 1 neighbour is hub and not (at least 2 open neighbours);
  otherwise other;
}
"##;
    let program = semmap::rules::load_str("count.rules", text).unwrap();
    let (store, d, _) = run_program("x_junction", &program);
    let inf = semmap::rules::read_inferred(&store, &d, &program, BASE).unwrap();
    let name = |f: usize| inf.face_label[f].map(|k| program.labels[k].name.clone()).unwrap_or_default();
    assert_eq!(name(face_at("x_junction", [30.0, 30.0])), "hub", "four open neighbours");
    assert_eq!(name(face_at("x_junction", [30.0, 5.0])), "arm", "one open neighbour, the hub");
    assert_eq!(name(face_at("x_junction", [5.0, 5.0])), "other");
}

#[test]
fn no_neighbour_is_a_label() {
    // `no … neighbour is L` as a top-level condition (compiled to MINUS) and inside `not` and
    // `or` (compiled to NOT EXISTS) give the same faces
    let program = |cond: &str| {
        let text = format!(
            "label hub connects hub, arm;\nlabel arm connects hub, arm;\nlabel lone connects none;\nlabel other connects none;\nclassify {{\n  hub when open and at least 4 open neighbours;\n  {cond};\n  otherwise other;\n}}\n"
        );
        semmap::rules::load_str("no.rules", &text).unwrap()
    };
    let labels = |p: &semmap::rules::Program| {
        let (store, d, _) = run_program("x_junction", p);
        let inf = semmap::rules::read_inferred(&store, &d, p, BASE).unwrap();
        inf.face_label.iter().map(|k| k.map(|k| p.labels[k].name.clone())).collect::<Vec<_>>()
    };
    let minus = labels(&program("lone when no neighbour is hub"));
    let exists = labels(&program("lone when (no neighbour is hub or area < 0)"));
    assert_eq!(minus, exists);
    assert_eq!(minus[face_at("x_junction", [30.0, 5.0])].as_deref(), Some("other"), "beside the hub");
    assert_eq!(minus[face_at("x_junction", [5.0, 5.0])].as_deref(), Some("lone"), "a corner, away from the hub");
}
