//! Range scans simulated in the map and the 13 features of Paper C's Table I (after Mozos,
//! Stachniss and Burgard 2005). Rays march by the distance transform of the blocked cells
//! (occupied or unexplored), so a beam's cost depends on the number of obstacles it passes
//! near, not on the size of the open space it crosses.

use crate::grid::{is_occupied, OccupancyGrid, UNKNOWN};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of the raycast features.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RaycastParams {
    /// Distance between sampled free pixels, metres.
    pub stride_m: f64,
    /// Beams per scan.
    pub beams: usize,
    /// Maximum range, metres.
    pub max_range_m: f64,
    /// Consecutive beams whose lengths differ by more than this (metres) make a gap.
    pub gap_threshold_m: f64,
}

impl Default for RaycastParams {
    fn default() -> Self {
        Self { stride_m: 0.2, beams: 360, max_range_m: 30.0, gap_threshold_m: 1.0 }
    }
}

/// The 13 features of one scan, in the order of [`FEATURE_NAMES`]; lengths in metres.
pub type Features = [f64; 13];

/// Names of the features, in order.
pub const FEATURE_NAMES: [&str; 13] = [
    "beam_mean",
    "beam_std",
    "diff_mean",
    "diff_std",
    "area",
    "perimeter",
    "perimeter2_over_area",
    "gaps",
    "kurtosis",
    "pc1",
    "pc2",
    "pc_ratio",
    "pca_offset",
];

fn blocked(v: u8) -> bool {
    v == UNKNOWN || is_occupied(v)
}

/// Euclidean distance (pixels) from every cell to the nearest blocked cell (Felzenszwalb and
/// Huttenlocher's exact transform, separable, O(W·H)); row-major.
pub fn distance_transform(grid: &OccupancyGrid) -> Vec<f32> {
    let (w, h) = (grid.width(), grid.height());
    const INF: f64 = 1e20;
    let f: Vec<f64> = grid.cells().iter().map(|&v| if blocked(v) { 0.0 } else { INF }).collect();
    // columns, then rows, of squared distances
    let mut cols = vec![0.0f64; w * h];
    let col_results: Vec<Vec<f64>> =
        (0..w).into_par_iter().map(|c| edt_1d(&(0..h).map(|r| f[r * w + c]).collect::<Vec<_>>())).collect();
    for (c, col) in col_results.iter().enumerate() {
        for (r, v) in col.iter().enumerate() {
            cols[r * w + c] = *v;
        }
    }
    let rows: Vec<Vec<f64>> = (0..h).into_par_iter().map(|r| edt_1d(&cols[r * w..(r + 1) * w])).collect();
    rows.into_iter().flatten().map(|v| v.sqrt() as f32).collect()
}

/// The 1-D squared distance transform of a sampled function (lower envelope of parabolas).
fn edt_1d(f: &[f64]) -> Vec<f64> {
    let n = f.len();
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0: the new parabola replaces the first
                v[0] = q;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *out = (q as f64 - p as f64).powi(2) + f[p];
    }
    d
}

/// A scan from grid-frame point `o`: the length (pixels) of each beam, marching by the
/// distance transform until a blocked cell, the map's edge or `max_px`.
pub fn scan(grid: &OccupancyGrid, dt: &[f32], o: [f64; 2], beams: usize, max_px: f64) -> Vec<f64> {
    let frame = grid.frame();
    let w = frame.width;
    (0..beams)
        .map(|b| {
            let a = 2.0 * std::f64::consts::PI * b as f64 / beams as f64;
            let d = [a.cos(), a.sin()];
            let mut t = 0.0;
            loop {
                let p = [o[0] + d[0] * t, o[1] + d[1] * t];
                let Some((r, c)) = frame.cell_at(p) else { return t.min(max_px) };
                let clear = f64::from(dt[r * w + c]);
                if clear < 0.5 || t >= max_px {
                    return t.min(max_px);
                }
                // the nearest blocked cell centre is `clear` away from this cell's centre
                t += (clear - 1.0).max(0.5);
            }
        })
        .collect()
}

/// Free pixels every `stride` pixels (grid-frame centres), row-major.
pub fn sample_origins(grid: &OccupancyGrid, stride_px: usize) -> Vec<[f64; 2]> {
    let s = stride_px.max(1);
    let mut out = Vec::new();
    for r in (0..grid.height()).step_by(s) {
        for c in (0..grid.width()).step_by(s) {
            if !blocked(grid.get(r, c)) {
                out.push(grid.frame().cell_center(r, c));
            }
        }
    }
    out
}

/// The 13 features at each origin (parallel, in the order of `origins`).
pub fn features(grid: &OccupancyGrid, dt: &[f32], origins: &[[f64; 2]], p: &RaycastParams) -> Vec<Features> {
    let res = grid.frame().resolution;
    let max_px = p.max_range_m / res;
    origins
        .par_iter()
        .map(|&o| {
            let lengths: Vec<f64> = scan(grid, dt, o, p.beams, max_px).into_iter().map(|l| l * res).collect();
            scan_features(&lengths, p.gap_threshold_m)
        })
        .collect()
}

/// The features of one scan given its beam lengths (metres), beams evenly spaced over 360°.
pub fn scan_features(lengths: &[f64], gap_threshold: f64) -> Features {
    let n = lengths.len().max(1) as f64;
    let mean = lengths.iter().sum::<f64>() / n;
    let var = lengths.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / n;
    let std = var.sqrt();
    let m = lengths.len();
    let diffs: Vec<f64> = (0..m).map(|i| (lengths[(i + 1) % m] - lengths[i]).abs()).collect();
    let dmean = diffs.iter().sum::<f64>() / n;
    let dstd = (diffs.iter().map(|d| (d - dmean).powi(2)).sum::<f64>() / n).sqrt();
    let gaps = diffs.iter().filter(|&&d| d > gap_threshold).count() as f64;
    let kurtosis =
        if var > 0.0 { lengths.iter().map(|l| (l - mean).powi(4)).sum::<f64>() / n / (var * var) - 3.0 } else { 0.0 };
    let pts: Vec<[f64; 2]> = lengths
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n;
            [l * a.cos(), l * a.sin()]
        })
        .collect();
    let area = crate::decomposition::polygon_area(&pts).abs();
    let perimeter: f64 = (0..m)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % m]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum();
    let ratio = if area > 0.0 { perimeter * perimeter / area } else { 0.0 };
    let (cx, cy) = (pts.iter().map(|p| p[0]).sum::<f64>() / n, pts.iter().map(|p| p[1]).sum::<f64>() / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in &pts {
        sxx += (p[0] - cx).powi(2);
        syy += (p[1] - cy).powi(2);
        sxy += (p[0] - cx) * (p[1] - cy);
    }
    let (sxx, syy, sxy) = (sxx / n, syy / n, sxy / n);
    let tr = sxx + syy;
    let disc = ((sxx - syy).powi(2) / 4.0 + sxy * sxy).sqrt();
    let (l1, l2) = ((tr / 2.0 + disc).max(0.0), (tr / 2.0 - disc).max(0.0));
    let (pc1, pc2) = (l1.sqrt(), l2.sqrt());
    let pc_ratio = if pc2 > 1e-9 { pc1 / pc2 } else { pc1 / 1e-9 };
    [mean, std, dmean, dstd, area, perimeter, ratio, gaps, kurtosis, pc1, pc2, pc_ratio, cx.hypot(cy)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{MapFrame, FREE, OCCUPIED};

    fn grid(w: usize, h: usize, free: impl Fn(f64, f64) -> bool) -> OccupancyGrid {
        let frame = MapFrame { resolution: 0.05, origin: [0.0; 3], width: w, height: h };
        let cells = (0..w * h)
            .map(|i| {
                let (r, c) = (i / w, i % w);
                let p = frame.cell_center(r, c);
                if free(p[0], p[1]) {
                    FREE
                } else {
                    OCCUPIED
                }
            })
            .collect();
        OccupancyGrid::new(frame, cells)
    }

    #[test]
    fn distance_transform_is_exact_on_a_point() {
        let g = grid(21, 21, |x, y| !((x - 10.5).abs() < 0.5 && (y - 10.5).abs() < 0.5));
        let dt = distance_transform(&g);
        // the blocked cell is at row 10, col 10
        assert_eq!(dt[10 * 21 + 10], 0.0);
        assert!((dt[10 * 21 + 13] - 3.0).abs() < 1e-6);
        assert!((dt[14 * 21 + 13] - 5.0).abs() < 1e-6);
    }

    #[test]
    fn a_circle_gives_its_radius_and_area() {
        let r = 100.0; // pixels: 5 m
        let g = grid(240, 240, |x, y| (x - 120.0).hypot(y - 120.0) < r);
        let dt = distance_transform(&g);
        let f = features(&g, &dt, &[[120.0, 120.0]], &RaycastParams::default())[0];
        let (radius, tol) = (r * 0.05, 0.05);
        assert!((f[0] - radius).abs() < tol, "mean beam {} vs r {radius}", f[0]);
        assert!(f[1] < 0.05, "std {}", f[1]);
        let area = std::f64::consts::PI * radius * radius;
        assert!((f[4] - area).abs() / area < 0.03, "area {} vs {area}", f[4]);
        // the raster edge makes beam lengths jitter by half a pixel, which lengthens the outline
        assert!((f[5] / (2.0 * std::f64::consts::PI * radius) - 1.0).abs() < 0.05, "perimeter {}", f[5]);
        assert_eq!(f[7], 0.0, "no gaps");
        assert!((f[11] - 1.0).abs() < 0.05, "round: PC1/PC2 {}", f[11]);
        assert!(f[12] < 0.05, "centred: offset {}", f[12]);
    }

    #[test]
    fn a_corridor_is_elongated() {
        // 2 m wide, 40 m long
        let g = grid(840, 60, |x, y| (10.0..830.0).contains(&x) && (10.0..50.0).contains(&y));
        let dt = distance_transform(&g);
        let f = features(&g, &dt, &[[420.0, 30.0]], &RaycastParams::default())[0];
        assert!(f[11] > 5.0, "PC1/PC2 {}", f[11]);
        assert!(f[1] > 3.0, "beam lengths vary a lot in a corridor: {}", f[1]);
        assert!(f[7] >= 2.0, "gaps at the corridor's walls: {}", f[7]);
    }

    #[test]
    fn marching_matches_a_fine_walk() {
        let g = grid(200, 150, |x, y| {
            (x - 120.0).hypot(y - 70.0) >= 15.0 && (5.0..195.0).contains(&x) && (5.0..145.0).contains(&y)
        });
        let dt = distance_transform(&g);
        let fast = scan(&g, &dt, [40.0, 40.0], 72, 1000.0);
        for (b, &t) in fast.iter().enumerate() {
            let a = 2.0 * std::f64::consts::PI * b as f64 / 72.0;
            let mut s = 0.0;
            while let Some((r, c)) = g.frame().cell_at([40.0 + a.cos() * s, 40.0 + a.sin() * s]) {
                if blocked(g.get(r, c)) {
                    break;
                }
                s += 0.05;
            }
            assert!((t - s).abs() < 1.5, "beam {b}: {t} vs {s}");
        }
    }
}
