//! Oriented gradients of the occupancy map (Sobel), kept only where the map has an edge.

use crate::grid::{occupancy_value, OccupancyGrid};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of the gradient stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GradientParams {
    /// Occupancy given to unknown cells when computing gradients (0 = free, 1 = occupied).
    /// 0.5 makes both free/unknown and unknown/occupied borders count, at half strength.
    pub unknown_as: f64,
    /// Smallest Sobel magnitude kept as an edge point (a clean 0/1 step gives 4 before
    /// smoothing).
    pub min_magnitude: f64,
    /// σ (pixels) of the Gaussian that smooths the map before the gradients that vote for
    /// orientations; it makes the gradient of a rasterised slanted edge point along the
    /// edge's true normal instead of the staircase's 0°, 26.6°, 45°, … directions.
    pub orientation_sigma_px: f64,
    /// Half-width (pixels) of the square window over which the structure tensor of the
    /// orientation gradients is integrated: an edge point votes with its neighbourhood's
    /// dominant direction, weighted by how coherent that neighbourhood is, so blobs and dot
    /// lattices (pallet feet, clutter) do not vote for their accidental diagonals.
    pub tensor_radius_px: usize,
    /// σ (pixels) of the smoothing before the gradients that make radiograms; small, so
    /// that lines keep their exact offsets and the two faces of a thin wall stay apart.
    pub line_sigma_px: f64,
}

impl Default for GradientParams {
    fn default() -> Self {
        Self { unknown_as: 0.5, min_magnitude: 0.5, orientation_sigma_px: 1.5, tensor_radius_px: 3, line_sigma_px: 0.0 }
    }
}

/// A pixel on an edge of the map, with its gradient in the grid frame (y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgePoint {
    pub x: f32,
    pub y: f32,
    pub gx: f32,
    pub gy: f32,
}

impl EdgePoint {
    pub fn magnitude(&self) -> f32 {
        self.gx.hypot(self.gy)
    }
}

/// All edge points of a map, in row-major order, and the size of the map.
#[derive(Debug, Clone)]
pub struct EdgeField {
    pub points: Vec<EdgePoint>,
    pub width: usize,
    pub height: usize,
}

/// Sobel gradients of the occupancy image, smoothed by a Gaussian of σ = `line_sigma_px`,
/// at every pixel where the magnitude reaches `min_magnitude`; border pixels are skipped.
///
/// Complexity O(W·H·(1 + σ)), parallel over rows; the result is in row-major order whatever
/// the number of threads.
pub fn edge_field(grid: &OccupancyGrid, p: &GradientParams) -> EdgeField {
    let (w, h) = (grid.width(), grid.height());
    let occ: Vec<f32> = grid.cells().iter().map(|&v| occupancy_value(v, p.unknown_as) as f32).collect();
    let (gx, gy) = sobel(&gaussian_blur(occ, w, h, p.line_sigma_px), w, h);
    let min = p.min_magnitude as f32;
    let rows: Vec<Vec<EdgePoint>> = (0..h)
        .into_par_iter()
        .map(|r| {
            (0..w)
                .filter_map(|c| {
                    let (x, y) = (gx[r * w + c], gy[r * w + c]);
                    (x.hypot(y) >= min).then(|| EdgePoint {
                        x: c as f32 + 0.5,
                        y: (h - 1 - r) as f32 + 0.5,
                        gx: x,
                        gy: y,
                    })
                })
                .collect()
        })
        .collect();
    EdgeField { points: rows.concat(), width: w, height: h }
}

/// Edge points that vote for orientations: each carries its neighbourhood's dominant gradient
/// direction (the structure tensor's principal axis, summed over the square window of
/// half-width `tensor_radius_px`)
/// with weight |∇I|·coherence, coherence = ((λ1 − λ2)/(λ1 + λ2))².
///
/// Complexity O(W·H·σ) for the smoothing, O(W·H) for the window sums; parallel over rows.
pub fn orientation_field(grid: &OccupancyGrid, p: &GradientParams) -> EdgeField {
    let (w, h) = (grid.width(), grid.height());
    let occ: Vec<f32> = grid.cells().iter().map(|&v| occupancy_value(v, p.unknown_as) as f32).collect();
    let occ = gaussian_blur(occ, w, h, p.orientation_sigma_px);
    let (gx, gy) = sobel(&occ, w, h);
    drop(occ);
    let prod = |f: fn(f32, f32) -> f32| -> Vec<f32> { gx.par_iter().zip(&gy).map(|(&a, &b)| f(a, b)).collect() };
    let r = p.tensor_radius_px;
    let jxx = box_sum(prod(|a, _| a * a), w, h, r);
    let jxy = box_sum(prod(|a, b| a * b), w, h, r);
    let jyy = box_sum(prod(|_, b| b * b), w, h, r);
    let min = p.min_magnitude as f32;
    let rows: Vec<Vec<EdgePoint>> = (0..h)
        .into_par_iter()
        .map(|r| {
            let mut out = Vec::new();
            for c in 0..w {
                let i = r * w + c;
                let m = gx[i].hypot(gy[i]);
                if m < min {
                    continue;
                }
                let (a, b, d) = (jxx[i], jxy[i], jyy[i]);
                let tr = a + d;
                if tr <= 0.0 {
                    continue;
                }
                let disc = ((a - d) * (a - d) + 4.0 * b * b).sqrt();
                let coherence = (disc / tr).powi(2);
                let phi = 0.5 * (2.0 * b).atan2(a - d);
                let wgt = m * coherence;
                out.push(EdgePoint {
                    x: c as f32 + 0.5,
                    y: (h - 1 - r) as f32 + 0.5,
                    gx: wgt * phi.cos(),
                    gy: wgt * phi.sin(),
                });
            }
            out
        })
        .collect();
    EdgeField { points: rows.concat(), width: w, height: h }
}

/// Sobel derivatives of a row-major image in the grid frame (y up); zero on the border.
fn sobel(img: &[f32], w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let mut gx = vec![0.0f32; w * h];
    let mut gy = vec![0.0f32; w * h];
    gx.par_chunks_mut(w).zip(gy.par_chunks_mut(w)).enumerate().for_each(|(r, (ox, oy))| {
        if r == 0 || r + 1 >= h {
            return;
        }
        let (up, mid, dn) = (&img[(r - 1) * w..r * w], &img[r * w..(r + 1) * w], &img[(r + 1) * w..(r + 2) * w]);
        for c in 1..w.saturating_sub(1) {
            ox[c] = (up[c + 1] + 2.0 * mid[c + 1] + dn[c + 1]) - (up[c - 1] + 2.0 * mid[c - 1] + dn[c - 1]);
            // image rows grow downwards; the grid frame's y grows upwards
            oy[c] = (up[c - 1] + 2.0 * up[c] + up[c + 1]) - (dn[c - 1] + 2.0 * dn[c] + dn[c + 1]);
        }
    });
    (gx, gy)
}

/// Sums over the (2r+1)² window around each pixel (clipped at the border), by running sums
/// along rows then columns: O(W·H) whatever r. Sums are in f64 so that the running
/// differences do not drift.
fn box_sum(img: Vec<f32>, w: usize, h: usize, r: usize) -> Vec<f32> {
    if r == 0 {
        return img;
    }
    let mut tmp = vec![0.0f32; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = &img[y * w..(y + 1) * w];
        let mut acc: f64 = src[..r.min(w)].iter().map(|&v| f64::from(v)).sum();
        for x in 0..w {
            if x + r < w {
                acc += f64::from(src[x + r]);
            }
            if x > r {
                acc -= f64::from(src[x - r - 1]);
            }
            row[x] = acc as f32;
        }
    });
    drop(img);
    // columns, a band of columns per task so that reads stay contiguous
    let mut out = vec![0.0f32; w * h];
    const BAND: usize = 64;
    let bands: Vec<(usize, Vec<f32>)> = (0..w.div_ceil(BAND))
        .into_par_iter()
        .map(|b| {
            let (c0, c1) = (b * BAND, ((b + 1) * BAND).min(w));
            let bw = c1 - c0;
            let mut acc = vec![0.0f64; bw];
            let mut col = vec![0.0f32; bw * h];
            for y in 0..r.min(h) {
                for (a, &v) in acc.iter_mut().zip(&tmp[y * w + c0..y * w + c1]) {
                    *a += f64::from(v);
                }
            }
            for y in 0..h {
                if y + r < h {
                    for (a, &v) in acc.iter_mut().zip(&tmp[(y + r) * w + c0..(y + r) * w + c1]) {
                        *a += f64::from(v);
                    }
                }
                if y > r {
                    for (a, &v) in acc.iter_mut().zip(&tmp[(y - r - 1) * w + c0..(y - r - 1) * w + c1]) {
                        *a -= f64::from(v);
                    }
                }
                for (o, &a) in col[y * bw..(y + 1) * bw].iter_mut().zip(&acc) {
                    *o = a as f32;
                }
            }
            (c0, col)
        })
        .collect();
    for (c0, col) in bands {
        let bw = col.len() / h.max(1);
        for y in 0..h {
            out[y * w + c0..y * w + c0 + bw].copy_from_slice(&col[y * bw..(y + 1) * bw]);
        }
    }
    out
}

/// Separable Gaussian blur with edge clamping; parallel over rows and columns.
fn gaussian_blur(img: Vec<f32>, w: usize, h: usize, sigma: f64) -> Vec<f32> {
    if sigma <= 0.0 || w == 0 || h == 0 {
        return img;
    }
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32).collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0.0f32; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = &img[y * w..(y + 1) * w];
        for (x, out) in row.iter_mut().enumerate() {
            *out = k.iter().enumerate().map(|(j, kv)| kv * src[clamp(x as isize + j as isize - r, w)]).sum();
        }
    });
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (j, kv) in k.iter().enumerate() {
            let sy = clamp(y as isize + j as isize - r, h);
            let src = &tmp[sy * w..(sy + 1) * w];
            for (o, s) in row.iter_mut().zip(src) {
                *o += kv * s;
            }
        }
    });
    out
}
