//! `decomposition.json`, the contract of `semmap decompose` (DESIGN.md §3): coordinates in
//! map-frame metres, orientations in degrees in [−90, 90). The facts are made of it.

use crate::decomposition::{Carrier, Decomposition, Place};
use crate::grid::MapFrame;
use crate::params::Params;
use crate::structure::{Orientations, RegionStructure, Structure};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Why a `decomposition.json` cannot be read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DocumentError {
    /// Not JSON, or not the document's shape.
    #[error("{line}:{column}: {message}")]
    Json { line: usize, column: usize, message: String },
    /// An id out of order, an index that points at nothing, a polygon of fewer than three
    /// corners.
    #[error("{0}")]
    Inconsistent(String),
    /// The file could not be read.
    #[error("{}: {message}", path.display())]
    Unreadable { path: PathBuf, message: String },
    /// The document in the file is not valid (its line and column follow the path).
    #[error("{}:{error}", path.display())]
    In { path: PathBuf, error: Box<DocumentError> },
}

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

/// The map a decomposition was made of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapInfo {
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    pub origin: [f64; 3],
    /// The rectangle that was subdivided (map metres, counter-clockwise); the faces cover it.
    #[serde(default)]
    pub clip: Vec<[f64; 2]>,
}

/// A line of the decomposition, clipped to its region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineDoc {
    pub id: usize,
    pub p0: [f64; 2],
    pub p1: [f64; 2],
    pub orientation_deg: f64,
    /// Signed distance of the line from the map frame's origin along its normal (metres);
    /// taken from `p0` and the orientation when left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    pub importance: f64,
    pub width_px: f64,
}

/// A face with its statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaceDoc {
    pub id: usize,
    pub polygon: Vec<[f64; 2]>,
    /// Indices into `vertices`, counter-clockwise (the corners of `polygon`).
    pub vertices: Vec<usize>,
    /// The edges around the face, in the order of its vertices.
    pub edges: Vec<usize>,
    pub occupancy: f64,
    pub unknown: f64,
    /// Share of its pixels in the unexplored space outside the building (absent in files
    /// of earlier versions: 0).
    #[serde(default)]
    pub exterior: f64,
    pub area: f64,
    pub pixels: usize,
    pub centroid: [f64; 2],
    pub elongation: f64,
    pub open: bool,
    pub place: Place,
    /// The region the face lies in.
    pub region: usize,
}

/// What an edge lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeCarrier {
    Line,
    /// The subdivided rectangle's side.
    Boundary,
    /// A cut between two regions.
    RegionCut,
}

/// An edge with its statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeDoc {
    pub id: usize,
    /// The faces beside it; the second is null on the map's boundary.
    pub faces: [Option<usize>; 2],
    /// Indices into `vertices`.
    pub vertices: [usize; 2],
    pub p0: [f64; 2],
    pub p1: [f64; 2],
    pub occupancy: f64,
    pub cogent: bool,
    pub carrier: EdgeCarrier,
    /// The line it lies on, when `carrier` is `line`.
    pub line: Option<usize>,
    pub length: f64,
}

/// A link of the adjacency graph: the dual of an interior edge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkDoc {
    pub id: usize,
    pub edge: usize,
    pub nodes: [usize; 2],
    pub connected: bool,
}

/// A face that matched a junction template.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JunctionDoc {
    pub face: usize,
    /// "T" or "X".
    #[serde(rename = "type")]
    pub kind: String,
}

/// A region (Paper C II-D), decomposed by its own lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionDoc {
    pub id: usize,
    /// Rectangle, map metres, counter-clockwise.
    pub polygon: Vec<[f64; 2]>,
    pub orientations_deg: Vec<f64>,
}

/// `decomposition.json` (DESIGN.md §3): everything the facts are made of, in map-frame metres,
/// rounded to six decimals. `semmap run` emits its facts from this document, so a
/// decomposition read back from its JSON gives the same facts. A document written by hand may
/// leave out orientations, lines, links, junctions, corridors, regions and parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecompositionDoc {
    pub map: MapInfo,
    #[serde(default)]
    pub orientations_deg: Vec<f64>,
    /// Smoothed histogram height of each orientation relative to the strongest.
    #[serde(default)]
    pub orientation_strengths: Vec<f64>,
    #[serde(default)]
    pub lines: Vec<LineDoc>,
    /// The subdivision's vertices, map metres.
    pub vertices: Vec<[f64; 2]>,
    pub faces: Vec<FaceDoc>,
    pub edges: Vec<EdgeDoc>,
    #[serde(default)]
    pub links: Vec<LinkDoc>,
    #[serde(default)]
    pub junctions: Vec<JunctionDoc>,
    #[serde(default)]
    pub corridors: Vec<Vec<usize>>,
    /// The regions (Paper C II-D), each decomposed by its own lines.
    #[serde(default)]
    pub regions: Vec<RegionDoc>,
    #[serde(default)]
    pub parameters: Params,
}

impl DecompositionDoc {
    /// The document of a decomposition made with orientations `o`, tiled by `regions`, with
    /// parameters `p`.
    pub fn new(d: &Decomposition, o: &Orientations, regions: &[RegionStructure], p: &Params) -> Self {
        let fr = &d.frame;
        let s = &d.subdivision;
        let w = |q: [f64; 2]| world(fr, q);
        let deg = |t: f64| degrees(fr, t);
        let regions = regions
            .iter()
            .enumerate()
            .map(|(id, r)| RegionDoc {
                id,
                polygon: rect_polygon(r.rect).into_iter().map(w).collect(),
                orientations_deg: r.orientations.angles.iter().map(|&a| deg(a)).collect(),
            })
            .collect();
        Self {
            map: MapInfo {
                width: fr.width,
                height: fr.height,
                resolution: fr.resolution,
                origin: fr.origin,
                clip: rect_polygon(s.bounds).into_iter().map(w).collect(),
            },
            orientations_deg: o.angles.iter().map(|&a| deg(a)).collect(),
            orientation_strengths: o.strengths.iter().map(|&v| round6(v)).collect(),
            lines: line_docs(d),
            vertices: s.vertices.iter().map(|&v| w(v)).collect(),
            faces: face_docs(d),
            edges: edge_docs(d),
            links: link_docs(d),
            junctions: junction_docs(d),
            corridors: d.corridors.clone(),
            regions,
            parameters: p.clone(),
        }
    }

    /// The document of a pipeline's decomposition.
    pub fn of(d: &Decomposition, st: &Structure, p: &Params) -> Self {
        Self::new(d, &st.orientations, &st.regions, p)
    }

    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("decomposition serialises") + "\n"
    }

    /// Reads a document back, checking that every index it holds points at something, so that
    /// what is made of it never indexes out of range. Errors name the line and column.
    pub fn from_json(text: &str) -> Result<Self, DocumentError> {
        let doc: Self = serde_json::from_str(text).map_err(|e| {
            let message = e.to_string();
            let at = format!(" at line {} column {}", e.line(), e.column());
            let message = message.strip_suffix(&at).unwrap_or(&message).to_string();
            DocumentError::Json { line: e.line(), column: e.column(), message }
        })?;
        doc.check().map(|()| doc)
    }

    /// [`Self::from_json`] of a file; errors start with the file's path.
    pub fn read(path: &std::path::Path) -> Result<Self, DocumentError> {
        let text = crate::files::read_text(path, 1 << 30)
            .map_err(|e| DocumentError::Unreadable { path: path.to_path_buf(), message: e.to_string() })?;
        Self::from_json(&text).map_err(|e| DocumentError::In { path: path.to_path_buf(), error: Box::new(e) })
    }

    fn check(&self) -> Result<(), DocumentError> {
        let bad = |message: String| Err(DocumentError::Inconsistent(message));
        let (nv, nf, ne, nl) = (self.vertices.len(), self.faces.len(), self.edges.len(), self.lines.len());
        let in_order = |kind: &str, k: usize, id: usize| {
            if id == k {
                Ok(())
            } else {
                bad(format!("{kind}[{k}] has id {id}: ids must count from 0 in order"))
            }
        };
        let within = |what: &str, i: usize, n: usize, of: &str| {
            if i < n {
                Ok(())
            } else {
                bad(format!("{what} refers to {of} {i}, but there are {n}"))
            }
        };
        for (k, f) in self.faces.iter().enumerate() {
            in_order("faces", k, f.id)?;
            let me = format!("face {k}");
            f.vertices.iter().try_for_each(|&v| within(&me, v, nv, "vertex"))?;
            f.edges.iter().try_for_each(|&e| within(&me, e, ne, "edge"))?;
            if f.polygon.len() < 3 {
                return bad(format!("{me}: a polygon needs at least 3 corners"));
            }
            if !self.regions.is_empty() {
                within(&me, f.region, self.regions.len(), "region")?;
            }
        }
        for (k, e) in self.edges.iter().enumerate() {
            in_order("edges", k, e.id)?;
            let me = format!("edge {k}");
            e.vertices.iter().try_for_each(|&v| within(&me, v, nv, "vertex"))?;
            e.faces.iter().flatten().try_for_each(|&f| within(&me, f, nf, "face"))?;
            match (e.carrier, e.line) {
                (EdgeCarrier::Line, Some(l)) => within(&me, l, nl, "line")?,
                (EdgeCarrier::Line, None) => return bad(format!("{me} lies on a line but names none")),
                (_, Some(_)) => return bad(format!("{me} names a line but does not lie on one")),
                _ => {}
            }
        }
        let mut seen = vec![false; ne];
        for (k, l) in self.links.iter().enumerate() {
            in_order("links", k, l.id)?;
            let me = format!("link {k}");
            within(&me, l.edge, ne, "edge")?;
            l.nodes.iter().try_for_each(|&f| within(&me, f, nf, "face"))?;
            if std::mem::replace(&mut seen[l.edge], true) {
                return bad(format!("{me}: edge {} already has a link", l.edge));
            }
        }
        Ok(())
    }

    /// D(e): the link of each edge.
    pub fn edge_links(&self) -> Vec<Option<usize>> {
        let mut out = vec![None; self.edges.len()];
        for l in &self.links {
            out[l.edge] = Some(l.id);
        }
        out
    }
}

/// A grid-frame point in map-frame metres, rounded.
fn world(fr: &MapFrame, q: [f64; 2]) -> [f64; 2] {
    pt(fr.to_world(q))
}

/// A grid-frame direction as a map-frame angle in degrees, rounded.
fn degrees(fr: &MapFrame, t: f64) -> f64 {
    round6(fr.orientation_to_world(t).to_degrees())
}

fn line_docs(d: &Decomposition) -> Vec<LineDoc> {
    let (fr, w) = (&d.frame, |q| world(&d.frame, q));
    d.lines
        .iter()
        .enumerate()
        .map(|(id, l)| {
            let [p0, p1] = d.line_chord(id);
            let (a, theta) = (fr.to_world(p0), fr.orientation_to_world(l.theta));
            LineDoc {
                id,
                p0: w(p0),
                p1: w(p1),
                orientation_deg: degrees(fr, l.theta),
                offset: Some(round6(-theta.sin() * a[0] + theta.cos() * a[1])),
                importance: round6(l.importance),
                width_px: round6(l.width),
            }
        })
        .collect()
}

fn face_docs(d: &Decomposition) -> Vec<FaceDoc> {
    let (s, w) = (&d.subdivision, |q| world(&d.frame, q));
    (0..s.faces.len())
        .map(|f| {
            let st = &d.face_stats[f];
            FaceDoc {
                id: f,
                polygon: s.polygon(f).into_iter().map(w).collect(),
                vertices: s.faces[f].vertices.clone(),
                edges: s.faces[f].edges.clone(),
                occupancy: round6(st.occupancy),
                unknown: round6(st.unknown),
                exterior: round6(st.exterior),
                area: round6(st.area_m2),
                pixels: st.pixels,
                centroid: w(st.centroid),
                elongation: round6(st.elongation),
                open: d.open[f],
                place: d.places[f],
                region: d.face_region[f],
            }
        })
        .collect()
}

fn edge_docs(d: &Decomposition) -> Vec<EdgeDoc> {
    let (s, w) = (&d.subdivision, |q| world(&d.frame, q));
    s.edges
        .iter()
        .enumerate()
        .map(|(e, edge)| {
            let faces = match edge.faces {
                [None, Some(b)] => [Some(b), None],
                other => other,
            };
            let (carrier, line) = match edge.carrier {
                Carrier::Line(i) => (EdgeCarrier::Line, Some(i)),
                Carrier::Boundary(_) => (EdgeCarrier::Boundary, None),
                Carrier::Cut(_) => (EdgeCarrier::RegionCut, None),
            };
            EdgeDoc {
                id: e,
                faces,
                vertices: edge.vertices,
                p0: w(s.vertices[edge.vertices[0]]),
                p1: w(s.vertices[edge.vertices[1]]),
                occupancy: round6(d.edge_stats[e].occupancy),
                cogent: d.cogent[e],
                carrier,
                line,
                length: round6(d.edge_stats[e].length_m),
            }
        })
        .collect()
}

fn link_docs(d: &Decomposition) -> Vec<LinkDoc> {
    let s = &d.subdivision;
    d.link_edge
        .iter()
        .enumerate()
        .map(|(l, &e)| {
            let [a, b] = s.edges[e].faces;
            LinkDoc { id: l, edge: e, nodes: [a.expect("interior"), b.expect("interior")], connected: d.connected[l] }
        })
        .collect()
}

fn junction_docs(d: &Decomposition) -> Vec<JunctionDoc> {
    d.places
        .iter()
        .enumerate()
        .filter_map(|(f, pl)| match pl {
            Place::TJunction => Some(JunctionDoc { face: f, kind: "T".into() }),
            Place::XJunction => Some(JunctionDoc { face: f, kind: "X".into() }),
            _ => None,
        })
        .collect()
}
