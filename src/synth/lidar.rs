//! A simulated 2-D lidar survey: the robot drives polylines, scans at regular steps, and each
//! beam marks the cells it passes as free and the cell where it ends as occupied (with range
//! noise). A cell hit often enough relative to how often it is passed is occupied, a passed
//! cell free, a never-seen cell unknown — an occupancy grid as SLAM builds one.

use super::SOLID;
use crate::grid::{MapFrame, FREE, OCCUPIED, UNKNOWN};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// The simulated scanner and how it is driven.
#[derive(Debug, Clone, PartialEq)]
pub struct LidarParams {
    /// Beams per 360° scan.
    pub beams: usize,
    /// Maximum range, metres.
    pub max_range_m: f64,
    /// Standard deviation of the range noise, metres.
    pub range_noise_m: f64,
    /// Distance between scans along the path, metres.
    pub step_m: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self { beams: 1440, max_range_m: 20.0, range_noise_m: 0.01, step_m: 1.0 }
    }
}

/// Scan poses every `step` pixels along each polyline (grid frame).
fn poses(paths: &[Vec<[f64; 2]>], step: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for pl in paths {
        for w in pl.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let n = (len / step).ceil().max(1.0) as usize;
            for k in 0..n {
                let t = k as f64 / n as f64;
                out.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
            }
        }
        if let Some(&last) = pl.last() {
            out.push(last);
        }
    }
    out
}

/// Walks the cells of a ray (Amanatides–Woo), calling `visit(cell index, t_enter, t_exit)`
/// until it returns false or `max_t` is passed. Distances in pixels.
fn walk(frame: &MapFrame, o: [f64; 2], d: [f64; 2], max_t: f64, mut visit: impl FnMut(usize, f64, f64) -> bool) {
    let (w, h) = (frame.width as i64, frame.height as i64);
    let (mut ix, mut iy) = (o[0].floor() as i64, o[1].floor() as i64);
    let step = |v: f64| if v > 0.0 { 1 } else { -1 };
    let (sx, sy) = (step(d[0]), step(d[1]));
    let inv = |v: f64| if v.abs() < 1e-12 { f64::INFINITY } else { 1.0 / v.abs() };
    let (dx, dy) = (inv(d[0]), inv(d[1]));
    let first = |p: f64, i: i64, s: i64, delta: f64| {
        if delta.is_infinite() {
            f64::INFINITY
        } else if s > 0 {
            ((i + 1) as f64 - p) * delta
        } else {
            (p - i as f64) * delta
        }
    };
    let (mut tx, mut ty) = (first(o[0], ix, sx, dx), first(o[1], iy, sy, dy));
    let mut t = 0.0;
    while t <= max_t && ix >= 0 && iy >= 0 && ix < w && iy < h {
        let exit = tx.min(ty);
        let idx = ((h - 1 - iy) * w + ix) as usize;
        if !visit(idx, t, exit) {
            return;
        }
        t = exit;
        if tx < ty {
            ix += sx;
            tx += dx;
        } else {
            iy += sy;
            ty += dy;
        }
    }
}

/// Surveys `world` (row-major world cells) from the given paths (grid frame) and returns the
/// occupancy cells. Deterministic: each scan has its own seeded generator and the counts
/// are sums, whatever the order of threads.
pub fn survey_lidar(world: &[u8], frame: &MapFrame, paths: &[Vec<[f64; 2]>], p: &LidarParams, seed: u64) -> Vec<u8> {
    let res = frame.resolution;
    let poses = poses(paths, p.step_m / res);
    let n = world.len();
    let hits: Vec<AtomicU32> = (0..n).map(|_| AtomicU32::new(0)).collect();
    let passes: Vec<AtomicU32> = (0..n).map(|_| AtomicU32::new(0)).collect();
    let max_t = p.max_range_m / res;
    let sigma = (p.range_noise_m / res).max(1e-9);
    poses.par_iter().enumerate().for_each(|(i, &o)| {
        let mut rng =
            rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let noise = Normal::new(0.0, sigma).expect("positive sigma");
        for b in 0..p.beams {
            let a = 2.0 * std::f64::consts::PI * b as f64 / p.beams as f64;
            let d = [a.cos(), a.sin()];
            let mut hit = None;
            walk(frame, o, d, max_t, |idx, t0, _| {
                if world[idx] == SOLID {
                    hit = Some(t0);
                    false
                } else {
                    true
                }
            });
            let end = hit.map(|t| (t + noise.sample(&mut rng)).max(0.0));
            let limit = end.unwrap_or(max_t);
            walk(frame, o, d, limit, |idx, t0, t1| {
                // a beam ends at the surface, or earlier where the noise put it
                if world[idx] == SOLID || (end.is_some() && t0 <= limit && limit < t1) {
                    hits[idx].fetch_add(1, Ordering::Relaxed);
                    return false;
                }
                if t1 <= limit {
                    passes[idx].fetch_add(1, Ordering::Relaxed);
                }
                true
            });
        }
    });
    (0..n)
        .map(|i| {
            let (h, s) = (hits[i].load(Ordering::Relaxed), passes[i].load(Ordering::Relaxed));
            if h > 0 && 4 * h >= s {
                OCCUPIED
            } else if s > 0 {
                FREE
            } else {
                UNKNOWN
            }
        })
        .collect()
}
