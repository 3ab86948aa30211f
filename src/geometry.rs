//! The one geometric kernel shared by every stage that turns polygons into pixels.
//!
//! A pixel belongs to a convex polygon when its centre does, with the half-open rule: a
//! centre exactly on an edge belongs to the polygon on the edge's right (larger x), and a
//! centre exactly on a horizontal edge to the polygon above. Two polygons that share an edge
//! and compute its crossings from the same endpoints therefore never share a pixel.

/// A segment by its end points (map metres, or pixels in the grid frame).
pub type Segment = [[f64; 2]; 2];

/// One run of pixels: image row and half-open column range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    pub row: usize,
    pub cols: (usize, usize),
}

/// The pixel spans of a convex polygon given by its edges (each as two endpoints, in any
/// order) in the grid frame (pixels, y up) of a `height` × `width` image.
pub fn convex_spans(edges: &[([f64; 2], [f64; 2])], height: usize, width: usize) -> Vec<Span> {
    let (ymin, ymax) = edges
        .iter()
        .flat_map(|(a, b)| [a[1], b[1]])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| (lo.min(y), hi.max(y)));
    if ymin.is_nan() || ymax.is_nan() || ymin >= ymax {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut j = (ymin - 0.5).ceil().max(0.0) as usize;
    while j < height && (j as f64 + 0.5) < ymax {
        let yc = j as f64 + 0.5;
        let mut xs = [f64::NAN; 2];
        let mut k = 0;
        for &(a, b) in edges {
            let (lo, hi) = if a[1] < b[1] { (a[1], b[1]) } else { (b[1], a[1]) };
            if lo <= yc && yc < hi && k < 2 {
                xs[k] = a[0] + (yc - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                k += 1;
            }
        }
        if k == 2 {
            let (xl, xr) = if xs[0] <= xs[1] { (xs[0], xs[1]) } else { (xs[1], xs[0]) };
            let c0 = (xl - 0.5).ceil().max(0.0) as usize;
            let c1 = ((xr - 0.5).ceil().max(0.0) as usize).min(width);
            if c0 < c1 {
                out.push(Span { row: height - 1 - j, cols: (c0, c1) });
            }
        }
        j += 1;
    }
    out
}

/// Whether a point lies in a convex polygon (either orientation; on an edge counts as in).
pub fn inside_convex(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut sign = 0.0;
    for (i, &a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        let c = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        if c != 0.0 {
            if sign == 0.0 {
                sign = c.signum();
            } else if c.signum() != sign {
                return false;
            }
        }
    }
    true
}

/// The edges of a polygon given by its vertices, closing it.
pub fn polygon_edges(poly: &[[f64; 2]]) -> Vec<([f64; 2], [f64; 2])> {
    (0..poly.len()).map(|i| (poly[i], poly[(i + 1) % poly.len()])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_square_on_pixel_grid() {
        let sq = [[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]];
        let spans = convex_spans(&polygon_edges(&sq), 4, 4);
        // grid rows y=1.5, 2.5 are image rows 2 and 1; columns 1 and 2
        assert_eq!(spans, vec![Span { row: 2, cols: (1, 3) }, Span { row: 1, cols: (1, 3) }]);
    }

    #[test]
    fn two_triangles_partition_a_rectangle() {
        let (a, b, c, d) = ([0.0, 0.0], [7.3, 0.0], [7.3, 5.1], [0.0, 5.1]);
        let diag = (a, c);
        let t1 = vec![(a, b), (b, c), diag];
        let t2 = vec![diag, (c, d), (d, a)];
        let mut hits = [0u8; 8 * 8];
        for t in [&t1, &t2] {
            for s in convex_spans(t, 8, 8) {
                for c in s.cols.0..s.cols.1 {
                    hits[s.row * 8 + c] += 1;
                }
            }
        }
        let covered = hits.iter().filter(|&&h| h == 1).count();
        assert!(hits.iter().all(|&h| h <= 1));
        assert_eq!(covered, 7 * 5);
    }
}
