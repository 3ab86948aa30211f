//! The WMS questions of `examples/queries` on a synthetic warehouse: each query's answer from
//! `semmap query` equals the answer computed here from the decomposition and the inferred
//! labels, and `semmap serve` gives curl the same bytes over HTTP.

mod common;

use common::Server;
use semmap::facts::default_base;
use semmap::route::RouteGraph;
use semmap::rules::Inferred;
use semmap::{load_map, semantic_map, Decomposition, Params};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const EXE: &str = env!("CARGO_BIN_EXE_semmap");

/// A `semmap run` of a synthetic warehouse, and the same pipeline run in this process.
struct Fixture {
    _tmp: tempfile::TempDir,
    run: PathBuf,
    base: String,
    d: Decomposition,
    inf: Inferred,
    labels: Vec<String>,
    /// The route graph the exports are made of.
    route: RouteGraph,
}

fn ok(args: &[&str]) -> String {
    let o = Command::new(EXE).args(args).output().unwrap();
    assert!(o.status.success(), "semmap {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let map = tmp.path().join("w");
        ok(&[
            "synth",
            "warehouse",
            "--preset",
            "classic",
            "--seed",
            "3",
            "--width",
            "40",
            "--length",
            "30",
            "--out",
            map.to_str().unwrap(),
        ]);
        let rules = Path::new(env!("CARGO_MANIFEST_DIR")).join("rules/warehouse.rules");
        let run = tmp.path().join("run");
        let yaml = map.join("map.yaml");
        ok(&["run", yaml.to_str().unwrap(), "--rules", rules.to_str().unwrap(), "--out", run.to_str().unwrap()]);
        let grid = load_map(&yaml, None).unwrap();
        let program = semmap::rules::load(&rules).unwrap();
        let base = default_base(&yaml);
        let sm = semantic_map(&grid, &Params::default(), &program, &base).unwrap();
        let labels = program.labels.iter().map(|l| l.name.clone()).collect();
        let route = RouteGraph::from_store(&sm.store).unwrap();
        Fixture { _tmp: tmp, run, base, d: sm.decomposition, inf: sm.labels, labels, route }
    })
}

impl Fixture {
    fn label(&self, f: usize) -> Option<&str> {
        self.inf.face_label[f].map(|k| self.labels[k].as_str())
    }
    fn faces_labelled(&self, name: &str) -> Vec<usize> {
        (0..self.d.subdivision.faces.len()).filter(|&f| self.label(f) == Some(name)).collect()
    }
    fn drivable(&self, f: usize) -> bool {
        matches!(self.label(f), Some("corridor" | "junction"))
    }
    /// The faces across each link with the given connectivity, from `f`.
    fn across(&self, f: usize, connectivity: &str) -> Vec<usize> {
        let mut out: Vec<usize> = (0..self.d.link_edge.len())
            .filter(|&l| self.inf.link_connectivity[l].as_deref() == Some(connectivity))
            .filter_map(|l| match self.d.subdivision.edges[self.d.link_edge[l]].faces {
                [Some(a), Some(b)] if a == f => Some(b),
                [Some(a), Some(b)] if b == f => Some(a),
                _ => None,
            })
            .collect();
        out.sort();
        out.dedup();
        out
    }
    fn face(&self, f: usize) -> String {
        format!("{}face/{f}", self.base)
    }
    /// `semmap query` with the query of `examples/queries/NAME.rq`, the VALUES line replaced.
    fn query(&self, name: &str, values: Option<&str>) -> (String, Vec<Vec<String>>) {
        let text = query_text(name, values);
        let file = self.run.parent().unwrap().join(format!("{name}.rq"));
        std::fs::write(&file, &text).unwrap();
        let csv = ok(&["query", self.run.to_str().unwrap(), "--file", file.to_str().unwrap(), "--format", "csv"]);
        let rows = common::rows_of_csv(&csv);
        (text, rows)
    }
}

fn query_text(name: &str, values: Option<&str>) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/queries/{name}.rq"));
    let text = std::fs::read_to_string(path).unwrap();
    match values {
        Some(v) => {
            // every VALUES line of a query names the same thing (cells-at-junction has two)
            let line = text.lines().find(|l| l.trim_start().starts_with("VALUES")).expect("a VALUES line");
            let indent = &line[..line.len() - line.trim_start().len()];
            text.replace(line, &format!("{indent}VALUES {v}"))
        }
        None => text,
    }
}

fn column(rows: &[Vec<String>], i: usize) -> Vec<String> {
    rows.iter().map(|r| r[i].clone()).collect()
}

fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort();
    v
}

#[test]
fn storage_access_from_a_corridor() {
    let fx = fixture();
    // the corridor face that serves the most cells
    let corridor = fx
        .faces_labelled("corridor")
        .into_iter()
        .max_by_key(|&f| (fx.across(f, "storage_access").len(), std::cmp::Reverse(f)))
        .unwrap();
    let expected: Vec<String> = fx.across(corridor, "storage_access").into_iter().map(|c| fx.face(c)).collect();
    assert!(expected.len() >= 2, "a corridor face serves cells");
    let (_, rows) = fx.query("storage-access", Some(&format!("?corridor {{ <{}> }}", fx.face(corridor))));
    assert_eq!(sorted(column(&rows, 0)), sorted(expected));
    assert!(rows.iter().all(|r| r[1] == "pallet_cell"), "{rows:?}");
}

#[test]
fn drivable_route_between_two_faces() {
    let fx = fixture();
    let g = &fx.route;
    let node = |f: usize| g.nodes.iter().position(|n| n.id == format!("face-{f}")).unwrap();
    // shortest distances on the exported route graph by petgraph's Dijkstra, from a junction
    let mut net = petgraph::graph::DiGraph::<(), f64>::new();
    let ids: Vec<_> = g.nodes.iter().map(|_| net.add_node(())).collect();
    for e in &g.edges {
        net.add_edge(ids[e.from], ids[e.to], e.length);
    }
    let from = fx.faces_labelled("junction")[0];
    let dist = petgraph::algo::dijkstra(&net, ids[node(from)], None, |e| *e.weight());
    // to the face farthest from it by road
    let (far, length) = dist
        .iter()
        .map(|(n, d)| (n.index(), *d))
        .filter(|(n, _)| g.nodes[*n].id.starts_with("face-"))
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
        .unwrap();
    let to: usize = g.nodes[far].id["face-".len()..].parse().unwrap();
    let values = format!("(?from ?to) {{ (<{}> <{}>) }}", fx.face(from), fx.face(to));
    let (_, rows) = fx.query("route", Some(&values));
    let route: Vec<usize> = rows[0][2].split(' ').map(|iri| iri.rsplit('/').next().unwrap().parse().unwrap()).collect();
    assert_eq!(rows[0][3], route.len().to_string());
    assert_eq!((route[0], *route.last().unwrap()), (from, to));
    assert!(route.len() >= 6, "a long route: {route:?}");
    // each step is an edge of the route graph, across a connected link to a drivable face,
    // and the route is as short as Dijkstra's
    let mut driven = 0.0;
    for w in route.windows(2) {
        assert!(fx.drivable(w[1]) && fx.across(w[0], "connected").contains(&w[1]), "{w:?}");
        let e = g.edges.iter().find(|e| e.from == node(w[0]) && e.to == node(w[1])).expect("an edge of the graph");
        driven += e.length;
    }
    assert!((driven - length).abs() < 1e-9, "{driven} m driven, {length} m the shortest");
    // a pallet cell is not on any drivable route
    let cell = fx.faces_labelled("pallet_cell")[0];
    let (_, rows) = fx.query("route", Some(&format!("(?from ?to) {{ (<{}> <{}>) }}", fx.face(from), fx.face(cell))));
    assert_eq!((rows[0][2].as_str(), rows[0][3].as_str()), ("", "0"));
}

#[test]
fn junctions_and_their_type() {
    let fx = fixture();
    let (_, rows) = fx.query("junctions", None);
    let got: BTreeMap<String, (String, String)> =
        rows.iter().map(|r| (r[0].clone(), (r[1].clone(), r[2].clone()))).collect();
    let expected: BTreeMap<String, (String, String)> = fx
        .faces_labelled("junction")
        .into_iter()
        .map(|f| {
            let kind = match fx.d.places[f] {
                semmap::Place::XJunction => "X",
                semmap::Place::TJunction => "T",
                _ => "none",
            };
            (fx.face(f), (kind.to_string(), fx.across(f, "connected").len().to_string()))
        })
        .collect();
    assert!(expected.values().any(|(k, _)| k == "T" || k == "X"), "template junctions");
    assert_eq!(got, expected);
}

#[test]
fn pallet_cells_next_to_a_junction() {
    let fx = fixture();
    let cells_at = |j: usize| -> BTreeSet<String> {
        let mut at = vec![j];
        at.extend(fx.across(j, "connected").into_iter().filter(|&g| fx.drivable(g)));
        at.iter()
            .flat_map(|&a| fx.across(a, "storage_access"))
            .filter(|&c| fx.label(c) == Some("pallet_cell"))
            .map(|c| fx.face(c))
            .collect()
    };
    let junction =
        fx.faces_labelled("junction").into_iter().max_by_key(|&j| (cells_at(j).len(), std::cmp::Reverse(j))).unwrap();
    let expected = cells_at(junction);
    assert!(!expected.is_empty());
    let (_, rows) = fx.query("cells-at-junction", Some(&format!("?junction {{ <{}> }}", fx.face(junction))));
    assert_eq!(column(&rows, 0).into_iter().collect::<BTreeSet<_>>(), expected);
}

#[test]
fn drivable_area_per_label() {
    let fx = fixture();
    let (_, rows) = fx.query("drivable-area", None);
    assert_eq!(column(&rows, 0), ["corridor", "junction"]);
    for r in &rows {
        let faces = fx.faces_labelled(&r[0]);
        let area: f64 = faces.iter().map(|&f| fx.d.face_stats[f].area_m2).sum();
        assert_eq!(r[1], faces.len().to_string());
        let got: f64 = r[2].parse().unwrap();
        assert!((got - area).abs() < 1e-3 * area.max(1.0), "{}: {got} vs {area}", r[0]);
    }
}

#[test]
fn faces_of_a_region_and_faces_for_a_person() {
    let fx = fixture();
    let (_, rows) = fx.query("region-faces", Some("?region { region:0 }"));
    let expected: BTreeSet<String> =
        (0..fx.d.subdivision.faces.len()).filter(|&f| fx.d.face_region[f] == 0).map(|f| fx.face(f)).collect();
    assert_eq!(column(&rows, 0).into_iter().collect::<BTreeSet<_>>(), expected);
    let (_, rows) = fx.query("unidentified", None);
    let expected: BTreeSet<String> = fx
        .faces_labelled("unidentified")
        .into_iter()
        .filter(|&f| fx.d.face_stats[f].unknown < 0.5)
        .map(|f| fx.face(f))
        .collect();
    assert_eq!(column(&rows, 0).into_iter().collect::<BTreeSet<_>>(), expected);
    let areas: Vec<f64> = rows.iter().map(|r| r[1].parse().unwrap()).collect();
    assert!(areas.windows(2).all(|w| w[0] >= w[1]), "largest first");
}

#[test]
fn curl_gets_the_same_answers_over_http() {
    if Command::new("curl").arg("--version").output().is_err() {
        eprintln!("curl is not installed: skipped");
        return;
    }
    let fx = fixture();
    let server = Server::start(&fx.run, &[]);
    let corridor = fx.faces_labelled("corridor")[0];
    let junction = fx.faces_labelled("junction")[0];
    let cases = [
        ("storage-access", Some(format!("?corridor {{ <{}> }}", fx.face(corridor)))),
        ("route", Some(format!("(?from ?to) {{ (<{}> <{}>) }}", fx.face(junction), fx.face(corridor)))),
        ("junctions", None),
        ("cells-at-junction", Some(format!("?junction {{ <{}> }}", fx.face(junction)))),
        ("drivable-area", None),
        ("region-faces", Some("?region { region:0 }".to_string())),
        ("unidentified", None),
    ];
    // the page of a run folder shows its picture and legend
    let curl = |path: &str| {
        let o = Command::new("curl")
            .args(["-sS", "--fail-with-body"])
            .arg(format!("http://{}{path}", server.addr))
            .output()
            .unwrap();
        assert!(o.status.success(), "{path}");
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let page = curl("/");
    assert!(page.contains("<img src=\"semantic-map.svg\"") && page.contains("pallet_cell — "), "{page}");
    assert!(curl("/semantic-map.svg").starts_with("<svg"));
    let dir = fx.run.parent().unwrap();
    for (name, values) in cases {
        let text = query_text(name, values.as_deref());
        let file = dir.join(format!("curl-{name}.rq"));
        std::fs::write(&file, &text).unwrap();
        for (format, accept) in [("csv", "text/csv"), ("json", "application/sparql-results+json")] {
            let local = ok(&["query", fx.run.to_str().unwrap(), "--file", file.to_str().unwrap(), "--format", format]);
            let o = Command::new("curl")
                .args(["-sS", "--fail-with-body", "-H", &format!("Accept: {accept}"), "--data-urlencode"])
                .arg(format!("query@{}", file.display()))
                .arg(format!("http://{}/query", server.addr))
                .output()
                .unwrap();
            assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stdout));
            assert_eq!(String::from_utf8(o.stdout).unwrap(), local, "{name} as {format}");
        }
    }
}

/// The endpoint's sm:route after an update: a worker keeps its route graph across queries,
/// and an update that cuts every link retires it, so the route the next query gets is the
/// new map's (none), in worker processes and on the server's threads alike.
#[test]
fn routes_follow_an_update_of_the_map() {
    let fx = fixture();
    let junction = fx.faces_labelled("junction")[0];
    let corridor = fx.faces_labelled("corridor").into_iter().find(|&c| fx.across(junction, "connected").contains(&c));
    let corridor = corridor.expect("a corridor beside the junction");
    let query =
        query_text("route", Some(&format!("(?from ?to) {{ (<{}> <{}>) }}", fx.face(junction), fx.face(corridor))));
    let form = common::encode(&query);
    let token = fx.run.parent().unwrap().join("token");
    std::fs::write(&token, "route-token-of-this-test\n").unwrap();
    for extra in [&[][..], &["--no-isolate"][..]] {
        let args = [&["--quiet", "--allow-update", "--token-file", token.to_str().unwrap()][..], extra].concat();
        let server = Server::start(&fx.run, &args);
        let route = || {
            let (s, _, body) = server.get(&format!("/query?query={form}"), "text/csv");
            assert_eq!(s, 200, "{body}");
            body.lines().nth(1).unwrap().split(',').nth(2).unwrap().to_string()
        };
        let before = route();
        assert_eq!(before.split(' ').count(), 2, "{extra:?}: {before}");
        assert_eq!(route(), before, "{extra:?}: the same route from the kept graph");
        let cut = "DELETE WHERE { GRAPH ?g { ?l <https://w3id.org/semmap#hasConnectivity> ?c } }";
        let auth =
            [("Content-Type", "application/sparql-update"), ("Authorization", "Bearer route-token-of-this-test")];
        let (s, _, body) = server.send("POST", "/update", &auth, cut.as_bytes());
        assert_eq!(s, 204, "{body}");
        assert_eq!(route(), "", "{extra:?}: no route once every link is cut");
    }
}
