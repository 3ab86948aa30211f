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
    /// σ (pixels) of the smoothing before the gradients that make radiograms; small, so
    /// that lines keep their exact offsets and the two faces of a thin wall stay apart.
    pub line_sigma_px: f64,
}

impl Default for GradientParams {
    fn default() -> Self {
        Self { unknown_as: 0.5, min_magnitude: 0.5, orientation_sigma_px: 2.0, line_sigma_px: 0.0 }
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

/// Sobel gradients of the occupancy image smoothed by a Gaussian of σ = `sigma` pixels;
/// pixels at the border of the image are skipped.
///
/// Complexity O(W·H·σ), parallel over rows; the result is in row-major order whatever the
/// number of threads.
pub fn edge_field(grid: &OccupancyGrid, p: &GradientParams, sigma: f64) -> EdgeField {
    let (w, h) = (grid.width(), grid.height());
    let occ: Vec<f32> =
        grid.cells().iter().map(|&v| occupancy_value(v, p.unknown_as) as f32).collect();
    let occ = gaussian_blur(occ, w, h, sigma);
    let min = p.min_magnitude as f32;
    let rows: Vec<Vec<EdgePoint>> = (1..h.saturating_sub(1))
        .into_par_iter()
        .map(|r| {
            let mut out = Vec::new();
            let (up, mid, dn) = (&occ[(r - 1) * w..r * w], &occ[r * w..(r + 1) * w], &occ[(r + 1) * w..(r + 2) * w]);
            for c in 1..w - 1 {
                let gx = (up[c + 1] + 2.0 * mid[c + 1] + dn[c + 1]) - (up[c - 1] + 2.0 * mid[c - 1] + dn[c - 1]);
                // image rows grow downwards; the grid frame's y grows upwards
                let gy = (up[c - 1] + 2.0 * up[c] + up[c + 1]) - (dn[c - 1] + 2.0 * dn[c] + dn[c + 1]);
                if gx.abs() + gy.abs() >= min && gx.hypot(gy) >= min {
                    out.push(EdgePoint {
                        x: c as f32 + 0.5,
                        y: (h - 1 - r) as f32 + 0.5,
                        gx,
                        gy,
                    });
                }
            }
            out
        })
        .collect();
    EdgeField { points: rows.concat(), width: w, height: h }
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
