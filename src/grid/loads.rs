//! Loads seen as dots. At pallet-foot height a stored pallet shows as a few small obstacles
//! (its feet or its stringers) with seen floor between them: no radiogram line runs along a
//! row of them and no face statistic calls their floor blocked. A morphological closing of
//! the small obstacles by a disc gives back the block that a scan at goods height shows.
//!
//! The disc is measured on the map: it bridges the gap that most dots have to their
//! neighbours (the spacing of a pallet's feet, the wider one of a lattice), and the rule file
//! bounds it. Walls and other long obstacles are not dilated, so the closing never thickens
//! a wall or joins a rack to it; aisles, many times wider than the feet's spacing, stay open.

use super::{is_free, is_occupied, OccupancyGrid, OCCUPIED};
use serde::{Deserialize, Serialize};

/// How dots are measured and closed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoadParams {
    /// Longest side (metres) of the bounding box of an obstacle that can belong to a load (a
    /// foot, a stringer, an upright); longer ones are walls or blocks already.
    pub max_dot_m: f64,
    /// The gap to bridge is this quantile of the dots' gaps to their neighbours...
    pub gap_quantile: f64,
    /// ...the widest of each dot's gaps to this many nearest neighbours (those within the
    /// rule file's bound). A pallet's feet stand in a lattice whose spacings across and along
    /// the pallet differ: the disc must bridge the wider, which the nearest neighbour does
    /// not see; the outer stringer of a pallet has only one neighbour that near.
    pub neighbour_rank: usize,
    /// Radius of the closing disc per metre of that gap. The hole amid four feet of a square
    /// lattice is 0.71 of their gap across, so the disc must be larger to fill it.
    pub radius_per_gap: f64,
    /// At most this many dots (taken evenly in scan order) measure the gap.
    pub sample: usize,
}

impl Default for LoadParams {
    fn default() -> Self {
        Self { max_dot_m: 2.0, gap_quantile: 0.5, neighbour_rank: 3, radius_per_gap: 0.8, sample: 4000 }
    }
}

/// What the closing measured and did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoadClosing {
    /// Obstacles small enough to be dots.
    pub dots: usize,
    /// The measured gap (metres, between the centres of the nearest pixels of a dot and its
    /// neighbours, walls among them); a little over the rule file's bound when most dots
    /// have no neighbour within it.
    pub gap_m: f64,
    /// Radius of the disc (metres); 0 when nothing was closed.
    pub radius_m: f64,
    /// Seen free pixels that became occupied.
    pub filled: usize,
}

/// The grid with its dots closed into loads, unless the dots' measured gap is wider than
/// `max_gap_m` (then they are not the feet of loads: the grid is returned unchanged, and the
/// closing says why). `max_gap_m` comes from the rule file (`param load_gap_max`); a bound
/// that is not a positive number of metres closes nothing.
pub fn close_loads(grid: &OccupancyGrid, max_gap_m: f64, p: &LoadParams) -> (Option<OccupancyGrid>, LoadClosing) {
    let (w, h) = (grid.width(), grid.height());
    let res = grid.frame().resolution;
    let (label, boxes) = components(grid);
    let max_dot = (p.max_dot_m / res).ceil() as usize;
    let is_dot: Vec<bool> = boxes.iter().map(|b| (b[2] - b[0] + 1).max(b[3] - b[1] + 1) <= max_dot).collect();
    let dots: Vec<usize> = (0..boxes.len()).filter(|&k| is_dot[k]).collect();
    let mut report = LoadClosing { dots: dots.len(), gap_m: 0.0, radius_m: 0.0, filled: 0 };
    if dots.is_empty() || !(max_gap_m > 0.0 && max_gap_m.is_finite()) {
        return (None, report);
    }
    // a dot with no neighbour within reach counts as a gap wider than any allowed
    let reach = ((max_gap_m / res).ceil() as usize + 1).min(w.max(h));
    let step = dots.len().div_ceil(p.sample.max(1)).max(1);
    let mut gaps: Vec<f64> = dots
        .iter()
        .step_by(step)
        .map(|&k| widest_near_gap(&label, w, h, k as u32 + 1, boxes[k], reach, p.neighbour_rank))
        .collect();
    gaps.sort_by(f64::total_cmp);
    let at = ((gaps.len() - 1) as f64 * p.gap_quantile.clamp(0.0, 1.0)).round() as usize;
    let gap = gaps[at] * res;
    report.gap_m = gap;
    let radius = p.radius_per_gap * gap;
    // 12 px × 0.05 m is a hair over 0.6 in floating point: on the bound is within it
    if gap > max_gap_m + 1e-9 || radius < res || !radius.is_finite() {
        return (None, report);
    }
    report.radius_m = radius;
    let r_px = radius / res;
    // the closing reaches r past the dots: work in their bounding box with a margin of more,
    // past the map's border too, where nothing is dilated (so a dot at the border does not
    // close the floor between itself and the border)
    let margin = r_px.ceil() as i64 + 2;
    let [c0, r0, c1, r1] = dots.iter().fold([i64::MAX, i64::MAX, 0, 0], |a, &k| {
        let b = boxes[k].map(|v| v as i64);
        [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]
    });
    let (c0, r0, c1, r1) = (c0 - margin, r0 - margin, c1 + margin, r1 + margin);
    let (bw, bh) = ((c1 - c0 + 1) as usize, (r1 - r0 + 1) as usize);
    // the image pixel under box pixel i, if it lies on the map
    let pixel = |i: usize| {
        let (r, c) = (r0 + (i / bw) as i64, c0 + (i % bw) as i64);
        (r >= 0 && c >= 0 && (r as usize) < h && (c as usize) < w).then(|| r as usize * w + c as usize)
    };
    let dot_px: Vec<bool> =
        (0..bw * bh).map(|i| pixel(i).is_some_and(|at| label[at] > 0 && is_dot[label[at] as usize - 1])).collect();
    drop(label);
    let r2 = r_px * r_px;
    let outside: Vec<bool> = squared_distances(&dot_px, bw, bh).into_iter().map(|d| d > r2).collect();
    drop(dot_px);
    let mut cells = grid.cells().to_vec();
    for (i, d) in squared_distances(&outside, bw, bh).into_iter().enumerate() {
        let Some(at) = pixel(i) else { continue };
        // only floor the scanner saw between the dots: behind a load seen at goods height the
        // map is unknown, and closing it would fill whole racks across their uprights
        if d > r2 && is_free(cells[at]) {
            cells[at] = OCCUPIED;
            report.filled += 1;
        }
    }
    (Some(OccupancyGrid::new(*grid.frame(), cells)), report)
}

/// Occupied pixels' 8-connected components: a label per pixel (0 free or unknown, k + 1 for
/// component k) and each component's box [col0, row0, col1, row1], inclusive.
pub(crate) fn components(grid: &OccupancyGrid) -> (Vec<u32>, Vec<[usize; 4]>) {
    let (w, h) = (grid.width(), grid.height());
    let cells = grid.cells();
    let mut label = vec![0u32; w * h];
    let mut boxes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if label[start] != 0 || !is_occupied(cells[start]) {
            continue;
        }
        let id = boxes.len() as u32 + 1;
        let mut b = [start % w, start / w, start % w, start / w];
        label[start] = id;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (c, r) = (i % w, i / w);
            b = [b[0].min(c), b[1].min(r), b[2].max(c), b[3].max(r)];
            for rr in r.saturating_sub(1)..=(r + 1).min(h - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(w - 1) {
                    let j = rr * w + cc;
                    if label[j] == 0 && is_occupied(cells[j]) {
                        label[j] = id;
                        stack.push(j);
                    }
                }
            }
        }
        boxes.push(b);
    }
    (label, boxes)
}

/// The gap (pixels, between nearest pixel centres) that component `id` closes with its
/// neighbours: the widest of its gaps to the `rank` nearest other components that are
/// within `reach` pixels, or `reach` when none is.
fn widest_near_gap(label: &[u32], w: usize, h: usize, id: u32, b: [usize; 4], reach: usize, rank: usize) -> f64 {
    let (c0, r0) = (b[0].saturating_sub(reach), b[1].saturating_sub(reach));
    let (c1, r1) = ((b[2] + reach).min(w - 1), (b[3] + reach).min(h - 1));
    let bw = c1 - c0 + 1;
    let window: Vec<u32> = (r0..=r1).flat_map(|r| label[r * w + c0..=r * w + c1].iter().copied()).collect();
    // distances from the component to every pixel of the window, in one pass
    let from: Vec<bool> = window.iter().map(|&l| l == id).collect();
    let d2 = squared_distances(&from, bw, window.len() / bw);
    // each other component's nearest squared distance, in the order first met
    let mut others: Vec<(u32, f64)> = Vec::new();
    for (&l, &d) in window.iter().zip(&d2) {
        if l == 0 || l == id {
            continue;
        }
        match others.iter_mut().find(|o| o.0 == l) {
            Some(o) => o.1 = o.1.min(d),
            None => others.push((l, d)),
        }
    }
    let limit = (reach * reach) as f64;
    let mut near: Vec<f64> = others.into_iter().map(|o| o.1).filter(|&d| d < limit).collect();
    near.sort_by(f64::total_cmp);
    near.truncate(rank.max(1));
    near.last().map_or(reach as f64, |d| d.sqrt())
}

/// Squared Euclidean distance (pixels²) from each pixel to the nearest `true` one (infinite
/// when there is none), by the two separable passes of Felzenszwalb and Huttenlocher.
fn squared_distances(sites: &[bool], w: usize, h: usize) -> Vec<f64> {
    let mut d: Vec<f64> = sites.iter().map(|&s| if s { 0.0 } else { f64::INFINITY }).collect();
    let n = w.max(h);
    let (mut f, mut out, mut v, mut z) = (vec![0.0; n], vec![0.0; n], vec![0usize; n], vec![0.0; n + 1]);
    for c in 0..w {
        for r in 0..h {
            f[r] = d[r * w + c];
        }
        lower_envelope(&f[..h], &mut out[..h], &mut v, &mut z);
        for r in 0..h {
            d[r * w + c] = out[r];
        }
    }
    for r in 0..h {
        f[..w].copy_from_slice(&d[r * w..(r + 1) * w]);
        lower_envelope(&f[..w], &mut out[..w], &mut v, &mut z);
        d[r * w..(r + 1) * w].copy_from_slice(&out[..w]);
    }
    d
}

/// One dimension of the squared distance transform: `out[q] = min_p (q − p)² + f[p]`, the
/// lower envelope of the parabolas rooted at the finite samples of `f`.
fn lower_envelope(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let Some(first) = (0..n).find(|&q| f[q].is_finite()) else {
        out.fill(f64::INFINITY);
        return;
    };
    let mut k = 0;
    v[0] = first;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in first + 1..n {
        if !f[q].is_finite() {
            continue;
        }
        let meet = |p: usize| ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
        let mut s = meet(v[k]);
        while s <= z[k] {
            k -= 1;
            s = meet(v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let dq = q as f64 - v[k] as f64;
        *o = dq * dq + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{MapFrame, FREE};

    fn grid(w: usize, h: usize, occupied: &[(usize, usize)]) -> OccupancyGrid {
        let mut cells = vec![FREE; w * h];
        for &(r, c) in occupied {
            cells[r * w + c] = OCCUPIED;
        }
        OccupancyGrid::new(MapFrame { resolution: 0.05, origin: [0.0; 3], width: w, height: h }, cells)
    }

    #[test]
    fn squared_distances_match_brute_force() {
        let (w, h) = (13, 7);
        let sites: Vec<bool> = (0..w * h).map(|i| i % 17 == 3 || i == 50).collect();
        let d = squared_distances(&sites, w, h);
        for (i, &got) in d.iter().enumerate() {
            let brute = (0..w * h)
                .filter(|&j| sites[j])
                .map(|j| ((i % w).abs_diff(j % w).pow(2) + (i / w).abs_diff(j / w).pow(2)) as f64)
                .fold(f64::INFINITY, f64::min);
            assert_eq!(got, brute, "pixel {i}");
        }
    }

    #[test]
    fn a_lattice_of_feet_closes_and_an_aisle_stays_open() {
        // two pallets of 3 x 3 one-pixel feet 8 px apart, 60 px (3 m) apart, and a wall
        let mut occ = Vec::new();
        for pallet in [10, 70] {
            for i in 0..3 {
                for j in 0..3 {
                    occ.push((10 + 8 * i, pallet + 8 * j));
                }
            }
        }
        // the wall 4 px below the pallets' last row of feet
        occ.extend((0..100).map(|c| (30, c)));
        let g = grid(100, 45, &occ);
        let (closed, report) = close_loads(&g, 0.6, &LoadParams::default());
        let closed = closed.expect("the feet are closed");
        assert_eq!(report.dots, 18);
        assert!((report.gap_m - 0.4).abs() < 1e-9, "{report:?}");
        // inside a pallet, between its feet: blocked; the aisle between the pallets and the
        // floor between a pallet and the wall: open
        assert!(is_occupied(closed.get(14, 14)) && is_occupied(closed.get(22, 74)) && is_occupied(closed.get(14, 82)));
        assert!(!is_occupied(closed.get(18, 50)) && !is_occupied(closed.get(28, 18)));
        // the wall beside a pallet is not thickened
        assert!(!is_occupied(closed.get(29, 18)) && !is_occupied(closed.get(31, 18)));
    }

    #[test]
    fn a_pallet_at_the_border_does_not_close_the_floor_beside_it() {
        // a 3 x 3 lattice of feet 8 px apart whose first column stands one pixel in
        let occ: Vec<(usize, usize)> = (0..3).flat_map(|i| (0..3).map(move |j| (10 + 8 * i, 1 + 8 * j))).collect();
        let (closed, _) = close_loads(&grid(40, 40, &occ), 0.6, &LoadParams::default());
        let closed = closed.expect("the feet are closed");
        assert!(is_occupied(closed.get(14, 5)));
        assert!((0..40).all(|r| !is_occupied(closed.get(r, 0))));
    }

    #[test]
    fn nothing_to_close() {
        let free = grid(20, 10, &[]);
        assert_eq!(close_loads(&free, 0.6, &LoadParams::default()).0, None);
        let feet: Vec<(usize, usize)> = (0..3).flat_map(|i| (0..3).map(move |j| (2 + 8 * i, 2 + 8 * j))).collect();
        for bound in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert_eq!(close_loads(&grid(30, 30, &feet), bound, &LoadParams::default()).0, None, "{bound}");
        }
    }

    #[test]
    fn dots_too_far_apart_are_not_loads() {
        let occ: Vec<(usize, usize)> = (0..5).flat_map(|i| (0..5).map(move |j| (5 + 20 * i, 5 + 20 * j))).collect();
        let g = grid(100, 100, &occ);
        let (closed, report) = close_loads(&g, 0.6, &LoadParams::default());
        assert!(closed.is_none());
        assert_eq!(report.radius_m, 0.0);
        assert!(report.gap_m > 0.6, "{report:?}");
    }
}
