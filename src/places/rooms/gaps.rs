//! Gaps in walls along scan lines: where a room is closed, and which gaps are wide enough
//! for doors.

use super::RoomSpec;
use crate::grid::OccupancyGrid;
use rayon::prelude::*;

/// A gap closed along a scan line: its pixels and length.
pub(super) struct Gap {
    pub(super) pixels: Vec<usize>,
    pub(super) length_m: f64,
}

/// Scans the grid along every line of direction `theta` (grid frame, radians) one pixel
/// apart, closing the gaps in walls into `barrier` and returning those wide enough for doors.
pub(super) fn scan(
    grid: &OccupancyGrid,
    is_free: &[bool],
    theta: f64,
    spec: &RoomSpec,
    barrier: &mut [bool],
) -> Vec<Gap> {
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let res = grid.frame().resolution;
    // image coordinates (x right, y down): the direction and the normal of the scan lines
    let u = [theta.cos(), -theta.sin()];
    let v = [theta.sin(), theta.cos()];
    let corners = [[0.0, 0.0], [w as f64, 0.0], [0.0, h as f64], [w as f64, h as f64]];
    let span = |a: [f64; 2]| {
        let p: Vec<f64> = corners.iter().map(|c| c[0] * a[0] + c[1] * a[1]).collect();
        (
            p.iter().copied().fold(f64::INFINITY, f64::min).floor(),
            p.iter().copied().fold(f64::NEG_INFINITY, f64::max).ceil(),
        )
    };
    let ((s0, s1), along) = (span(v), span(u));
    let thick = (spec.wall_thickness_max / res + 1e-9).floor().clamp(1.0, w.max(h) as f64) as i64;
    let lines = ScanLines { w, h, u, v, along, is_free, thick, jamb: spec.door_jamb_min / res, res, spec };
    // the lines are independent: each finds its gaps, in parallel, in the order of the lines
    let count = (s1 - s0).max(0.0) as usize + 1;
    let found: Vec<Vec<Gap>> = (0..count).into_par_iter().map(|n| lines.gaps(&lines.samples(s0 + n as f64))).collect();
    let mut doors = Vec::new();
    for g in found.into_iter().flatten() {
        for &i in &g.pixels {
            barrier[i] = true;
        }
        if g.length_m >= spec.door_width_min {
            doors.push(g);
        }
    }
    doors
}

/// The scan lines of one direction over the grid (image coordinates, x right, y down).
struct ScanLines<'a> {
    w: i64,
    h: i64,
    /// The lines' direction and normal.
    u: [f64; 2],
    v: [f64; 2],
    /// The range of positions along a line that covers the grid.
    along: (f64, f64),
    is_free: &'a [bool],
    /// A wall's greatest thickness and a door jamb's least length, pixels.
    thick: i64,
    jamb: f64,
    res: f64,
    spec: &'a RoomSpec,
}

/// A sample of a scan line: its position along the line, its pixel and its point.
type Sample = (f64, usize, [f64; 2]);

impl ScanLines<'_> {
    fn pixel(&self, x: f64, y: f64) -> Option<usize> {
        let (c, r) = (x.floor() as i64, y.floor() as i64);
        (c >= 0 && r >= 0 && c < self.w && r < self.h).then(|| (r * self.w + c) as usize)
    }

    /// Whether free floor lies across the line within a wall's thickness of point (x, y).
    fn near_free(&self, x: f64, y: f64) -> bool {
        let v = self.v;
        (1..=self.thick).any(|k| {
            let k = k as f64;
            [1.0, -1.0]
                .iter()
                .any(|&sg| self.pixel(x + sg * k * v[0], y + sg * k * v[1]).is_some_and(|i| self.is_free[i]))
        })
    }

    /// The pixels of the line at offset `s`, each once, in order.
    fn samples(&self, s: f64) -> Vec<Sample> {
        let (u, v) = (self.u, self.v);
        let mut line: Vec<Sample> = Vec::new();
        let mut t = self.along.0;
        while t <= self.along.1 {
            let (x, y) = (s * v[0] + t * u[0] + 0.5, s * v[1] + t * u[1] + 0.5);
            if let Some(i) = self.pixel(x, y) {
                if line.last().is_none_or(|l| l.1 != i) {
                    line.push((t, i, [x, y]));
                }
            }
            t += 1.0;
        }
        line
    }

    /// How far the wall runs along the line over the samples `idx`, from the gap outwards
    /// (enough once it reaches a jamb).
    fn wall(&self, line: &[Sample], idx: &mut dyn Iterator<Item = usize>) -> f64 {
        let mut first = None;
        let mut last = 0.0;
        for j in idx {
            let (tj, _, p) = line[j];
            if !self.near_free(p[0], p[1]) {
                break;
            }
            let f0 = *first.get_or_insert(tj);
            last = (tj - f0).abs() + 1.0;
            if last >= self.jamb {
                break;
            }
        }
        last
    }

    /// The gaps of one line: free runs no wider than a door, with wall on both sides.
    fn gaps(&self, line: &[Sample]) -> Vec<Gap> {
        let is_free = self.is_free;
        // runs of free and of other samples: (first, past the last)
        let mut runs: Vec<(usize, usize)> = Vec::new();
        let mut k = 0;
        while k < line.len() {
            let f = is_free[line[k].1];
            let start = k;
            while k < line.len() && is_free[line[k].1] == f {
                k += 1;
            }
            runs.push((start, k));
        }
        let mut gaps = Vec::new();
        // free runs are every other run; a gap has wall runs on both sides
        for r in 1..runs.len().saturating_sub(1) {
            let (a, b) = runs[r];
            if !is_free[line[a].1] {
                continue;
            }
            let length = line[b - 1].0 - line[a].0 + 1.0;
            if length * self.res > self.spec.door_width_max {
                continue;
            }
            let before = self.wall(line, &mut (runs[r - 1].0..runs[r - 1].1).rev());
            let after = self.wall(line, &mut (runs[r + 1].0..runs[r + 1].1));
            if before.max(after) < self.jamb || before.min(after) < 1.0 {
                continue;
            }
            let pixels: Vec<usize> = line[a..b].iter().map(|l| l.1).collect();
            gaps.push(Gap { pixels, length_m: length * self.res });
        }
        gaps
    }
}
