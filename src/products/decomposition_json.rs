//! `decomposition.json`, the contract of `semmap decompose` (DESIGN.md §3): coordinates in
//! map-frame metres, orientations in degrees in [−90, 90).

use crate::decomposition::{Carrier, Decomposition, Place};
use crate::params::Params;
use crate::pipeline::Structure;
use serde::Serialize;

/// Rounds to six decimals so that outputs stay short and stable.
pub fn round6(v: f64) -> f64 {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// The corners of a rectangle [x0, y0, x1, y1], counter-clockwise from (x0, y0).
pub fn rect_polygon([x0, y0, x1, y1]: [f64; 4]) -> [[f64; 2]; 4] {
    [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn pt(p: [f64; 2]) -> [f64; 2] {
    [round6(p[0]), round6(p[1])]
}

#[derive(Serialize)]
struct MapInfo {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 3],
    /// The rectangle that was subdivided (map metres, counter-clockwise); the faces cover it.
    clip: Vec<[f64; 2]>,
}

#[derive(Serialize)]
struct LineOut {
    id: usize,
    p0: [f64; 2],
    p1: [f64; 2],
    orientation_deg: f64,
    importance: f64,
    width_px: f64,
}

#[derive(Serialize)]
struct FaceOut {
    id: usize,
    polygon: Vec<[f64; 2]>,
    occupancy: f64,
    unknown: f64,
    area: f64,
    pixels: usize,
    centroid: [f64; 2],
    elongation: f64,
    open: bool,
    place: Place,
    /// The region the face lies in.
    region: usize,
}

#[derive(Serialize)]
struct EdgeOut {
    id: usize,
    faces: [Option<usize>; 2],
    p0: [f64; 2],
    p1: [f64; 2],
    occupancy: f64,
    cogent: bool,
    line: Option<usize>,
    length: f64,
}

#[derive(Serialize)]
struct LinkOut {
    id: usize,
    edge: usize,
    nodes: [usize; 2],
    connected: bool,
}

#[derive(Serialize)]
struct JunctionOut {
    face: usize,
    #[serde(rename = "type")]
    kind: &'static str,
}

#[derive(Serialize)]
struct DecompositionOut {
    map: MapInfo,
    orientations_deg: Vec<f64>,
    /// Smoothed histogram height of each orientation relative to the strongest.
    orientation_strengths: Vec<f64>,
    lines: Vec<LineOut>,
    faces: Vec<FaceOut>,
    edges: Vec<EdgeOut>,
    links: Vec<LinkOut>,
    junctions: Vec<JunctionOut>,
    corridors: Vec<Vec<usize>>,
    /// The regions (Paper C II-D), each decomposed by its own lines.
    regions: Vec<RegionOut>,
    parameters: Params,
}

#[derive(Serialize)]
struct RegionOut {
    id: usize,
    /// Rectangle, map metres, counter-clockwise.
    polygon: Vec<[f64; 2]>,
    orientations_deg: Vec<f64>,
}

/// The decomposition as the JSON document of DESIGN.md §3.
pub fn decomposition_json(d: &Decomposition, st: &Structure, p: &Params) -> serde_json::Value {
    let o = &st.orientations;
    let fr = &d.frame;
    let s = &d.subdivision;
    let w = |q: [f64; 2]| pt(fr.to_world(q));
    let deg = |t: f64| round6(fr.orientation_to_world(t).to_degrees());
    let lines = d
        .lines
        .iter()
        .enumerate()
        .map(|(id, l)| {
            let [p0, p1] = d.line_chord(id);
            LineOut {
                id,
                p0: w(p0),
                p1: w(p1),
                orientation_deg: deg(l.theta),
                importance: round6(l.importance),
                width_px: round6(l.width),
            }
        })
        .collect();
    let faces = (0..s.faces.len())
        .map(|f| {
            let st = &d.face_stats[f];
            FaceOut {
                id: f,
                polygon: s.polygon(f).into_iter().map(w).collect(),
                occupancy: round6(st.occupancy),
                unknown: round6(st.unknown),
                area: round6(st.area_m2),
                pixels: st.pixels,
                centroid: w(st.centroid),
                elongation: round6(st.elongation),
                open: d.open[f],
                place: d.places[f],
                region: d.face_region[f],
            }
        })
        .collect();
    let regions = st
        .regions
        .iter()
        .enumerate()
        .map(|(id, r)| RegionOut {
            id,
            polygon: rect_polygon(r.rect).into_iter().map(w).collect(),
            orientations_deg: r.orientations.angles.iter().map(|&a| deg(a)).collect(),
        })
        .collect();
    let edges = s
        .edges
        .iter()
        .enumerate()
        .map(|(e, edge)| {
            let faces = match edge.faces {
                [None, Some(b)] => [Some(b), None],
                other => other,
            };
            EdgeOut {
                id: e,
                faces,
                p0: w(s.vertices[edge.vertices[0]]),
                p1: w(s.vertices[edge.vertices[1]]),
                occupancy: round6(d.edge_stats[e].occupancy),
                cogent: d.cogent[e],
                line: match edge.carrier {
                    Carrier::Line(i) => Some(i),
                    Carrier::Boundary(_) | Carrier::Cut(_) => None,
                },
                length: round6(d.edge_stats[e].length_m),
            }
        })
        .collect();
    let links = d
        .link_edge
        .iter()
        .enumerate()
        .map(|(l, &e)| {
            let [a, b] = s.edges[e].faces;
            LinkOut { id: l, edge: e, nodes: [a.expect("interior"), b.expect("interior")], connected: d.connected[l] }
        })
        .collect();
    let junctions = d
        .places
        .iter()
        .enumerate()
        .filter_map(|(f, pl)| match pl {
            Place::TJunction => Some(JunctionOut { face: f, kind: "T" }),
            Place::XJunction => Some(JunctionOut { face: f, kind: "X" }),
            _ => None,
        })
        .collect();
    let out = DecompositionOut {
        map: MapInfo {
            width: fr.width,
            height: fr.height,
            resolution: fr.resolution,
            origin: fr.origin,
            clip: rect_polygon(s.bounds).into_iter().map(w).collect(),
        },
        orientations_deg: o.angles.iter().map(|&a| deg(a)).collect(),
        orientation_strengths: o.strengths.iter().map(|&v| round6(v)).collect(),
        lines,
        faces,
        edges,
        links,
        regions,
        junctions,
        corridors: d.corridors.clone(),
        parameters: p.clone(),
    };
    serde_json::to_value(out).expect("decomposition serialises")
}
