//! The route graph a fleet drives on, read from a semantic map's inferred triples by SPARQL
//! (issue #7): the rule file decides which labels are drivable and which links connect, so a
//! new rule file changes the exports without a change here.
//!
//! Names are those of the label table (`rdfs:label` of its terms), as Paper C writes them:
//! faces whose label has the functionality `drivable` get a node at their centroid; links
//! whose connectivity is `connected` between two such faces become edges both ways (one way
//! where the rules infer `sm:oneWayFrom`), where the way between them is wide enough for a
//! vehicle; a face whose label has the functionality `storage` gets a station, served from
//! one `storage_access` link to a face whose label gives `storage_access` (two, from opposite
//! sides, where one face holds the cells of both rows of a rack, and k along a front k cells
//! long, where one face holds cells side by side): its interaction node lies inside that
//! face, a little way from the middle of the edge they share. Where `run` measured a
//! region's cell pitch on the grid (`sm:cellPitch`, pallet-foot height), the fronts along a
//! rack are joined into runs and a run gets a station per pitch, however many faces the
//! rows of feet cut its cells into. Where the map has rack models
//! (`semmap run --landmarks`), a cell is what opens between two pillars instead: a station
//! per opening with a storage face beside it and a storage-access face fronting it
//! (`sm:frontsOpening`), however many faces the decomposition cut the cell into, and one
//! station of the openings before and behind a cell.
//! Each region keeps its main network only: fragments it does not reach (floor the rules
//! call corridor inside a rack, say) are left out, and so are the stations they would serve.

use crate::disjoint::Disjoint;
use crate::facts::{select_rows, SM};
use crate::geometry::Segment;
use crate::rules::ast::Role;
use oxigraph::store::Store;
use std::collections::{BTreeMap, BTreeSet};

/// How far into the serving face (metres) a station's interaction node lies from the shared
/// edge, at most; never more than half way to the face's centroid.
const ACCESS_DEPTH_M: f64 = 0.5;

/// The narrowest way between two drivable faces (metres) that a vehicle passes: the flue
/// between the two rows of a double rack is open floor the rules may call corridor, but
/// 0.2 m wide it joins its pieces to each other and to the aisles at the rack's ends through
/// edges no vehicle fits through, and is no shortcut.
const MIN_PASSAGE_M: f64 = 0.5;

/// A node: a drivable face's centroid, or where a storage cell is served from.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteNode {
    /// `face-17`, or `access-42` for the node serving a cell across link 42.
    pub id: String,
    /// Map-frame metres.
    pub position: [f64; 2],
    /// The face the node lies in (IRI).
    pub face: String,
    /// That face's label.
    pub label: String,
    pub region: Option<usize>,
}

/// A directed edge between two nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteEdge {
    pub from: usize,
    pub to: usize,
    /// Metres.
    pub length: f64,
    /// The labels of the faces at its two ends (`corridor`, or `corridor/junction`).
    pub class: String,
    /// The link it follows (IRI), or the serving face for the edges to a station's node.
    pub via: String,
}

/// A storage face and the node it is served from.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    /// `station-17` for face 17, or `station-m3-7` for opening 7 of rack model 3.
    pub id: String,
    /// The storage face (IRI) and its label.
    pub cell: String,
    pub label: String,
    /// The face's centroid, or a point just inside the cell behind a rack opening; map-frame
    /// metres.
    pub position: [f64; 2],
    /// Heading from the interaction node towards the cell, radians in [−π, π].
    pub theta: f64,
    /// Index of the interaction node.
    pub node: usize,
}

/// Nodes, directed edges and stations, each in a deterministic order (faces by number).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RouteGraph {
    pub nodes: Vec<RouteNode>,
    pub edges: Vec<RouteEdge>,
    pub stations: Vec<Station>,
    /// Drivable faces left out: fragments the main network of their region does not reach.
    pub dropped: usize,
}

pub(crate) const PREFIXES: &str = "PREFIX sm: <https://w3id.org/semmap#>\nPREFIX geo: <http://www.opengis.net/ont/geosparql#>\nPREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n";

/// The points of a WKT literal (`<crs> POINT(1 2)`, `LINESTRING(…)`, `POLYGON((…))`, one ring).
pub fn wkt_points(wkt: &str) -> Vec<[f64; 2]> {
    let body = match wkt.trim_start().strip_prefix('<') {
        Some(rest) => rest.split_once('>').map_or("", |(_, b)| b),
        None => wkt,
    };
    let inner = body.trim_start_matches(|c: char| c.is_ascii_alphabetic() || c.is_whitespace());
    inner
        .split(',')
        .filter_map(|p| {
            let mut xy = p.trim_matches(|c: char| c == '(' || c == ')' || c.is_whitespace()).split_whitespace();
            Some([xy.next()?.parse().ok()?, xy.next()?.parse().ok()?])
        })
        .collect()
}

/// The number at the end of an IRI (`…/face/17` → 17), for ordering and ids.
pub fn local_number(iri: &str) -> usize {
    iri.rsplit(['/', '#']).next().and_then(|s| s.parse().ok()).unwrap_or(usize::MAX)
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A labelled face as the route graph sees it.
#[derive(Debug, Clone)]
struct FaceInfo {
    label: String,
    /// The roles of its label's functionalities (drivable, storage, storage access).
    roles: BTreeSet<Role>,
    centroid: [f64; 2],
    region: Option<usize>,
    /// m²; 0 where the facts do not say.
    area: f64,
}

/// Every labelled face with the roles of its label's functionalities, centroid, region and area.
fn faces(store: &Store) -> Result<Faces, String> {
    let rows = select_rows(
        store,
        &format!(
            "{PREFIXES}SELECT ?f ?name ?wkt ?region ?fn ?area WHERE {{
  GRAPH ?g {{ ?f sm:hasLabel ?l }}
  GRAPH ?t {{ ?l rdfs:label ?name }}
  ?f sm:dualNode ?n . ?n geo:hasGeometry ?gm . ?gm geo:asWKT ?wkt .
  OPTIONAL {{ ?f sm:inRegion ?r . ?r sm:regionIndex ?region }}
  OPTIONAL {{ GRAPH ?t2 {{ ?l sm:hasFunctionality ?x . ?x sm:hasRole ?fn }} }}
  OPTIONAL {{ ?f sm:area ?area }}
}}"
        ),
        &["f", "name", "wkt", "region", "fn", "area"],
    )?;
    let mut out: Faces = BTreeMap::new();
    for r in rows {
        let centroid = *wkt_points(&r[2]).first().ok_or_else(|| format!("{}: a node without a point", r[0]))?;
        let entry = out.entry(local_number(&r[0])).or_insert_with(|| {
            let info = FaceInfo {
                label: r[1].clone(),
                roles: BTreeSet::new(),
                centroid,
                region: r[3].parse().ok(),
                area: r[5].parse().unwrap_or(0.0),
            };
            (r[0].clone(), info)
        });
        if let Some(role) = Role::ALL.into_iter().find(|role| r[4].strip_prefix(SM) == Some(role.term())) {
            entry.1.roles.insert(role);
        }
    }
    Ok(out)
}

/// A link with its inferred connectivity.
struct LinkRow {
    iri: String,
    faces: [usize; 2],
    connectivity: String,
    /// The end points of its dual edge.
    edge: Vec<[f64; 2]>,
    /// The face it may be driven from, when the rules made it one-way.
    one_way_from: Option<usize>,
}

fn links(store: &Store) -> Result<Vec<LinkRow>, String> {
    let rows = select_rows(
        store,
        &format!(
            "{PREFIXES}SELECT ?l ?a ?b ?conn ?wkt ?from WHERE {{
  ?l a sm:Link ; sm:dualEdge ?e ; sm:linksNode ?na , ?nb . FILTER(STR(?na) < STR(?nb))
  ?na sm:dualFace ?a . ?nb sm:dualFace ?b .
  GRAPH ?g {{ ?l sm:hasConnectivity ?c }} GRAPH ?t {{ ?c rdfs:label ?conn }}
  ?e geo:hasGeometry ?gm . ?gm geo:asWKT ?wkt .
  OPTIONAL {{ GRAPH ?g2 {{ ?l sm:oneWayFrom ?from0 }} ?from0 sm:dualFace ?from }}
}}"
        ),
        &["l", "a", "b", "conn", "wkt", "from"],
    )?;
    let mut out: Vec<LinkRow> = rows
        .into_iter()
        .map(|r| LinkRow {
            iri: r[0].clone(),
            faces: [local_number(&r[1]), local_number(&r[2])],
            connectivity: r[3].clone(),
            edge: wkt_points(&r[4]),
            one_way_from: (!r[5].is_empty()).then(|| local_number(&r[5])),
        })
        .collect();
    out.sort_by_key(|l| (local_number(&l.iri), l.iri.clone()));
    Ok(out)
}

/// A region's cell pitch (`sm:cellPitch`, metres) and the unit direction of the racks it
/// repeats along (`sm:cellPitchAxis`), by region index.
fn pitches(store: &Store) -> Result<BTreeMap<usize, (f64, [f64; 2])>, String> {
    let rows = select_rows(
        store,
        &format!(
            "{PREFIXES}SELECT ?k ?p ?a WHERE {{ GRAPH ?g {{ ?r sm:cellPitch ?p ; sm:cellPitchAxis ?a }} ?r sm:regionIndex ?k }}"
        ),
        &["k", "p", "a"],
    )?;
    Ok(rows
        .iter()
        .filter_map(|r| {
            let (k, p, a): (usize, f64, f64) = (r[0].parse().ok()?, r[1].parse().ok()?, r[2].parse().ok()?);
            let (s, c) = a.to_radians().sin_cos();
            (p > 0.0).then_some((k, (p, [c, s])))
        })
        .collect())
}

/// The cell width the rule file states (`sm:declaredCellWidth` of the map), if any.
fn declared_width(store: &Store) -> Result<Option<f64>, String> {
    let rows = select_rows(
        store,
        &format!("{PREFIXES}SELECT ?w WHERE {{ GRAPH ?g {{ ?m sm:declaredCellWidth ?w }} }}"),
        &["w"],
    )?;
    Ok(rows.iter().filter_map(|r| r[0].parse::<f64>().ok()).find(|&w| w > 0.0))
}

/// Where a station goes: ids for it and its interaction node, the middle of the boundary it
/// is served across, and its position.
struct StationAt {
    id: String,
    access: String,
    mid: [f64; 2],
    position: [f64; 2],
}

/// A rack model's cell opening (`semmap run --landmarks`) and the faces beside it.
struct Opening {
    /// `m3-7` for `model/3/opening/7`.
    id: String,
    ends: [[f64; 2]; 2],
    /// Faces beside it, and those of them that front it (reach half a metre out).
    faces: Vec<usize>,
    fronts: Vec<usize>,
}

fn openings(store: &Store) -> Result<Vec<Opening>, String> {
    let rows = select_rows(
        store,
        &format!(
            "{PREFIXES}SELECT ?o ?wkt ?f ?front WHERE {{
  ?o a sm:RackOpening ; geo:hasGeometry ?gm . ?gm geo:asWKT ?wkt . ?f sm:besideOpening ?o .
  BIND(EXISTS {{ ?f sm:frontsOpening ?o }} AS ?front)
}}"
        ),
        &["o", "wkt", "f", "front"],
    )?;
    let mut out: BTreeMap<(usize, usize), Opening> = BTreeMap::new();
    for r in rows {
        let parts: Vec<&str> = r[0].rsplit('/').collect();
        let (Some(j), Some(k)) =
            (parts.first().and_then(|s| s.parse().ok()), parts.get(2).and_then(|s| s.parse().ok()))
        else {
            return Err(format!("{}: not an opening of a rack model", r[0]));
        };
        let [a, b] = match wkt_points(&r[1])[..] {
            [a, b, ..] => [a, b],
            _ => return Err(format!("{}: an opening without two points", r[0])),
        };
        let o = out.entry((k, j)).or_insert_with(|| Opening {
            id: format!("m{k}-{j}"),
            ends: [a, b],
            faces: Vec::new(),
            fronts: Vec::new(),
        });
        o.faces.push(local_number(&r[2]));
        if r[3] == "true" {
            o.fronts.push(local_number(&r[2]));
        }
    }
    Ok(out
        .into_values()
        .map(|mut o| {
            for faces in [&mut o.faces, &mut o.fronts] {
                faces.sort_unstable();
                faces.dedup();
            }
            o
        })
        .collect())
}

/// Faces by number, as [`faces`] reads them.
type Faces = BTreeMap<usize, (String, FaceInfo)>;

/// Whether face `f`'s label has the functionality `function`.
fn has(faces: &Faces, f: usize, role: Role) -> bool {
    faces.get(&f).is_some_and(|(_, i)| i.roles.contains(&role))
}

/// A storage face's storage-access boundary on one side: the links across it (to faces of the
/// main networks) share the outward normal of the face's edge they cross.
struct Front {
    normal: [f64; 2],
    /// Every link across it: (link number, serving face, edge end points), in link order.
    links: Vec<(usize, usize, [[f64; 2]; 2])>,
}

impl Front {
    /// The summed length of its edges.
    fn length(&self) -> f64 {
        self.links.iter().map(|(_, _, [p, q])| distance(*p, *q)).sum()
    }

    /// The number and edge midpoint of its longest link (the first in link order of equals).
    fn longest(&self) -> (usize, [f64; 2]) {
        let (number, _, [p, q]) = self
            .links
            .iter()
            .max_by(|a, b| distance(a.2[0], a.2[1]).total_cmp(&distance(b.2[0], b.2[1])).then(b.0.cmp(&a.0)))
            .expect("a front has a link");
        (*number, [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0])
    }

    /// The end points of its edges.
    fn ends(&self) -> impl Iterator<Item = &[f64; 2]> {
        self.links.iter().flat_map(|(_, _, e)| e.iter())
    }

    /// Its direction along the face's boundary, a point on its line, and the span of its
    /// edges along it from that point: (direction, origin, start, end).
    fn span(&self) -> ([f64; 2], [f64; 2], f64, f64) {
        let dir = [-self.normal[1], self.normal[0]];
        let origin = self.longest().1;
        let (t0, t1) = extent(origin, dir, self.ends());
        (dir, origin, t0, t1)
    }
}

/// The least and greatest of how far `points` lie from `origin` in the direction `dir`.
fn extent<'a>(origin: [f64; 2], dir: [f64; 2], points: impl Iterator<Item = &'a [f64; 2]>) -> (f64, f64) {
    points.map(|&p| along(origin, dir, p)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)))
}

/// How far `p` lies from `origin` in the direction `dir`.
fn along(origin: [f64; 2], dir: [f64; 2], p: [f64; 2]) -> f64 {
    (p[0] - origin[0]) * dir[0] + (p[1] - origin[1]) * dir[1]
}

/// A front narrower than this (metres) opens too narrowly for a pallet to pass.
const MIN_OPENING_M: f64 = 0.4;

/// The shallowest a pallet cell is (metres): a Euro pallet's short side.
const MIN_CELL_DEPTH_M: f64 = 0.8;

/// Two outward normals of a convex face's edges this close (cosine) lie on one side.
const SAME_SIDE_COS: f64 = 0.995;

/// The width of the cells along the fronts of a region's storage faces: the largest of the
/// fronts' lengths (at least [`MIN_CELL_DEPTH_M`]) that at least four in five of them are
/// whole multiples of, within 15 %; none where fewer than eight fronts are that long or no
/// length fits. Where the scanner saw no gap between two stored pallets one face holds both
/// cells, and its front is twice as long as the others.
fn cell_width(fronts: &[f64]) -> Option<f64> {
    let long: Vec<f64> = fronts.iter().copied().filter(|&l| l >= MIN_CELL_DEPTH_M).collect();
    if long.len() < 8 {
        return None;
    }
    let fits = |d: f64| {
        let whole = |l: f64| (l / d).round() >= 1.0 && ((l / d) - (l / d).round()).abs() <= 0.15;
        long.iter().filter(|&&l| whole(l)).count() * 5 >= long.len() * 4
    };
    let mut candidates = long.clone();
    candidates.sort_by(|a, b| b.total_cmp(a));
    candidates.into_iter().find(|&d| fits(d))
}

/// Fronts end to end within this (metres) on one line are one stretch of a rack's front.
const RUN_GAP_M: f64 = 0.1;

/// A stretch of a rack's front: fronts of storage faces on one line, facing one way, end to
/// end, each with its face and its place in the order stations are made in.
struct Run<'a> {
    fronts: Vec<RunFront<'a>>,
}

/// A front in a run: (its place in the order stations are made in, its face, the front).
type RunFront<'a> = (usize, usize, &'a Front);

/// A front with its span along its line.
type Spanned<'a> = (f64, f64, RunFront<'a>);

/// A station placed along a run, before it has its ids.
struct Placed {
    serve: usize,
    cell: usize,
    /// The nearest point of the edge it is served across, and where the station is.
    mid: [f64; 2],
    position: [f64; 2],
    /// Where the middle of its cell is: its position, but where the run fronts only part of
    /// the cell, beyond the run's end.
    centre: [f64; 2],
    /// How much of its cell's width the run fronts (metres).
    fronted: f64,
    /// The link it is served across.
    link: usize,
    /// Its front's outward normal (from the cell towards the floor serving it).
    normal: [f64; 2],
    /// Its run's direction and length, and the region's cell pitch, if measured.
    dir: [f64; 2],
    run_length: f64,
    pitch: Option<f64>,
}

/// A run of a region with a cell pitch, along the region's racks.
struct Track {
    region: Option<usize>,
    pitch: f64,
    axis: [f64; 2],
    /// The span of its edges along `axis` (from the map's origin).
    s0: f64,
    s1: f64,
    /// How far it lies across `axis`.
    across: f64,
}

impl Track {
    fn of(run: &Run, region: Option<usize>, (pitch, axis): (f64, [f64; 2])) -> Self {
        let (s0, s1) = extent([0.0, 0.0], axis, run.ends());
        let across = along([0.0, 0.0], [-axis[1], axis[0]], run.fronts[0].2.longest().1);
        Track { region, pitch, axis, s0, s1, across }
    }

    /// Whether it is a whole number of pitches long, two at least: a stretch of a rack from
    /// one boundary of cells (or the rack's end) to another.
    fn whole(&self) -> bool {
        let n = (self.s1 - self.s0) / self.pitch;
        n.round() >= 2.0 && (n - n.round()).abs() <= WHOLE_PITCH
    }
}

/// A run this close to a whole number of pitches (a share of the pitch) is a whole one.
const WHOLE_PITCH: f64 = 0.05;

/// A run fronting less of a cell than this (a share of the pitch) does not serve it.
const MIN_FRONTED: f64 = 0.2;

/// How far (metres, across the racks plus along them) a whole run's say in where a run's
/// cells begin falls to 1/e.
const PHASE_REACH_M: f64 = 5.0;

/// Where the cells along each run begin (along its region's racks, modulo the pitch), where
/// the region has a pitch. A run of whole pitches begins at a boundary of cells, or seems to:
/// one cut short at both ends can come out whole by chance. So each whole run of the region
/// beside the run along the racks (overlapping it; any whole run where none does) votes for
/// where its cells begin, by its length, less the farther it lies (across the racks and
/// along them, over [`PHASE_REACH_M`]); votes within [`WHOLE_PITCH`] of each other agree, and
/// a run takes the place most votes agree on. None where the region has no whole run.
fn phases(tracks: &[Option<Track>]) -> Vec<Option<f64>> {
    let whole: Vec<(&Track, f64)> = tracks
        .iter()
        .flatten()
        .filter(|t| t.whole())
        .map(|q| {
            let n = ((q.s1 - q.s0) / q.pitch).round();
            (q, ((q.s0 + q.s1 - n * q.pitch) / 2.0).rem_euclid(q.pitch))
        })
        .collect();
    tracks
        .iter()
        .map(|t| {
            let t = t.as_ref()?;
            let gap = |q: &Track| q.s0.max(t.s0) - q.s1.min(t.s1);
            let vote = |&(q, phase): &(&Track, f64)| {
                let far = (q.across - t.across).abs() + gap(q).max(0.0);
                (phase, (q.s1 - q.s0) * (-far / PHASE_REACH_M).exp())
            };
            let here = whole.iter().filter(|(q, _)| q.region == t.region);
            // racks beyond a cross aisle are other racks, their cells begun elsewhere: the runs
            // beside this one along the racks say, where there are any
            let beside: Vec<(f64, f64)> = here.clone().filter(|(q, _)| gap(q) < 0.0).map(vote).collect();
            most_agreed(if beside.is_empty() { here.map(vote).collect() } else { beside }, t.pitch)
        })
        .collect()
}

/// Of `votes` (where along the pitch, weight), the place with the most weight within
/// [`WHOLE_PITCH`] of it around the pitch (the first of equals, in the order given).
fn most_agreed(votes: Vec<(f64, f64)>, pitch: f64) -> Option<f64> {
    // the votes by place, once a pitch before and once after as well, and their running sum
    let mut around: Vec<(f64, f64)> =
        votes.iter().flat_map(|&(a, w)| [(a - pitch, w), (a, w), (a + pitch, w)]).collect();
    around.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut sum = vec![0.0];
    for (_, w) in &around {
        sum.push(sum.last().copied().unwrap_or(0.0) + w);
    }
    let tolerance = WHOLE_PITCH * pitch;
    let support = |a: f64| {
        let lo = around.partition_point(|(b, _)| *b < a - tolerance);
        let hi = around.partition_point(|(b, _)| *b <= a + tolerance);
        sum[hi] - sum[lo]
    };
    let best = votes.iter().map(|&(a, _)| (a, support(a))).reduce(|x, y| if y.1 > x.1 { y } else { x });
    best.map(|(a, _)| a)
}

impl Run<'_> {
    /// The end points of its fronts' edges.
    fn ends(&self) -> impl Iterator<Item = &[f64; 2]> {
        self.fronts.iter().flat_map(|(_, _, f)| f.ends())
    }

    /// Its direction, a point on its line, and the span of its edges along it from that point.
    fn span(&self) -> ([f64; 2], [f64; 2], f64, f64) {
        let (dir, origin, _, _) = self.fronts[0].2.span();
        let (t0, t1) = extent(origin, dir, self.ends());
        (dir, origin, t0, t1)
    }
}

/// Fronts whose lines' normals are closer than this (cosine) and whose distances from the
/// origin differ by less than [`SAME_LINE_M`] lie on one line.
const SAME_LINE_COS: f64 = 1.0 - 1e-6;

/// See [`SAME_LINE_COS`] (metres).
const SAME_LINE_M: f64 = 0.005;

/// Joins fronts (order, face, front) into runs: those facing one way on one line (within
/// [`SAME_LINE_COS`] and [`SAME_LINE_M`]) whose spans meet within [`RUN_GAP_M`]; runs in the
/// order of their first front.
fn runs<'a>(fronts: Vec<RunFront<'a>>) -> Vec<Run<'a>> {
    // by line (its normal, its distance from the origin): each front's span along it, from
    // the line's foot. Lines are matched within a tolerance, not by rounding, which parts
    // the fronts of a line lying on a rounding boundary.
    let mut lines: Vec<([f64; 2], f64, Vec<Spanned<'a>>)> = Vec::new();
    let mut by_rho: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    let mm = |rho: f64| (rho * 1e3).round() as i64;
    for item in fronts {
        let f = item.2;
        let (dir, origin, t0, t1) = f.span();
        let rho = origin[0] * f.normal[0] + origin[1] * f.normal[1];
        let reach = (SAME_LINE_M * 1e3).ceil() as i64;
        let same = by_rho.range(mm(rho) - reach..=mm(rho) + reach).flat_map(|(_, ls)| ls.iter().copied()).find(|&i| {
            let (n, r, _) = &lines[i];
            n[0] * f.normal[0] + n[1] * f.normal[1] > SAME_LINE_COS && (r - rho).abs() < SAME_LINE_M
        });
        let i = same.unwrap_or_else(|| {
            lines.push((f.normal, rho, Vec::new()));
            by_rho.entry(mm(rho)).or_default().push(lines.len() - 1);
            lines.len() - 1
        });
        // positions along the line from its foot, the same for every front on it
        let (normal, rho) = (lines[i].0, lines[i].1);
        let foot = [rho * normal[0], rho * normal[1]];
        let shift = along(foot, dir, origin);
        lines[i].2.push((t0 + shift, t1 + shift, item));
    }
    let mut out: Vec<Run<'a>> = Vec::new();
    for (_, _, mut on_line) in lines {
        on_line.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2 .0.cmp(&b.2 .0)));
        let mut end = f64::NEG_INFINITY;
        for (t0, t1, item) in on_line {
            if t0 <= end + RUN_GAP_M {
                out.last_mut().expect("a run on this line").fronts.push(item);
                end = end.max(t1);
            } else {
                out.push(Run { fronts: vec![item] });
                end = t1;
            }
        }
    }
    for r in &mut out {
        r.fronts.sort_by_key(|(order, _, _)| *order);
    }
    out.sort_by_key(|r| r.fronts[0].0);
    out
}

/// Joins runs into rows: those facing one way whose lines lie within [`MIN_PASSAGE_M`] of
/// each other and whose spans meet within [`RUN_GAP_M`]. A rack's front steps back and forth
/// where pallets stand back from it, behind a sliver of floor; the cells along it are one row
/// all the same. Rows in the order of their first front.
fn rows(runs: Vec<Run<'_>>) -> Vec<Run<'_>> {
    // each run's normal, line (distance from the origin) and span along it from its foot
    let lines: Vec<([f64; 2], f64, f64, f64)> = runs
        .iter()
        .map(|r| {
            let (dir, origin, t0, t1) = r.span();
            let n = r.fronts[0].2.normal;
            let shift = along([0.0, 0.0], dir, origin);
            (n, origin[0] * n[0] + origin[1] * n[1], t0 + shift, t1 + shift)
        })
        .collect();
    let mut by_line: Vec<usize> = (0..runs.len()).collect();
    by_line.sort_by(|&i, &j| lines[i].1.total_cmp(&lines[j].1).then(i.cmp(&j)));
    let mut sets = Disjoint::new(runs.len());
    for (k, &i) in by_line.iter().enumerate() {
        let (n, rho, s0, s1) = lines[i];
        for &j in by_line[k + 1..].iter().take_while(|&&j| lines[j].1 - rho <= MIN_PASSAGE_M) {
            let (m, _, u0, u1) = lines[j];
            if n[0] * m[0] + n[1] * m[1] > SAME_SIDE_COS && s0.max(u0) - s1.min(u1) <= RUN_GAP_M {
                sets.join(i, j);
            }
        }
    }
    let mut joined: BTreeMap<usize, Vec<RunFront<'_>>> = BTreeMap::new();
    for (i, r) in runs.into_iter().enumerate() {
        joined.entry(sets.root(i)).or_default().extend(r.fronts);
    }
    let mut out: Vec<Run<'_>> = joined.into_values().map(|fronts| Run { fronts }).collect();
    for r in &mut out {
        r.fronts.sort_by_key(|(order, _, _)| *order);
    }
    out.sort_by_key(|r| r.fronts[0].0);
    out
}

/// Where a cell's edge `[p, q]` fronts a sliver of floor that no vehicle reaches (cut finer
/// than a vehicle's passage, by rows of pallet feet before a cell, say), and across the
/// sliver, within [`MIN_PASSAGE_M`], the sliver has an edge on a served face (of `edges`:
/// (served face, edge)): the served face, and the stretch of that edge across from `[p, q]`;
/// of several, the longest stretch.
fn across_sliver(edges: &[(usize, Segment)], [p, q]: Segment) -> Option<(usize, Segment)> {
    let length = distance(p, q);
    let dir = [(q[0] - p[0]) / length, (q[1] - p[1]) / length];
    edges
        .iter()
        .filter_map(|&(g, [u, v])| {
            let l = distance(u, v);
            let e = [(v[0] - u[0]) / l, (v[1] - u[1]) / l];
            let off = ((p[0] - u[0]) * e[1] - (p[1] - u[1]) * e[0]).abs();
            if !(l > 0.0 && (dir[0] * e[0] + dir[1] * e[1]).abs() >= SAME_SIDE_COS && off <= MIN_PASSAGE_M) {
                return None;
            }
            let (a, b) = (along(u, e, p), along(u, e, q));
            let (lo, hi) = (a.min(b).max(0.0), a.max(b).min(l));
            let at = |t: f64| [u[0] + t * e[0], u[1] + t * e[1]];
            (hi > lo).then(|| (g, [at(lo), at(hi)], hi - lo))
        })
        .max_by(|x, y| x.2.total_cmp(&y.2))
        .map(|(g, e, _)| (g, e))
}

/// Stations of storage faces: one per face, served across its longest storage-access front
/// (the sum of its collinear storage-access edges). A face served from both sides as well,
/// and two cells deep — a double rack that no line split along its flue, or two empty cells
/// back to back seen as one — holds a cell behind each front, half way to its centroid. A
/// front that is k cells of its region long ([`cell_width`]) holds k cells side by side. A
/// front narrower than [`MIN_OPENING_M`] with the face's centroid more than a cell deep
/// behind it — the end of a rack's flue — holds none.
/// Where the region's cell pitch was measured on the grid (`sm:cellPitch`, see
/// [`crate::pitch`]), the cells are what the pitch cuts a run of fronts into, however many
/// faces the decomposition cut them into: each face is served across the front of the
/// longest run it is on, and a run holds a cell wherever it fronts at least
/// [`MIN_FRONTED`] of one of the cells that [`phases`] places along it; without a whole run
/// in the region, a run k pitches long holds k cells. A face fronting a sliver of floor no
/// vehicle reaches is served across the sliver ([`across_sliver`]). In a region without a
/// pitch a front k cells long holds k stations, the cell width being the rule file's
/// (`declared`) or else the one the fronts' lengths say ([`cell_width`]).
/// Each station is served across the link at the middle of its stretch of front. Returns
/// (serving face, storage face, where); `served` maps the faces of the main networks to
/// their nodes.
fn face_stations(
    faces: &Faces,
    links: &[LinkRow],
    served: &BTreeMap<usize, usize>,
    pitches: &BTreeMap<usize, (f64, [f64; 2])>,
    declared: Option<f64>,
) -> Vec<(usize, usize, StationAt)> {
    // the pitch and racks' direction of a face's region, where measured
    let measured = |cell: usize| faces[&cell].1.region.and_then(|r| pitches.get(&r));
    let mut fronts: BTreeMap<usize, Vec<Front>> = BTreeMap::new();
    let gives = |f: usize| has(faces, f, Role::StorageAccess) && served.contains_key(&f);
    // floor giving storage access that no vehicle reaches, and its edges on faces that do
    let mut slivers: BTreeMap<usize, Vec<(usize, Segment)>> = BTreeMap::new();
    for l in links {
        if let ([a, b], [p, q, ..]) = (l.faces, l.edge.as_slice()) {
            for (s, g) in [(a, b), (b, a)] {
                if has(faces, s, Role::StorageAccess) && !served.contains_key(&s) && gives(g) {
                    slivers.entry(s).or_default().push((g, [*p, *q]));
                }
            }
        }
    }
    for l in links.iter().filter(|l| l.connectivity == "storage_access") {
        let [a, b] = l.faces;
        let [p, q] = match l.edge.as_slice() {
            [p, q, ..] => [*p, *q],
            _ => continue,
        };
        let beyond = |s: usize| slivers.get(&s).and_then(|edges| across_sliver(edges, [p, q]));
        let (cell, from_face, [p, q]) = if has(faces, a, Role::Storage) && gives(b) {
            (a, b, [p, q])
        } else if has(faces, b, Role::Storage) && gives(a) {
            (b, a, [p, q])
        } else if let Some((g, e)) = beyond(b).filter(|_| has(faces, a, Role::Storage)) {
            (a, g, e)
        } else if let Some((g, e)) = beyond(a).filter(|_| has(faces, b, Role::Storage)) {
            (b, g, e)
        } else {
            continue;
        };
        let length = distance(p, q);
        if length <= 0.0 {
            continue;
        }
        // where the racks' direction is known, cells open onto the aisles along them; a rack's
        // end faces the cross aisle, and the cells at the end open onto their aisles too
        let axis = measured(cell).map(|&(_, a)| a);
        if axis.is_some_and(|a| ((q[0] - p[0]) * a[0] + (q[1] - p[1]) * a[1]).abs() < SAME_SIDE_COS * length) {
            continue;
        }
        let mid = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
        let c = faces[&cell].1.centroid;
        let mut normal = [(p[1] - q[1]) / length, (q[0] - p[0]) / length];
        if (mid[0] - c[0]) * normal[0] + (mid[1] - c[1]) * normal[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        let across = (local_number(&l.iri), from_face, [p, q]);
        let sides = fronts.entry(cell).or_default();
        match sides.iter_mut().find(|f| f.normal[0] * normal[0] + f.normal[1] * normal[1] > SAME_SIDE_COS) {
            Some(f) => f.links.push(across),
            None => sides.push(Front { normal, links: vec![across] }),
        }
    }
    let pitch = |cell: usize| measured(cell).map(|&(p, _)| p);
    // how long a run each front is on, where the region has a pitch
    let mut run_length: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    let with_pitch = fronts.iter().filter(|(c, _)| pitch(**c).is_some());
    let all: Vec<(usize, usize, &Front)> =
        with_pitch.flat_map(|(&c, sides)| sides.iter().enumerate().map(move |(side, f)| (side, c, f))).collect();
    for r in rows(runs(all)) {
        let (_, _, t0, t1) = r.span();
        for &(side, c, _) in &r.fronts {
            run_length.insert((c, side), t1 - t0);
        }
    }
    // each storage face's main front and, where it is two cells deep, the one opposite
    let mut chosen: Vec<(usize, Vec<&Front>)> = Vec::new();
    for (&cell, sides) in &fronts {
        let reach = |f: &Front| {
            let side = sides.iter().position(|g| std::ptr::eq(g, f)).expect("a front of its face");
            run_length.get(&(cell, side)).copied().unwrap_or(0.0)
        };
        let better = |f: &&Front, g: &&Front| {
            reach(f)
                .total_cmp(&reach(g))
                .then(f.length().total_cmp(&g.length()))
                .then(g.longest().0.cmp(&f.longest().0))
        };
        let Some(main) = sides.iter().max_by(better) else { continue };
        // a rack's flue, or a sliver running into the rack, opens onto the aisle at its end,
        // too narrow for a pallet and far from its middle; the cells along it have their own
        // fronts
        let behind = |p: [f64; 2]| along(main.longest().1, main.normal, p).abs();
        if main.length() < MIN_OPENING_M && behind(faces[&cell].1.centroid) > MIN_CELL_DEPTH_M {
            continue;
        }
        let opposite = sides
            .iter()
            .filter(|f| f.normal[0] * main.normal[0] + f.normal[1] * main.normal[1] < -SAME_SIDE_COS)
            .filter(|f| behind(f.longest().1) >= 2.0 * MIN_CELL_DEPTH_M)
            .max_by(better);
        chosen.push((cell, std::iter::once(main).chain(opposite).collect()));
    }
    let mut per_region: BTreeMap<Option<usize>, Vec<f64>> = BTreeMap::new();
    for (cell, fs) in &chosen {
        let (_, _, t0, t1) = fs[0].span();
        per_region.entry(faces[cell].1.region).or_default().push(t1 - t0);
    }
    let widths: BTreeMap<Option<usize>, Option<f64>> =
        per_region.into_iter().map(|(r, lengths)| (r, cell_width(&lengths))).collect();
    // runs of the chosen fronts where the region has a pitch; elsewhere each front is its own
    let both: BTreeSet<usize> = chosen.iter().filter(|(_, fs)| fs.len() > 1).map(|(c, _)| *c).collect();
    let ordered = chosen.iter().flat_map(|(c, fs)| fs.iter().map(move |f| (*c, *f)));
    let (joined, single): (Vec<_>, Vec<_>) =
        ordered.enumerate().map(|(order, (c, f))| (order, c, f)).partition(|(_, c, _)| pitch(*c).is_some());
    let mut all_runs = rows(runs(joined));
    all_runs.extend(single.into_iter().map(|item| Run { fronts: vec![item] }));
    all_runs.sort_by_key(|r| r.fronts[0].0);
    let tracks: Vec<Option<Track>> = all_runs
        .iter()
        .map(|r| {
            let first = r.fronts[0].1;
            measured(first).map(|&m| Track::of(r, faces[&first].1.region, m))
        })
        .collect();
    let phases = phases(&tracks);
    let mut placed: Vec<Placed> = Vec::new();
    for ((run, track), phase) in all_runs.iter().zip(&tracks).zip(phases) {
        let first = run.fronts[0].1;
        // the grid's pitch, else the rule file's width, else the fronts' lengths
        let width = pitch(first).or(declared).or(widths[&faces[&first].1.region]);
        let (dir, origin, t0, t1) = run.span();
        let at = |t: f64| [origin[0] + t * dir[0], origin[1] + t * dir[1]];
        // (where along the run, where its cell's middle is, how much of the cell it fronts)
        let cells: Vec<(f64, f64, f64)> = match (track, phase) {
            // a station for each cell the run fronts enough of, in the cell's middle or, where
            // it fronts only part of it, at the run's end
            (Some(tr), Some(phase)) => {
                let (p, sign) = (tr.pitch, dir[0] * tr.axis[0] + dir[1] * tr.axis[1]);
                let start = along([0.0, 0.0], tr.axis, at(t0));
                let first_cell = ((tr.s0 - phase) / p).floor() as i64;
                let last_cell = ((tr.s1 - phase) / p).floor() as i64;
                (first_cell..=last_cell)
                    .filter_map(|i| {
                        let b = phase + i as f64 * p;
                        let fronted = tr.s1.min(b + p) - tr.s0.max(b);
                        let centre = t0 + (b + p / 2.0 - start) * sign;
                        (fronted >= MIN_FRONTED * p).then(|| (centre.clamp(t0, t1), centre, fronted))
                    })
                    .collect()
            }
            // else k stations evenly along a run k cells long
            _ => {
                let k = match width {
                    Some(w) if t1 - t0 >= 1.5 * w => ((t1 - t0) / w).round() as usize,
                    _ => 1,
                };
                let step = (t1 - t0) / k as f64;
                (0..k).map(|j| t0 + (j as f64 + 0.5) * step).map(|t| (t, t, step)).collect()
            }
        };
        for (t, centre_t, fronted) in cells {
            // the point of an edge nearest to `t` along the run, and how far it is
            let reach = |e: &Segment| {
                let (a, b) = (along(origin, dir, e[0]), along(origin, dir, e[1]));
                let nearest = t.clamp(a.min(b), a.max(b));
                (nearest, (nearest - t).abs())
            };
            let candidates = run.fronts.iter().flat_map(|(_, c, f)| f.links.iter().map(move |l| (*c, *f, l)));
            let Some((cell, f, &(number, from_face, ref edge))) =
                candidates.min_by(|x, y| reach(&x.2 .2).1.total_cmp(&reach(&y.2 .2).1).then(x.2 .0.cmp(&y.2 .0)))
            else {
                continue;
            };
            // from the middle of the front to the centroid: to the middle of the cell behind it
            let (fdir, forigin, f0, f1) = f.span();
            let middle = [forigin[0] + (f0 + f1) / 2.0 * fdir[0], forigin[1] + (f0 + f1) / 2.0 * fdir[1]];
            let centroid = faces[&cell].1.centroid;
            let inward = if both.contains(&cell) { 0.5 } else { 1.0 };
            let offset = [(centroid[0] - middle[0]) * inward, (centroid[1] - middle[1]) * inward];
            // a row's fronts (where the region has a pitch) lie on lines a step apart: onto
            // the line through `on`
            let onto = |p: [f64; 2], on: [f64; 2]| match pitch(first) {
                Some(_) => {
                    let step = along(p, f.normal, on);
                    [p[0] + step * f.normal[0], p[1] + step * f.normal[1]]
                }
                None => p,
            };
            let (c, m) = (onto(at(t), middle), onto(at(centre_t), middle));
            placed.push(Placed {
                serve: from_face,
                cell,
                mid: onto(at(reach(edge).0), edge[0]),
                position: [c[0] + offset[0], c[1] + offset[1]],
                centre: [m[0] + offset[0], m[1] + offset[1]],
                fronted,
                link: number,
                normal: f.normal,
                dir,
                run_length: t1 - t0,
                pitch: pitch(first),
            });
        }
    }
    // where the pitch says where cells are, two runs can front one cell: a run cut short
    // where it steps back behind a sliver of floor, and the run behind the sliver; or a face
    // at a rack's end, served only across the end. The run fronting more of it, then the
    // longer run, keeps it. Runs facing opposite ways front the two cells of a double rack,
    // back to back across its flue, however near each other their stations come.
    let mut order: Vec<usize> = (0..placed.len()).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (&placed[i], &placed[j]);
        b.fronted.total_cmp(&a.fronted).then(b.run_length.total_cmp(&a.run_length)).then(i.cmp(&j))
    });
    let mut keep = vec![true; placed.len()];
    let mut kept: Vec<usize> = Vec::new();
    for i in order {
        if placed[i].pitch.is_some() {
            let same_cell = |&k: &usize| {
                let (a, b) = (&placed[i], &placed[k]);
                let d = [a.centre[0] - b.centre[0], a.centre[1] - b.centre[1]];
                let e = [a.position[0] - b.position[0], a.position[1] - b.position[1]];
                let (u, v) = (d[0] * b.dir[0] + d[1] * b.dir[1], e[1] * b.dir[0] - e[0] * b.dir[1]);
                let facing = a.normal[0] * b.normal[0] + a.normal[1] * b.normal[1];
                facing > -SAME_SIDE_COS
                    && b.pitch.is_some_and(|p| u.abs() < (p + MIN_CELL_DEPTH_M) / 2.0 && v.abs() < MIN_CELL_DEPTH_M)
            };
            if kept.iter().any(same_cell) {
                keep[i] = false;
                continue;
            }
        }
        kept.push(i);
    }
    let placed: Vec<_> = placed.into_iter().zip(keep).filter(|(_, k)| *k).map(|(p, _)| p).collect();
    // ids: a face with one station is named by it, one with several numbers them
    let mut count: BTreeMap<usize, usize> = BTreeMap::new();
    for p in &placed {
        *count.entry(p.cell).or_default() += 1;
    }
    let mut n: BTreeMap<usize, usize> = BTreeMap::new();
    placed
        .into_iter()
        .map(|p| {
            let (cell, link) = (p.cell, p.link);
            let (id, access) = if count[&cell] > 1 {
                let k = n.entry(cell).or_default();
                *k += 1;
                (format!("{cell}-{}", *k - 1), format!("{link}-{}", *k - 1))
            } else {
                (format!("{cell}"), format!("{link}"))
            };
            (p.serve, cell, StationAt { id, access, mid: p.mid, position: p.position })
        })
        .collect()
}

/// Rack models know where each cell opens onto its aisle: a station per opening with a
/// storage face on one side and, fronting it on the other, a face giving storage access in a
/// main network, however finely the decomposition cut the cell. A thin flue fronts no
/// opening; but where an empty cell behind a cell is seen through, floor fronts the cell's
/// back too: of a cell's openings, the one onto the larger storage-access face, its aisle,
/// serves it. Returns (serving face, storage face, where), in the openings' order.
fn opening_stations(
    faces: &Faces,
    openings: Vec<Opening>,
    served: &BTreeMap<usize, usize>,
) -> Vec<(usize, usize, StationAt)> {
    let mut candidates = Vec::new();
    for o in openings {
        let serve = o.fronts.iter().copied().find(|&f| has(faces, f, Role::StorageAccess) && served.contains_key(&f));
        let cell = o.faces.iter().copied().find(|&f| has(faces, f, Role::Storage));
        let (Some(serve), Some(cell)) = (serve, cell) else { continue };
        let mid = [(o.ends[0][0] + o.ends[1][0]) / 2.0, (o.ends[0][1] + o.ends[1][1]) / 2.0];
        // the cell's side of the opening, a little way in
        let along = [o.ends[1][0] - o.ends[0][0], o.ends[1][1] - o.ends[0][1]];
        let len = along[0].hypot(along[1]).max(1e-9);
        let unit = [along[0] / len, along[1] / len];
        let mut normal = [-unit[1], unit[0]];
        let towards = faces[&cell].1.centroid;
        if (towards[0] - mid[0]) * normal[0] + (towards[1] - mid[1]) * normal[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        let position = [mid[0] + ACCESS_DEPTH_M * normal[0], mid[1] + ACCESS_DEPTH_M * normal[1]];
        candidates.push((serve, cell, StationAt { id: o.id.clone(), access: o.id, mid, position }, unit));
    }
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    order.sort_by(|&i, &j| faces[&candidates[j].0].1.area.total_cmp(&faces[&candidates[i].0].1.area).then(i.cmp(&j)));
    let mut keep = vec![false; candidates.len()];
    for i in order {
        let (_, _, s, unit) = &candidates[i];
        // stations half a metre into a cell from its front and from behind it (its back
        // pillars, or those of the rack behind across the flue) lie closer than that; those
        // of the cells beside it or back to back with it do not
        let same_cell = |(k, _): (usize, &bool)| {
            let (_, _, t, u) = &candidates[k];
            (unit[0] * u[1] - unit[1] * u[0]).abs() < crate::landmarks::PARALLEL_SIN
                && distance(s.position, t.position) < ACCESS_DEPTH_M
        };
        keep[i] = !keep.iter().enumerate().filter(|(_, &k)| k).any(same_cell);
    }
    candidates.into_iter().zip(keep).filter(|(_, k)| *k).map(|((serve, cell, at, _), _)| (serve, cell, at)).collect()
}

impl RouteGraph {
    /// Reads the route graph from a store holding a semantic map (facts in the default graph,
    /// the rules' conclusions in named graphs).
    pub fn from_store(store: &Store) -> Result<Self, String> {
        let faces = faces(store)?;
        let links = links(store)?;
        let has = |f: usize, role: Role| has(&faces, f, role);
        let mut g = RouteGraph::default();
        let mut node_of: BTreeMap<usize, usize> = BTreeMap::new();
        for (&f, (iri, info)) in &faces {
            if info.roles.contains(&Role::Drivable) {
                node_of.insert(f, g.nodes.len());
                g.nodes.push(RouteNode {
                    id: format!("face-{f}"),
                    position: info.centroid,
                    face: iri.clone(),
                    label: info.label.clone(),
                    region: info.region,
                });
            }
        }
        let class = |a: &str, b: &str| if a == b { a.to_string() } else { format!("{}/{}", a.min(b), a.max(b)) };
        let drivable_link = |l: &LinkRow| {
            let [a, b] = l.faces;
            l.connectivity == "connected" && has(a, Role::Drivable) && has(b, Role::Drivable)
        };
        // how wide the way between two faces is: their shared edges may be several
        let mut passage: BTreeMap<[usize; 2], f64> = BTreeMap::new();
        for l in links.iter().filter(|l| drivable_link(l)) {
            if let [p, q, ..] = l.edge[..] {
                *passage.entry(l.faces).or_default() += distance(p, q);
            }
        }
        for l in &links {
            let [a, b] = l.faces;
            if drivable_link(l) && passage.get(&l.faces).is_some_and(|&w| w >= MIN_PASSAGE_M) {
                let (na, nb) = (node_of[&a], node_of[&b]);
                let length = distance(g.nodes[na].position, g.nodes[nb].position);
                let c = class(&g.nodes[na].label, &g.nodes[nb].label);
                for (s, t, sf) in [(na, nb, a), (nb, na, b)] {
                    if l.one_way_from.is_none_or(|x| x == sf) {
                        g.edges.push(RouteEdge { from: s, to: t, length, class: c.clone(), via: l.iri.clone() });
                    }
                }
            }
        }
        g.dropped = g.keep_main_networks();
        // cells are served only from the main networks
        let node_of: BTreeMap<usize, usize> =
            g.nodes.iter().enumerate().map(|(k, n)| (local_number(&n.face), k)).collect();
        let openings = openings(store)?;
        let placed = if openings.is_empty() {
            face_stations(&faces, &links, &node_of, &pitches(store)?, declared_width(store)?)
        } else {
            opening_stations(&faces, openings, &node_of)
        };
        for (serve, cell, at) in placed {
            let (cell_iri, info) = &faces[&cell];
            g.add_station(node_of[&serve], at, cell_iri, &info.label);
        }
        Ok(g)
    }

    /// A station at `s.position`, served from node `serve` through an interaction node a
    /// little way into its face from `s.mid` (towards the face's centroid).
    fn add_station(&mut self, serve: usize, s: StationAt, cell_iri: &str, label: &str) {
        let centre = self.nodes[serve].position;
        let reach = distance(s.mid, centre);
        let t = if reach > 0.0 { (ACCESS_DEPTH_M / reach).min(0.5) } else { 0.0 };
        let position = [s.mid[0] + t * (centre[0] - s.mid[0]), s.mid[1] + t * (centre[1] - s.mid[1])];
        let access = self.nodes.len();
        let from = &self.nodes[serve];
        let node = RouteNode {
            id: format!("access-{}", s.access),
            position,
            face: from.face.clone(),
            label: from.label.clone(),
            region: from.region,
        };
        let (class, via) = (from.label.clone(), from.face.clone());
        self.nodes.push(node);
        let length = distance(position, centre);
        self.edges.push(RouteEdge { from: serve, to: access, length, class: class.clone(), via: via.clone() });
        self.edges.push(RouteEdge { from: access, to: serve, length, class, via });
        let heading = [s.position[0] - position[0], s.position[1] - position[1]];
        self.stations.push(Station {
            id: format!("station-{}", s.id),
            cell: cell_iri.to_string(),
            label: label.to_string(),
            position: s.position,
            theta: heading[1].atan2(heading[0]),
            node: access,
        });
    }

    /// The component of each node when edges within a region join nodes (weakly: either
    /// direction), named by its smallest node.
    fn region_components(&self) -> Vec<usize> {
        let mut sets = Disjoint::new(self.nodes.len());
        for e in &self.edges {
            if self.nodes[e.from].region == self.nodes[e.to].region {
                sets.join(e.from, e.to);
            }
        }
        (0..self.nodes.len()).map(|i| sets.root(i)).collect()
    }

    /// How many parts that do not reach each other the graph of each region has (region
    /// `None`: nodes of faces in no region).
    pub fn components_per_region(&self) -> BTreeMap<Option<usize>, usize> {
        let mut parts: BTreeMap<Option<usize>, BTreeSet<usize>> = BTreeMap::new();
        for (i, c) in self.region_components().into_iter().enumerate() {
            parts.entry(self.nodes[i].region).or_default().insert(c);
        }
        parts.into_iter().map(|(k, v)| (k, v.len())).collect()
    }

    /// Keeps each region's main network — its largest part, the first on a tie — and drops
    /// the fragments no vehicle on it can reach (a patch of floor the rules call corridor in
    /// the middle of a rack, say), with their stations. Returns the nodes dropped.
    fn keep_main_networks(&mut self) -> usize {
        let comp = self.region_components();
        let mut size: BTreeMap<usize, usize> = BTreeMap::new();
        for &c in &comp {
            *size.entry(c).or_default() += 1;
        }
        let mut main: BTreeMap<Option<usize>, usize> = BTreeMap::new();
        for (i, &c) in comp.iter().enumerate() {
            let best = main.entry(self.nodes[i].region).or_insert(c);
            if size[&c] > size[best] || (size[&c] == size[best] && c < *best) {
                *best = c;
            }
        }
        let keep: Vec<bool> = comp.iter().enumerate().map(|(i, c)| main[&self.nodes[i].region] == *c).collect();
        let mut index = vec![usize::MAX; self.nodes.len()];
        let mut k = 0;
        for (i, &kept) in keep.iter().enumerate() {
            if kept {
                index[i] = k;
                k += 1;
            }
        }
        let dropped = self.nodes.len() - k;
        let mut i = 0;
        self.nodes.retain(|_| {
            i += 1;
            keep[i - 1]
        });
        self.edges.retain(|e| keep[e.from] && keep[e.to]);
        for e in &mut self.edges {
            (e.from, e.to) = (index[e.from], index[e.to]);
        }
        self.stations.retain(|s| keep[s.node]);
        for s in &mut self.stations {
            s.node = index[s.node];
        }
        dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wkt_points_read_points_lines_and_polygons() {
        assert_eq!(wkt_points("<https://x/crs> POINT(1.5 -2)"), vec![[1.5, -2.0]]);
        assert_eq!(wkt_points("LINESTRING(0 0, 3 4)"), vec![[0.0, 0.0], [3.0, 4.0]]);
        assert_eq!(wkt_points("<c> POLYGON((0 0, 1 0, 1 1, 0 0))").len(), 4);
        assert!(wkt_points("<c> POINT EMPTY").is_empty());
    }

    #[test]
    fn cell_width_is_the_length_most_fronts_are_multiples_of() {
        // single cells, cells two to a face, and slivers at the rack ends
        let mut fronts = vec![2.7, 2.68, 2.71, 2.69, 2.7, 2.72, 5.4, 5.38, 5.41, 5.4, 0.3, 0.2];
        assert_eq!(cell_width(&fronts), Some(2.72));
        // a hall of faces two cells long throughout: no smaller length to go by
        assert_eq!(cell_width(&[5.4; 10]), Some(5.4));
        // too few fronts, or lengths without a common width
        assert_eq!(cell_width(&fronts[..7]), None);
        fronts = vec![1.0, 1.7, 2.9, 3.6, 4.1, 4.9, 6.3, 7.4, 8.8, 9.5];
        assert_eq!(cell_width(&fronts), None);
    }

    #[test]
    fn local_numbers_order_faces_by_number() {
        assert_eq!(local_number("https://w3id.org/semmap/map/w/face/17"), 17);
        assert!(local_number("https://x/face/9") < local_number("https://x/face/10"));
    }
    /// A front of one link along `[p, q]`, facing `normal`.
    fn front(p: [f64; 2], q: [f64; 2], normal: [f64; 2]) -> Front {
        Front { normal, links: vec![(0, 0, [p, q])] }
    }

    #[test]
    fn fronts_on_a_line_through_a_rounding_boundary_make_one_run() {
        // x = 3.955 rounds to 3.95 or 3.96 by the last bit; the fronts meet end to end
        let (a, b) = (3.955 - 1e-12, 3.955 + 1e-12);
        let fs = [front([a, 0.0], [a, 1.0], [1.0, 0.0]), front([b, 1.0], [b, 2.5], [1.0, 0.0])];
        let joined = runs(fs.iter().enumerate().map(|(i, f)| (i, i, f)).collect());
        assert_eq!(joined.len(), 1);
        // the rack's other side faces the other way, and a front a step behind is another line
        let others = [fs[0].links[0].2, fs[1].links[0].2];
        let back = front(others[0][0], others[0][1], [-1.0, 0.0]);
        let behind = front([a - 0.4, 2.5], [a - 0.4, 3.0], [1.0, 0.0]);
        let items = vec![(0, 0, &fs[0]), (1, 1, &back), (2, 2, &behind)];
        assert_eq!(runs(items).len(), 3);
    }

    #[test]
    fn cells_begin_where_most_whole_runs_say() {
        let track = |s0: f64, s1: f64, across: f64| {
            Some(Track { region: Some(0), pitch: 2.7, axis: [0.0, 1.0], s0, s1, across })
        };
        // two racks of five cells from 1.5 m, and a stretch cut short at both ends that is
        // two pitches long by chance (a boundary at 1.8 m) beside them
        let mut tracks =
            vec![track(1.5, 15.0, 0.0), track(1.5, 15.0, -6.0), track(1.8, 7.2, -3.0), track(4.0, 9.0, 3.0)];
        // beyond a cross aisle, a rack of five cells from -15.2 m, and a stretch beside it along
        // the racks whose nearest whole runs across lie beyond the cross aisle
        tracks.extend([track(-15.2, -1.7, 6.0), track(-6.0, -4.0, 0.0)]);
        let phases = phases(&tracks);
        for (p, want) in phases.iter().zip([1.5, 1.5, 1.5, 1.5, 1.0, 1.0]) {
            assert!((p.unwrap() - want).abs() < 1e-9, "{phases:?}");
        }
        // without whole runs there is nothing to go by
        assert_eq!(super::phases(&[track(4.0, 9.0, 3.0), None]), vec![None, None]);
    }

    #[test]
    fn a_sliver_before_a_cell_is_looked_across() {
        // a cell's edge at x = 9.2 behind a sliver 0.35 m wide, whose edge on the aisle, at
        // x = 9.55, runs along two cells
        let edges = [(7, [[9.55, -15.0], [9.55, -9.6]]), (8, [[9.2, -15.2], [9.55, -15.2]])];
        let (g, [p, q]) = across_sliver(&edges, [[9.2, -14.6], [9.2, -13.1]]).unwrap();
        assert_eq!(g, 7);
        assert!(distance(p, [9.55, -14.6]) < 1e-9 && distance(q, [9.55, -13.1]) < 1e-9, "{p:?} {q:?}");
        // a sliver too wide to be one, or an edge beyond the aisle's
        assert!(across_sliver(&edges, [[8.9, -14.6], [8.9, -13.1]]).is_none());
        assert!(across_sliver(&edges, [[9.2, -9.5], [9.2, -8.0]]).is_none());
    }
}
