//! Member pixels M(f) and the occupancy functions O(f), O(e) of Paper B II-C.
//!
//! A pixel belongs to the face containing its centre ([`crate::geometry::convex_spans`]);
//! a shared edge's crossings are computed from its canonical vertex order, so the faces
//! partition the pixels exactly.

use super::arrangement::{polygon_area, Subdivision};
use crate::geometry::convex_spans;
pub use crate::geometry::Span;
use crate::grid::{exterior_mask, occupancy_value, OccupancyGrid, UNKNOWN};
use rayon::prelude::*;
use serde::Serialize;

/// Statistics of a face.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaceStats {
    /// |M(f)|, member pixels.
    pub pixels: usize,
    /// O(f): mean occupancy of the known member pixels in [0, 1] (0 when none is known).
    pub occupancy: f64,
    /// Fraction of member pixels that are unknown.
    pub unknown: f64,
    /// Fraction of member pixels that are exterior: unknown and joined to the map's border
    /// through unknown pixels (`exterior_mask`).
    pub exterior: f64,
    /// Polygon area in square metres.
    pub area_m2: f64,
    /// Polygon centroid, grid frame.
    pub centroid: [f64; 2],
    /// Ratio of the polygon's principal axes, ≥ 1 (1 for a square, large for a corridor).
    pub elongation: f64,
}

/// The width and length of a rectangle with a face's area and elongation: a wall cut into
/// pieces by the lines crossing it stays thin however short its pieces, and a strip across an
/// aisle is as long as the aisle is wide, however small its area.
pub fn rectangle_sides(area: f64, elongation: f64) -> (f64, f64) {
    let e = elongation.max(1.0);
    ((area / e).sqrt(), (area * e).sqrt())
}

/// Statistics of an edge.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgeStats {
    /// O(e): mean over samples along the edge of the more occupied of the two pixels each
    /// sample touches (unknown counted as `unknown_as`).
    pub occupancy: f64,
    /// Length in metres.
    pub length_m: f64,
}

/// Member pixels of every face, as row spans.
pub fn face_spans(s: &Subdivision, height: usize, width: usize) -> Vec<Vec<Span>> {
    (0..s.faces.len()).into_par_iter().map(|f| spans_of(s, f, height, width)).collect()
}

fn spans_of(s: &Subdivision, f: usize, height: usize, width: usize) -> Vec<Span> {
    // each boundary edge by its canonical endpoints, so that neighbours agree to the bit
    let edges: Vec<([f64; 2], [f64; 2])> = s.faces[f]
        .edges
        .iter()
        .map(|&e| {
            let [a, b] = s.edges[e].vertices;
            (s.vertices[a], s.vertices[b])
        })
        .collect();
    convex_spans(&edges, height, width)
}

/// The face of every pixel (row-major), `u32::MAX` where no face covers it.
pub fn face_raster(spans: &[Vec<Span>], height: usize, width: usize) -> Vec<u32> {
    let mut r = vec![u32::MAX; height * width];
    for (f, list) in spans.iter().enumerate() {
        for sp in list {
            r[sp.row * width + sp.cols.0..sp.row * width + sp.cols.1].fill(f as u32);
        }
    }
    r
}

/// O(f), unknown and exterior fractions, area, centroid and elongation of every face.
pub fn face_stats(s: &Subdivision, spans: &[Vec<Span>], grid: &OccupancyGrid) -> Vec<FaceStats> {
    let w = grid.width();
    let cells = grid.cells();
    let exterior = exterior_mask(grid);
    let area_px = grid.frame().cell_area();
    spans
        .par_iter()
        .enumerate()
        .map(|(f, list)| {
            let (mut n, mut unknown, mut occ_sum, mut known, mut outside) = (0usize, 0usize, 0u64, 0usize, 0usize);
            for sp in list {
                let run = sp.row * w + sp.cols.0..sp.row * w + sp.cols.1;
                for (&v, &out) in cells[run.clone()].iter().zip(&exterior[run]) {
                    n += 1;
                    outside += usize::from(out);
                    if v == UNKNOWN {
                        unknown += 1;
                    } else {
                        known += 1;
                        occ_sum += u64::from(v.min(100));
                    }
                }
            }
            let poly = s.polygon(f);
            let (centroid, elongation) = shape(&poly);
            FaceStats {
                pixels: n,
                occupancy: if known > 0 { occ_sum as f64 / (100.0 * known as f64) } else { 0.0 },
                unknown: if n > 0 { unknown as f64 / n as f64 } else { 1.0 },
                exterior: if n > 0 { outside as f64 / n as f64 } else { 1.0 },
                area_m2: polygon_area(&poly) * area_px,
                centroid,
                elongation,
            }
        })
        .collect()
}

/// Centroid and principal-axis ratio of a polygon, from its area moments.
fn shape(poly: &[[f64; 2]]) -> ([f64; 2], f64) {
    let n = poly.len();
    let o = poly[0];
    let (mut a, mut cx, mut cy, mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let (x0, y0, x1, y1) = (p[0] - o[0], p[1] - o[1], q[0] - o[0], q[1] - o[1]);
        let c = x0 * y1 - x1 * y0;
        a += c;
        cx += (x0 + x1) * c;
        cy += (y0 + y1) * c;
        ixx += (y0 * y0 + y0 * y1 + y1 * y1) * c;
        iyy += (x0 * x0 + x0 * x1 + x1 * x1) * c;
        ixy += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * c;
    }
    a /= 2.0;
    if a.abs() < 1e-12 {
        return (o, 1.0);
    }
    cx /= 6.0 * a;
    cy /= 6.0 * a;
    // second moments about the centroid
    let sxx = iyy / 12.0 / a - cx * cx;
    let syy = ixx / 12.0 / a - cy * cy;
    let sxy = ixy / 24.0 / a - cx * cy;
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(1e-12));
    ([cx + o[0], cy + o[1]], (l1 / l2).sqrt())
}

/// O(e) and length of every edge. The edge is sampled every half pixel; each sample counts
/// the more occupied of the two pixels it touches (one on either side), so an edge that runs
/// along an occupied boundary is occupied, while one that crosses open floor is not.
pub fn edge_stats(s: &Subdivision, grid: &OccupancyGrid, unknown_as: f64) -> Vec<EdgeStats> {
    let frame = grid.frame();
    s.edges
        .par_iter()
        .map(|e| {
            let (a, b) = (s.vertices[e.vertices[0]], s.vertices[e.vertices[1]]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            let nrm = if len > 0.0 { [-dy / len * 0.5, dx / len * 0.5] } else { [0.0, 0.0] };
            let steps = ((len / 0.5).ceil() as usize).max(1);
            let (mut sum, mut count) = (0.0, 0usize);
            for k in 0..steps {
                let t = (k as f64 + 0.5) / steps as f64;
                let p = [a[0] + dx * t, a[1] + dy * t];
                let side = |sgn: f64| frame.cell_at([p[0] + sgn * nrm[0], p[1] + sgn * nrm[1]]);
                let touched = [side(-1.0), side(1.0)].into_iter().flatten();
                let occ = touched.map(|(r, c)| occupancy_value(grid.get(r, c), unknown_as)).fold(f64::NAN, f64::max);
                if !occ.is_nan() {
                    sum += occ;
                    count += 1;
                }
            }
            EdgeStats { occupancy: if count > 0 { sum / count as f64 } else { 0.0 }, length_m: len * frame.resolution }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{MapFrame, FREE, OCCUPIED};

    #[test]
    fn exterior_is_unknown_space_that_reaches_the_border() {
        // 9 × 7, unknown around a walled room that holds floor and a pocket of unknown (the
        // inside of a rack); one gap in the wall lets the outside in at the far corner
        let rows = ["?????????", "?#######?", "?#..#??#?", "?#..#??#?", "?#.....#?", "?#######?", "?????????"];
        let cells: Vec<u8> = rows
            .iter()
            .flat_map(|r| {
                r.bytes().map(|b| match b {
                    b'#' => OCCUPIED,
                    b'.' => FREE,
                    _ => UNKNOWN,
                })
            })
            .collect();
        let frame = MapFrame { resolution: 0.05, origin: [0.0, 0.0, 0.0], width: 9, height: 7 };
        let mask = exterior_mask(&OccupancyGrid::new(frame, cells.clone()));
        let at = |r: usize, c: usize| mask[r * 9 + c];
        assert!(at(0, 0) && at(6, 8) && at(3, 0), "the ring outside the wall");
        assert!(!at(2, 5) && !at(3, 6), "the pocket inside the room");
        assert!(!at(2, 2) && !at(1, 1), "floor and wall are never exterior");
        // a gap in the wall (4-connected) joins the pocket to the outside
        let mut open = cells;
        open[2 * 9 + 7] = UNKNOWN;
        let mask = exterior_mask(&OccupancyGrid::new(frame, open));
        assert!(mask[2 * 9 + 5] && mask[3 * 9 + 6]);
    }
}
