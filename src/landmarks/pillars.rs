//! A landmark map read off an occupancy grid. Rendered and simulated maps often draw a rack by
//! its uprights alone — a dash across the rack's depth every bay, or a dot at each upright —
//! with free floor between them: no face of the decomposition is blocked there, and no
//! radiogram line runs along the rack, because a dotted line explains little boundary. Paper
//! A's models see exactly this, rows of pillars at a repeated spacing, so the small obstacles
//! of the map become its pillars.

use super::Landmark;
use crate::grid::{components, OccupancyGrid};

/// A component at least this many times as long as it is wide is an upright frame seen from
/// above, a dash with a pillar at each end; a rounder one is one pillar. A shape, not a size.
const FRAME_ELONGATION: f64 = 3.0;

/// The pillars of `grid`: of its occupied 8-connected components no longer than `size_max_m`,
/// the centre of each compact one and the two ends of each dash.
/// Each pillar's covariance is a pixel's: its position is read to the pixel. Ordered by the
/// components' first pixels in scan order, so the same map gives the same landmarks.
pub fn pillars(grid: &OccupancyGrid, size_max_m: f64) -> Vec<Landmark> {
    let frame = grid.frame();
    let res = frame.resolution;
    let (label, boxes) = components(grid);
    let size_max = size_max_m / res;
    let small: Vec<bool> = boxes.iter().map(|b| ((b[2] - b[0] + 1).max(b[3] - b[1] + 1) as f64) <= size_max).collect();
    // moments of each small component in the grid frame (pixels, y up)
    let mut m = vec![[0.0f64; 6]; boxes.len()];
    for (i, &l) in label.iter().enumerate() {
        if l == 0 || !small[l as usize - 1] {
            continue;
        }
        let [x, y] = frame.cell_center(i / frame.width, i % frame.width);
        let s = &mut m[l as usize - 1];
        for (acc, v) in s.iter_mut().zip([1.0, x, y, x * x, y * y, x * y]) {
            *acc += v;
        }
    }
    // a position read to the pixel: uniform over its width
    let var = res * res / 12.0;
    let at = |p: [f64; 2]| {
        let [x, y] = frame.to_world(p);
        Landmark { x, y, cov_xx: var, cov_xy: 0.0, cov_yy: var }
    };
    let mut out = Vec::new();
    for s in m.iter().filter(|s| s[0] > 0.0) {
        let n = s[0];
        let (cx, cy) = (s[1] / n, s[2] / n);
        let (sxx, syy, sxy) = (s[3] / n - cx * cx, s[4] / n - cy * cy, s[5] / n - cx * cy);
        // principal axes of the component's pixels (each a unit square: 1/12 on each axis)
        let half = ((sxx - syy) / 2.0).hypot(sxy);
        let (major, minor) = ((sxx + syy) / 2.0 + half + 1.0 / 12.0, (sxx + syy) / 2.0 - half + 1.0 / 12.0);
        // a uniform bar of length L has variance L²/12 along it
        let (length, width) = ((12.0 * major).sqrt(), (12.0 * minor.max(0.0)).sqrt());
        // a diagonal dash is longer than its bounding box
        if length > size_max {
            continue;
        }
        if length < FRAME_ELONGATION * width {
            out.push(at([cx, cy]));
            continue;
        }
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let reach = (length - width) / 2.0;
        let (dy, dx) = angle.sin_cos();
        out.push(at([cx - reach * dx, cy - reach * dy]));
        out.push(at([cx + reach * dx, cy + reach * dy]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{MapFrame, FREE, OCCUPIED};

    #[test]
    fn dots_are_pillars_dashes_are_two_and_walls_are_none() {
        // 40 × 20 px at 0.1 m: a 2 × 2 dot, a 1 × 11 dash across the rack, a 40 px wall
        let (w, h) = (40, 20);
        let mut cells = vec![FREE; w * h];
        for (r, c) in [(3, 3), (3, 4), (4, 3), (4, 4)] {
            cells[r * w + c] = OCCUPIED;
        }
        for r in 5..16 {
            cells[r * w + 20] = OCCUPIED;
        }
        cells[19 * w..].fill(OCCUPIED);
        let frame = MapFrame { resolution: 0.1, origin: [0.0; 3], width: w, height: h };
        let p = pillars(&OccupancyGrid::new(frame, cells), 2.0);
        let near = |l: &Landmark, x: f64, y: f64| (l.x - x).abs() < 1e-9 && (l.y - y).abs() < 1e-9;
        assert_eq!(p.len(), 3, "{p:?}");
        // the dot's centre: columns 3-4, rows 3-4 (y up: rows 3-4 of 20 are y 1.5-1.7)
        assert!(near(&p[0], 0.4, 1.6), "{:?}", p[0]);
        // the dash's ends, half a pixel in from its tips: rows 5-15 are y 0.4-1.5
        assert!(near(&p[1], 2.05, 0.45) || near(&p[2], 2.05, 0.45), "{p:?}");
        assert!(near(&p[1], 2.05, 1.45) || near(&p[2], 2.05, 1.45), "{p:?}");
    }
}
