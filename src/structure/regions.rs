//! Region segmentation (Paper C II-D): blocks of the map with their own texture — racks in
//! another orientation, an office wing — found without supervision so that each can be
//! decomposed along its own dominant orientations.
//!
//! A bank of Gabor filters (5 wavelengths × 8 orientations, after Bigun) is applied to the
//! occupancy at a coarse cell size; the local energy of each response is a 40-dimensional
//! texture feature, reduced by PCA and clustered by k-means. The clusters are then fitted with
//! rectangles by guillotine cuts: a cut is made where the mix of clusters on its two sides
//! differs most, so regions are axis-aligned boxes that tile the map (the cell decomposition
//! needs a partition; Paper C fits the regions with bounding boxes).

use crate::grid::{is_occupied, OccupancyGrid, UNKNOWN};
use linfa::prelude::*;
use linfa_clustering::KMeans;
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256Plus;
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use serde::{Deserialize, Serialize};

/// Parameters of region segmentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegionParams {
    /// Segment at all; without it the whole map is one region.
    pub enabled: bool,
    /// Size of the coarse cells the filters run on, metres.
    pub cell_m: f64,
    /// Wavelengths of the filter bank, metres (Paper C: 5 frequency channels).
    pub wavelengths_m: Vec<f64>,
    /// Orientation channels (Paper C: 8).
    pub orientations: usize,
    /// Principal components kept: as many as explain this share of the variance...
    pub pca_variance: f64,
    /// ...but at most this many.
    pub max_components: usize,
    /// k of k-means on the texture features.
    pub clusters: usize,
    pub seed: u64,
    /// A region's sides are at least this long, metres.
    pub min_side_m: f64,
    /// A cut is made where the cluster mixes of its two sides differ by at least this total
    /// variation distance (0: identical mixes, 1: disjoint).
    pub min_separation: f64,
    /// Neighbouring regions whose dominant orientations agree within this (degrees) are one.
    pub merge_tolerance_deg: f64,
}

impl Default for RegionParams {
    fn default() -> Self {
        Self {
            enabled: true,
            cell_m: 0.4,
            wavelengths_m: vec![0.8, 1.6, 3.2, 6.4, 12.8],
            orientations: 8,
            pca_variance: 0.95,
            max_components: 8,
            clusters: 3,
            seed: 11,
            min_side_m: 15.0,
            min_separation: 0.6,
            merge_tolerance_deg: 2.0,
        }
    }
}

/// A guillotine partition of a rectangle (grid frame, pixels: [x0, y0, x1, y1]).
#[derive(Debug, Clone, PartialEq)]
pub enum Partition {
    Leaf([f64; 4]),
    /// Cut at `at` across x (`vertical`) or y; `parts` are the low side, then the high side.
    /// Every position in `range` separates the textures as well (a gap between two halls).
    Cut {
        rect: [f64; 4],
        vertical: bool,
        at: f64,
        range: [f64; 2],
        parts: Box<[Partition; 2]>,
    },
}

impl Partition {
    pub fn rect(&self) -> [f64; 4] {
        match self {
            Partition::Leaf(r) | Partition::Cut { rect: r, .. } => *r,
        }
    }

    /// The leaves' rectangles, low side first.
    pub fn leaves(&self) -> Vec<[f64; 4]> {
        match self {
            Partition::Leaf(r) => vec![*r],
            Partition::Cut { parts, .. } => parts.iter().flat_map(Partition::leaves).collect(),
        }
    }

    /// The cut segments, each once.
    pub fn cuts(&self) -> Vec<[[f64; 2]; 2]> {
        match self {
            Partition::Leaf(_) => Vec::new(),
            Partition::Cut { rect, vertical, at, parts, .. } => {
                let seg = if *vertical { [[*at, rect[1]], [*at, rect[3]]] } else { [[rect[0], *at], [rect[2], *at]] };
                std::iter::once(seg).chain(parts.iter().flat_map(Partition::cuts)).collect()
            }
        }
    }

    /// Merges sibling leaves for which `same` holds, bottom up, until none does.
    pub fn merge(self, same: &mut dyn FnMut([f64; 4], [f64; 4]) -> bool) -> Partition {
        match self {
            Partition::Leaf(r) => Partition::Leaf(r),
            Partition::Cut { rect, vertical, at, range, parts } => {
                let [a, b] = *parts;
                let (a, b) = (a.merge(same), b.merge(same));
                match (&a, &b) {
                    (Partition::Leaf(ra), Partition::Leaf(rb)) if same(*ra, *rb) => Partition::Leaf(rect),
                    _ => Partition::Cut { rect, vertical, at, range, parts: Box::new([a, b]) },
                }
            }
        }
    }

    /// Moves each cut between two leaves to `place(vertical, range, low, high)` (clamped to
    /// its range), where `low` and `high` are the leaves' rectangles before the move.
    pub fn refine(self, place: &mut dyn FnMut(bool, [f64; 2], [f64; 4], [f64; 4]) -> f64) -> Partition {
        match self {
            Partition::Leaf(r) => Partition::Leaf(r),
            Partition::Cut { rect, vertical, at, range, parts } => {
                let [a, b] = *parts;
                let (a, b) = (a.refine(place), b.refine(place));
                if let (Partition::Leaf(ra), Partition::Leaf(rb)) = (&a, &b) {
                    let at = place(vertical, range, *ra, *rb).clamp(range[0], range[1]);
                    let (lo, hi) = sides(rect, vertical, at);
                    return Partition::Cut {
                        rect,
                        vertical,
                        at,
                        range,
                        parts: Box::new([Partition::Leaf(lo), Partition::Leaf(hi)]),
                    };
                }
                Partition::Cut { rect, vertical, at, range, parts: Box::new([a, b]) }
            }
        }
    }
}

/// Cut positions whose separation is within this of the best separate the textures as well:
/// across a gap between halls the mix changes only by the little that lies in the gap.
const PLATEAU: f64 = 0.05;

/// The two sides of a rectangle cut at `at`: low, then high.
fn sides(rect: [f64; 4], vertical: bool, at: f64) -> ([f64; 4], [f64; 4]) {
    if vertical {
        ([rect[0], rect[1], at, rect[3]], [at, rect[1], rect[2], rect[3]])
    } else {
        ([rect[0], rect[1], rect[2], at], [rect[0], at, rect[2], rect[3]])
    }
}

/// The texture clusters of the coarse cells: `labels[r * width + c]` (image rows, top first),
/// `None` where the cell is mostly unexplored.
#[derive(Debug, Clone)]
pub struct Texture {
    pub width: usize,
    pub height: usize,
    /// Grid pixels per coarse cell.
    pub cell_px: usize,
    pub labels: Vec<Option<u8>>,
}

/// Gabor texture features, PCA and k-means over the coarse cells of a map.
pub fn texture(grid: &OccupancyGrid, p: &RegionParams) -> Texture {
    let s = ((p.cell_m / grid.frame().resolution).round() as usize).max(1);
    let (w, h) = (grid.width().div_ceil(s), grid.height().div_ceil(s));
    let (occ, known) = coarse(grid, s, w, h);
    let feats = orientation_profiles(gabor_energy(&occ, w, h, p, grid.frame().resolution * s as f64), p.orientations);
    let cells: Vec<usize> = (0..w * h).filter(|&i| known[i] >= 0.5).collect();
    let mut labels = vec![None; w * h];
    if cells.len() < p.clusters.max(1) * 4 || feats.is_empty() {
        return Texture { width: w, height: h, cell_px: s, labels };
    }
    let x = pca(&cells.iter().map(|&i| feats.iter().map(|f| f[i]).collect()).collect::<Vec<Vec<f64>>>(), p);
    let k = p.clusters.max(1);
    let step = cells.len().div_ceil(40_000);
    let rows: Vec<usize> = (0..cells.len()).step_by(step).collect();
    let fit = ndarray::Array2::from_shape_fn((rows.len(), x[0].len()), |(i, j)| x[rows[i]][j]);
    let Ok(model) = KMeans::params_with_rng(k, Xoshiro256Plus::seed_from_u64(p.seed))
        .n_runs(3)
        .max_n_iterations(200)
        .tolerance(1e-4)
        .fit(&DatasetBase::from(fit))
    else {
        return Texture { width: w, height: h, cell_px: s, labels };
    };
    let c = model.centroids();
    for (n, &i) in cells.iter().enumerate() {
        let d = |j: usize| (0..x[n].len()).map(|q| (x[n][q] - c[[j, q]]).powi(2)).sum::<f64>();
        labels[i] = (0..k).min_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b))).map(|j| j as u8);
    }
    Texture { width: w, height: h, cell_px: s, labels }
}

/// Occupied and known fractions per coarse cell.
fn coarse(grid: &OccupancyGrid, s: usize, w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let mut occ = vec![0.0f32; w * h];
    let mut known = vec![0.0f32; w * h];
    let mut n = vec![0.0f32; w * h];
    for r in 0..grid.height() {
        for c in 0..grid.width() {
            let i = (r / s) * w + c / s;
            let v = grid.get(r, c);
            n[i] += 1.0;
            // unexplored counts half: rack interiors a lidar never sees still show the
            // racks' stripes, and the background beyond the walls stays flat
            if v == UNKNOWN {
                occ[i] += 0.5;
            } else {
                known[i] += 1.0;
                occ[i] += f32::from(u8::from(is_occupied(v)));
            }
        }
    }
    for i in 0..w * h {
        occ[i] /= n[i].max(1.0);
        known[i] /= n[i].max(1.0);
    }
    (occ, known)
}

/// ln of the local energy of each Gabor channel, per coarse cell: one vector per channel.
/// The filters are Gaussians in the frequency domain centred on each channel's frequency
/// (one octave wide), so one forward transform of the map serves all 40 channels.
fn gabor_energy(occ: &[f32], w: usize, h: usize, p: &RegionParams, cell_m: f64) -> Vec<Vec<f64>> {
    let longest = p.wavelengths_m.iter().copied().fold(0.0, f64::max) / cell_m;
    let pad = (longest * 2.0).ceil() as usize;
    let (pw, ph) = (w + 2 * pad, h + 2 * pad);
    let mut spectrum = vec![Complex::new(0.0f32, 0.0); pw * ph];
    for r in 0..h {
        for c in 0..w {
            spectrum[(r + pad) * pw + c + pad].re = occ[r * w + c];
        }
    }
    let mut planner = FftPlanner::<f32>::new();
    fft2(&mut spectrum, pw, ph, &mut planner, false);
    let freq = |k: usize, n: usize| if k <= n / 2 { k as f64 / n as f64 } else { (k as f64 - n as f64) / n as f64 };
    let channels: Vec<(f64, f64)> = p
        .wavelengths_m
        .iter()
        .flat_map(|&l| (0..p.orientations.max(1)).map(move |o| (l, o)))
        .map(|(l, o)| (cell_m / l, std::f64::consts::PI * o as f64 / p.orientations.max(1) as f64))
        .collect();
    // the channels are independent: filtered in parallel, collected in channel order
    channels
        .par_iter()
        .map(|&(f0, theta)| {
            let (u0, v0) = (f0 * theta.cos(), f0 * theta.sin());
            let sigma = f0 * 0.3;
            // the Gaussian is separable: one exponential per column and per row, not per bin
            let gauss = |d: f64| (-(d * d) / (2.0 * sigma * sigma)).exp();
            let gu: Vec<f64> = (0..pw).map(|c| gauss(freq(c, pw) - u0)).collect();
            let gv: Vec<f64> = (0..ph).map(|r| gauss(freq(r, ph) - v0)).collect();
            let mut resp: Vec<Complex<f32>> = spectrum
                .chunks(pw)
                .zip(&gv)
                .flat_map(|(row, &g)| row.iter().zip(&gu).map(move |(z, &h)| z * (g * h) as f32))
                .collect();
            let mut planner = FftPlanner::<f32>::new();
            fft2(&mut resp, pw, ph, &mut planner, true);
            let mag: Vec<f32> = (0..h)
                .flat_map(|r| (0..w).map(move |c| (r, c)))
                .map(|(r, c)| resp[(r + pad) * pw + c + pad].norm())
                .collect();
            // local energy over about one wavelength
            let radius = ((1.0 / f0) / 2.0).ceil() as usize;
            box_blur(&mag, w, h, radius.max(1)).into_iter().map(|e| (1e-3 + f64::from(e)).ln()).collect()
        })
        .collect()
}

/// Each scale's log energies relative to their mean over the orientations, then the means
/// themselves: racks in two directions differ in how their energy spreads over orientations
/// far more than in how much of it there is, which would otherwise dominate the variance.
fn orientation_profiles(mut log_energy: Vec<Vec<f64>>, orientations: usize) -> Vec<Vec<f64>> {
    let o = orientations.max(1);
    let n = log_energy.first().map_or(0, Vec::len);
    let mut means = Vec::new();
    for scale in log_energy.chunks_mut(o) {
        let mean: Vec<f64> = (0..n).map(|i| scale.iter().map(|c| c[i]).sum::<f64>() / o as f64).collect();
        for c in scale.iter_mut() {
            c.iter_mut().zip(&mean).for_each(|(v, m)| *v -= m);
        }
        means.push(mean);
    }
    log_energy.extend(means);
    log_energy
}

/// In-place 2-D FFT of a row-major `w` × `h` array (inverse scaled by 1/(w·h)).
fn fft2(data: &mut [Complex<f32>], w: usize, h: usize, planner: &mut FftPlanner<f32>, inverse: bool) {
    let (row, col) = if inverse {
        (planner.plan_fft_inverse(w), planner.plan_fft_inverse(h))
    } else {
        (planner.plan_fft_forward(w), planner.plan_fft_forward(h))
    };
    data.par_chunks_mut(w).for_each(|r| row.process(r));
    let mut t = vec![Complex::new(0.0, 0.0); w * h];
    for r in 0..h {
        for c in 0..w {
            t[c * h + r] = data[r * w + c];
        }
    }
    t.par_chunks_mut(h).for_each(|c| col.process(c));
    let scale = if inverse { 1.0 / (w * h) as f32 } else { 1.0 };
    for r in 0..h {
        for c in 0..w {
            data[r * w + c] = t[c * h + r] * scale;
        }
    }
}

/// Mean over a (2r+1)² box, clamped at the edges; separable running sums.
fn box_blur(v: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let pass = |src: &[f32], n: usize, stride: usize, lines: usize, step: usize| -> Vec<f32> {
        let mut out = vec![0.0; src.len()];
        for l in 0..lines {
            let at = |k: usize| l * step + k * stride;
            let mut prefix = vec![0.0f64; n + 1];
            for k in 0..n {
                prefix[k + 1] = prefix[k] + f64::from(src[at(k)]);
            }
            for k in 0..n {
                let (a, b) = (k.saturating_sub(r), (k + r + 1).min(n));
                out[at(k)] = ((prefix[b] - prefix[a]) / (b - a) as f64) as f32;
            }
        }
        out
    };
    let rows = pass(v, w, 1, h, w);
    pass(&rows, h, w, w, 1)
}

/// The standardised features projected on their leading principal components.
fn pca(x: &[Vec<f64>], p: &RegionParams) -> Vec<Vec<f64>> {
    let (n, d) = (x.len(), x[0].len());
    let mean: Vec<f64> = (0..d).map(|j| x.iter().map(|v| v[j]).sum::<f64>() / n as f64).collect();
    let std: Vec<f64> =
        (0..d).map(|j| (x.iter().map(|v| (v[j] - mean[j]).powi(2)).sum::<f64>() / n as f64).sqrt().max(1e-9)).collect();
    let z: Vec<Vec<f64>> = x.iter().map(|v| (0..d).map(|j| (v[j] - mean[j]) / std[j]).collect()).collect();
    let mut cov = nalgebra::DMatrix::<f64>::zeros(d, d);
    for v in &z {
        for a in 0..d {
            for b in a..d {
                cov[(a, b)] += v[a] * v[b];
            }
        }
    }
    for a in 0..d {
        for b in a..d {
            cov[(a, b)] /= n as f64;
            cov[(b, a)] = cov[(a, b)];
        }
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]).then(a.cmp(&b)));
    let total: f64 = eig.eigenvalues.iter().map(|v| v.max(0.0)).sum::<f64>().max(1e-12);
    let mut keep = 0;
    let mut acc = 0.0;
    while keep < order.len().min(p.max_components.max(1)) && acc < p.pca_variance * total {
        acc += eig.eigenvalues[order[keep]].max(0.0);
        keep += 1;
    }
    let axes: Vec<Vec<f64>> = order[..keep.max(1)]
        .iter()
        .map(|&k| {
            let col: Vec<f64> = eig.eigenvectors.column(k).iter().copied().collect();
            // an eigenvector's sign is arbitrary: fix it so the projection is reproducible
            let big = col.iter().copied().fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
            col.iter().map(|v| if big < 0.0 { -v } else { *v }).collect()
        })
        .collect();
    z.iter().map(|v| axes.iter().map(|a| a.iter().zip(v).map(|(p, q)| p * q).sum()).collect()).collect()
}

/// Fits the texture clusters inside `bounds` (grid frame) with guillotine cuts.
pub fn partition(t: &Texture, frame_height: usize, bounds: [f64; 4], p: &RegionParams, resolution: f64) -> Partition {
    let k = t.labels.iter().flatten().map(|&l| l as usize + 1).max().unwrap_or(0);
    let s = t.cell_px as f64;
    // bounds in coarse cells (columns, image rows)
    let c0 = (bounds[0] / s).floor().max(0.0) as usize;
    let c1 = ((bounds[2] / s).ceil() as usize).min(t.width);
    let r0 = (((frame_height as f64 - bounds[3]) / s).floor().max(0.0)) as usize;
    let r1 = (((frame_height as f64 - bounds[1]) / s).ceil() as usize).min(t.height);
    let min_cells = ((p.min_side_m / resolution) / s).ceil() as usize;
    let to_x = |c: usize| (c as f64 * s).clamp(bounds[0], bounds[2]);
    let to_y = |r: usize| (frame_height as f64 - r as f64 * s).clamp(bounds[1], bounds[3]);
    split(t, k, [c0, r0, c1, r1], bounds, min_cells.max(1), p.min_separation, &to_x, &to_y)
}

#[allow(clippy::too_many_arguments)]
fn split(
    t: &Texture,
    k: usize,
    cells: [usize; 4],
    rect: [f64; 4],
    min_cells: usize,
    min_sep: f64,
    to_x: &dyn Fn(usize) -> f64,
    to_y: &dyn Fn(usize) -> f64,
) -> Partition {
    let [c0, r0, c1, r1] = cells;
    if k < 2 || c1 <= c0 || r1 <= r0 {
        return Partition::Leaf(rect);
    }
    // label counts per column and per row of the block
    let (mut per_col, mut per_row) = (vec![vec![0u32; k]; c1 - c0], vec![vec![0u32; k]; r1 - r0]);
    for r in r0..r1 {
        for c in c0..c1 {
            if let Some(l) = t.labels[r * t.width + c] {
                per_col[c - c0][l as usize] += 1;
                per_row[r - r0][l as usize] += 1;
            }
        }
    }
    let best = |lines: &[Vec<u32>]| -> Option<(f64, usize, usize, usize)> {
        let total: Vec<f64> = (0..k).map(|j| lines.iter().map(|v| f64::from(v[j])).sum()).collect();
        let all: f64 = total.iter().sum();
        let mut low = vec![0.0; k];
        let mut scores = Vec::new();
        for (i, v) in lines.iter().enumerate() {
            for j in 0..k {
                low[j] += f64::from(v[j]);
            }
            let cut = i + 1;
            if cut < min_cells || lines.len() - cut < min_cells {
                continue;
            }
            let (nl, nh) = (low.iter().sum::<f64>(), all - low.iter().sum::<f64>());
            // both sides must hold a fair share of what was explored
            if nl < 0.1 * all || nh < 0.1 * all {
                continue;
            }
            let tv = 0.5 * (0..k).map(|j| (low[j] / nl - (total[j] - low[j]) / nh).abs()).sum::<f64>();
            scores.push((tv, cut));
        }
        let top = scores.iter().map(|s| s.0).fold(f64::NEG_INFINITY, f64::max);
        // the middle of the plateau of best cuts (a gap between halls, not its edge), and the
        // plateau itself
        let plateau: Vec<usize> = scores.iter().filter(|s| s.0 >= top - PLATEAU).map(|s| s.1).collect();
        (!plateau.is_empty()).then(|| (top, plateau[plateau.len() / 2], plateau[0], plateau[plateau.len() - 1]))
    };
    let v = best(&per_col);
    let h = best(&per_row);
    let choice = match (v, h) {
        (Some(a), Some(b)) => Some(if a.0 >= b.0 { (true, a) } else { (false, b) }),
        (Some(a), None) => Some((true, a)),
        (None, Some(b)) => Some((false, b)),
        (None, None) => None,
    };
    match choice {
        Some((vertical, (tv, cut, first, last))) if tv >= min_sep => {
            let (low_cells, high_cells, at, range) = if vertical {
                ([c0, r0, c0 + cut, r1], [c0 + cut, r0, c1, r1], to_x(c0 + cut), [to_x(c0 + first), to_x(c0 + last)])
            } else {
                // image rows grow downwards: the rows above the cut are the high side in y
                ([c0, r0 + cut, c1, r1], [c0, r0, c1, r0 + cut], to_y(r0 + cut), [to_y(r0 + last), to_y(r0 + first)])
            };
            let (low_rect, high_rect) = sides(rect, vertical, at);
            let (lo, hi) = if vertical { (rect[0], rect[2]) } else { (rect[1], rect[3]) };
            if at <= lo + 1.0 || at >= hi - 1.0 {
                return Partition::Leaf(rect);
            }
            let low = split(t, k, low_cells, low_rect, min_cells, min_sep, to_x, to_y);
            let high = split(t, k, high_cells, high_rect, min_cells, min_sep, to_x, to_y);
            Partition::Cut { rect, vertical, at, range, parts: Box::new([low, high]) }
        }
        _ => Partition::Leaf(rect),
    }
}
