//! The arrangement of lines clipped to the map's rectangle as a planar subdivision
//! (vertices, edges, faces, with half-edge traversal), after Kloetzer and Ghita's polygonal
//! decomposition as used in Paper B II-C.
//!
//! Every line is a chord of the rectangle, so the subdivision is connected and every bounded
//! face is a convex polygon. Intersections are computed in floating point and merged when
//! they fall within [`MERGE_EPS`] of each other along a carrier, through a union–find, so
//! three or more lines through one point give one vertex. Lines parallel to each other never
//! intersect (same orientation gives bit-identical directions).

use crate::disjoint::Disjoint;
use crate::structure::Line;
use serde::Serialize;

/// Intersections closer than this along a carrier (pixels) are one vertex.
pub const MERGE_EPS: f64 = 1e-6;

/// Where an edge lies: on a line (its index in [`Subdivision::used_lines`]), or on a side of
/// the map's rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase", tag = "kind", content = "index")]
pub enum Carrier {
    Line(usize),
    /// 0 bottom, 1 right, 2 top, 3 left.
    Boundary(u8),
    /// A cut between two regions (index into the cuts given to [`build_regions`]).
    Cut(usize),
}

/// An edge between two vertices; `faces` holds the face left of v0→v1, then the face right
/// of it (`None` outside the map).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Edge {
    pub vertices: [usize; 2],
    pub carrier: Carrier,
    pub faces: [Option<usize>; 2],
}

/// A bounded face: its vertices counter-clockwise and the edges between them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Face {
    pub vertices: Vec<usize>,
    pub edges: Vec<usize>,
}

/// The planar subdivision S = (V, E, F) of Paper B, in the grid frame (pixels, y up).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Subdivision {
    /// The rectangle subdivided: [x0, y0, x1, y1].
    pub bounds: [f64; 4],
    pub vertices: Vec<[f64; 2]>,
    pub edges: Vec<Edge>,
    pub faces: Vec<Face>,
    /// Indices (into the input lines) of the lines that cross the rectangle.
    pub used_lines: Vec<usize>,
}

impl Subdivision {
    /// N(e): the one or two bounded faces beside an edge.
    pub fn neighbours(&self, e: usize) -> Vec<usize> {
        self.edges[e].faces.iter().flatten().copied().collect()
    }

    /// The polygon of a face, counter-clockwise, in grid-frame pixels.
    pub fn polygon(&self, f: usize) -> Vec<[f64; 2]> {
        self.faces[f].vertices.iter().map(|&v| self.vertices[v]).collect()
    }

    /// Signed area of a face in square pixels (positive: counter-clockwise).
    pub fn area(&self, f: usize) -> f64 {
        polygon_area(&self.polygon(f))
    }
}

/// Shoelace area of a polygon (positive when counter-clockwise).
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

struct Seg {
    p: [f64; 2],
    d: [f64; 2],
    len: f64,
    carrier: Carrier,
}

impl Seg {
    fn at(&self, t: f64) -> [f64; 2] {
        [self.p[0] + self.d[0] * t, self.p[1] + self.d[1] * t]
    }
}

/// Clips an infinite line to the rectangle `b` = [x0, y0, x1, y1] (Liang–Barsky).
fn clip(line: &Line, b: [f64; 4]) -> Option<([f64; 2], [f64; 2], f64)> {
    let d = line.direction();
    let n = line.normal();
    let base = [n[0] * line.rho, n[1] * line.rho];
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for (pd, pp, lo, hi) in [(d[0], base[0], b[0], b[2]), (d[1], base[1], b[1], b[3])] {
        if pd.abs() < 1e-15 {
            if pp < lo || pp > hi {
                return None;
            }
        } else {
            let (a, b) = ((lo - pp) / pd, (hi - pp) / pd);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    let len = t1 - t0;
    if len.is_nan() || len <= 1e-9 {
        return None;
    }
    let p0 = [base[0] + d[0] * t0, base[1] + d[1] * t0];
    Some((p0, d, len))
}

/// The chord of a line across the rectangle `bounds`, if it crosses it.
pub fn chord(line: &Line, bounds: [f64; 4]) -> Option<[[f64; 2]; 2]> {
    clip(line, bounds).map(|(p0, d, len)| [p0, [p0[0] + d[0] * len, p0[1] + d[1] * len]])
}

/// A line within this distance (pixels) of a side of the rectangle and parallel to it is
/// dropped: it would only cut a sliver off the map.
const BORDER_SLIVER: f64 = 1.0;

/// Builds the subdivision of the rectangle `bounds` = [x0, y0, x1, y1] by `lines`.
///
/// Complexity O(L² + V log V) for L lines and V vertices.
pub fn build(lines: &[Line], bounds: [f64; 4]) -> Subdivision {
    build_regions(lines, &vec![0; lines.len()], &[bounds], &[], bounds)
}

/// Builds the subdivision of `bounds` tiled by regions: line `i` runs only inside
/// `rects[region[i]]`, and `cuts` (the segments between the rectangles) are edges too, so
/// that each region is cut by its own lines alone.
pub fn build_regions(
    lines: &[Line],
    region: &[usize],
    rects: &[[f64; 4]],
    cuts: &[[[f64; 2]; 2]],
    bounds: [f64; 4],
) -> Subdivision {
    let (segs, used_lines) = carriers(lines, region, rects, cuts, bounds);
    let (points, mut on_seg) = incidences(&segs, lines, &used_lines, bounds);
    let (vertices, vid) = merged_vertices(&points, &mut on_seg);
    let mut edges = carrier_edges(&segs, &on_seg, &vid);
    let faces = trace_faces(&vertices, &mut edges);
    Subdivision { bounds, vertices, edges, faces, used_lines }
}

/// The segments the subdivision is cut along: the rectangle's sides, the cuts between
/// regions, and each line clipped to its region's rectangle (but for slivers along its
/// sides); and which line each line segment is.
fn carriers(
    lines: &[Line],
    region: &[usize],
    rects: &[[f64; 4]],
    cuts: &[[[f64; 2]; 2]],
    bounds: [f64; 4],
) -> (Vec<Seg>, Vec<usize>) {
    let [x0, y0, x1, y1] = bounds;
    let (w, h) = (x1 - x0, y1 - y0);
    let mut segs: Vec<Seg> = vec![
        Seg { p: [x0, y0], d: [1.0, 0.0], len: w, carrier: Carrier::Boundary(0) },
        Seg { p: [x1, y0], d: [0.0, 1.0], len: h, carrier: Carrier::Boundary(1) },
        Seg { p: [x1, y1], d: [-1.0, 0.0], len: w, carrier: Carrier::Boundary(2) },
        Seg { p: [x0, y1], d: [0.0, -1.0], len: h, carrier: Carrier::Boundary(3) },
    ];
    for (k, [a, b]) in cuts.iter().enumerate() {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if len > 1e-9 {
            segs.push(Seg { p: *a, d: [(b[0] - a[0]) / len, (b[1] - a[1]) / len], len, carrier: Carrier::Cut(k) });
        }
    }
    let mut used_lines = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let rect = rects[region[i]];
        let [rx0, ry0, rx1, ry1] = rect;
        let Some((p0, d, len)) = clip(l, rect) else { continue };
        let p1 = [p0[0] + d[0] * len, p0[1] + d[1] * len];
        let near = |a: f64, b: f64, lo: f64, hi: f64| {
            (a - lo).min(hi - a) < BORDER_SLIVER && (b - lo).min(hi - b) < BORDER_SLIVER
        };
        let sliver =
            (d[0].abs() < 1e-9 && near(p0[0], p1[0], rx0, rx1)) || (d[1].abs() < 1e-9 && near(p0[1], p1[1], ry0, ry1));
        if sliver {
            continue;
        }
        segs.push(Seg { p: p0, d, len, carrier: Carrier::Line(used_lines.len()) });
        used_lines.push(i);
    }
    (segs, used_lines)
}

/// A segment's crossings: (position along it, point).
type Crossings = Vec<(f64, usize)>;

/// Where the segments cross: the points (each the middle of the two segments' closest
/// points), and along each segment, (position, point) of its crossings.
fn incidences(
    segs: &[Seg],
    lines: &[Line],
    used_lines: &[usize],
    [x0, y0, x1, y1]: [f64; 4],
) -> (Vec<[f64; 2]>, Vec<Crossings>) {
    let (w, h) = (x1 - x0, y1 - y0);
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut on_seg: Vec<Crossings> = vec![Vec::new(); segs.len()];
    let eps_t = 1e-9 * x1.abs().max(y1.abs()).max(w).max(h).max(1.0);
    for i in 0..segs.len() {
        for j in i + 1..segs.len() {
            let (a, b) = (&segs[i], &segs[j]);
            if let (Carrier::Line(x), Carrier::Line(y)) = (a.carrier, b.carrier) {
                if lines[used_lines[x]].theta == lines[used_lines[y]].theta {
                    continue;
                }
            }
            let den = a.d[0] * b.d[1] - a.d[1] * b.d[0];
            if den.abs() < 1e-12 {
                continue;
            }
            let q = [b.p[0] - a.p[0], b.p[1] - a.p[1]];
            let ta = (q[0] * b.d[1] - q[1] * b.d[0]) / den;
            let tb = (q[0] * a.d[1] - q[1] * a.d[0]) / den;
            if ta < -eps_t || ta > a.len + eps_t || tb < -eps_t || tb > b.len + eps_t {
                continue;
            }
            let (ta, tb) = (ta.clamp(0.0, a.len), tb.clamp(0.0, b.len));
            let (pa, pb) = (a.at(ta), b.at(tb));
            let r = points.len();
            points.push([(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0]);
            on_seg[i].push((ta, r));
            on_seg[j].push((tb, r));
        }
    }
    (points, on_seg)
}

/// Crossings that coincide along a segment merged into one vertex: the vertices (the mean
/// of their points) and each point's vertex; `on_seg` comes back sorted along each segment.
fn merged_vertices(points: &[[f64; 2]], on_seg: &mut [Crossings]) -> (Vec<[f64; 2]>, Vec<usize>) {
    let mut uf = Disjoint::new(points.len());
    for list in on_seg.iter_mut() {
        list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for k in 1..list.len() {
            if list[k].0 - list[k - 1].0 < MERGE_EPS {
                uf.join(list[k - 1].1, list[k].1);
            }
        }
    }
    let mut vid = vec![usize::MAX; points.len()];
    let mut sums: Vec<([f64; 2], usize)> = Vec::new();
    for r in 0..points.len() {
        let root = uf.root(r);
        if vid[root] == usize::MAX {
            vid[root] = sums.len();
            sums.push(([0.0, 0.0], 0));
        }
        let v = vid[root];
        vid[r] = v;
        sums[v].0[0] += points[r][0];
        sums[v].0[1] += points[r][1];
        sums[v].1 += 1;
    }
    let vertices: Vec<[f64; 2]> = sums.iter().map(|(s, n)| [s[0] / *n as f64, s[1] / *n as f64]).collect();
    (vertices, vid)
}

/// Edges between consecutive vertices of each carrier; the boundary comes first, so a line
/// lying on the boundary adds nothing.
fn carrier_edges(segs: &[Seg], on_seg: &[Crossings], vid: &[usize]) -> Vec<Edge> {
    let mut edges: Vec<Edge> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (si, list) in on_seg.iter().enumerate() {
        let mut seq: Vec<usize> = list.iter().map(|&(_, r)| vid[r]).collect();
        seq.dedup();
        for w2 in seq.windows(2) {
            let (a, b) = (w2[0], w2[1]);
            if a != b && seen.insert((a.min(b), a.max(b))) {
                edges.push(Edge { vertices: [a, b], carrier: segs[si].carrier, faces: [None, None] });
            }
        }
    }
    edges
}

/// The faces the edges bound, traced along half-edges, and each edge's faces on its two
/// sides (none outside the rectangle).
fn trace_faces(vertices: &[[f64; 2]], edges: &mut [Edge]) -> Vec<Face> {
    // Half-edges 2e (v0→v1) and 2e+1 (v1→v0); around each vertex sorted counter-clockwise.
    let nh = edges.len() * 2;
    let origin = |h: usize| edges[h / 2].vertices[h % 2];
    let mut around: Vec<Vec<(f64, usize)>> = vec![Vec::new(); vertices.len()];
    for h in 0..nh {
        let (u, v) = (origin(h), origin(h ^ 1));
        let (pu, pv) = (vertices[u], vertices[v]);
        around[u].push(((pv[1] - pu[1]).atan2(pv[0] - pu[0]), h));
    }
    let mut pos = vec![0usize; nh];
    for list in &mut around {
        list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (k, &(_, h)) in list.iter().enumerate() {
            pos[h] = k;
        }
    }
    // next(h): at h's head, the outgoing half-edge just clockwise of h's twin, so that the
    // traced face lies to the left.
    let next = |h: usize| -> usize {
        let t = h ^ 1;
        let v = origin(t);
        let list = &around[v];
        list[(pos[t] + list.len() - 1) % list.len()].1
    };
    let mut face_of = vec![usize::MAX; nh];
    let mut faces: Vec<Face> = Vec::new();
    const OUTER: usize = usize::MAX - 1;
    for start in 0..nh {
        if face_of[start] != usize::MAX {
            continue;
        }
        let mut cycle = vec![start];
        let mut h = next(start);
        while h != start && cycle.len() <= nh {
            cycle.push(h);
            h = next(h);
        }
        let poly: Vec<[f64; 2]> = cycle.iter().map(|&h| vertices[origin(h)]).collect();
        let id = if polygon_area(&poly) > 0.0 {
            faces.push(Face {
                vertices: cycle.iter().map(|&h| origin(h)).collect(),
                edges: cycle.iter().map(|&h| h / 2).collect(),
            });
            faces.len() - 1
        } else {
            OUTER
        };
        for &h in &cycle {
            face_of[h] = id;
        }
    }
    for (e, edge) in edges.iter_mut().enumerate() {
        let side = |h: usize| (face_of[h] != OUTER).then_some(face_of[h]);
        edge.faces = [side(2 * e), side(2 * e + 1)];
    }
    faces
}
