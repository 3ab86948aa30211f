//! Segmentation by a closed-form Hough transform (Paper A §2.1, §3.1): every pair of
//! landmarks' sinusoids ρ = x cos φ + y sin φ meets once, at the normal φ and offset ρ of the
//! line through both. The intersections' orientation histogram gives the dominant
//! orientations, or, under the global constraints, the corridors' orientation (one per hall
//! whose racks run their own way); only
//! intersections within a window of one are kept, and DBSCAN clusters them per orientation.
//! Each landmark joins the cluster it has the most intersections in.

use super::{Landmark, LandmarkParams};
use crate::grid::fold_half_turn as fold;
use linfa::traits::Transformer;
use linfa_clustering::Dbscan;
use linfa_nn::{distance::L2Dist, CommonNearestNeighbour};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// An aligned set of landmarks and the normal angle of its line.
pub(super) struct AlignedSet {
    pub members: Vec<usize>,
    pub normal: f64,
}

/// The intersection of the sinusoids of two points: the normal angle φ ∈ [−π/2, π/2) of the
/// line through both, and its offset ρ.
pub(super) fn intersection(a: &Landmark, b: &Landmark) -> (f64, f64) {
    let phi = fold((b.y - a.y).atan2(b.x - a.x) + PI / 2.0);
    (phi, a.x * phi.cos() + a.y * phi.sin())
}

/// Dominant orientations (normal angles) of the intersections: peaks of a 1° histogram
/// (circular, smoothed over 3°) standing out from its median, the higher of two closer than
/// `window` kept.
fn dominant_orientations(phis: impl Iterator<Item = f64>, window: f64) -> Vec<f64> {
    const BINS: usize = 180;
    let mut h = vec![0.0; BINS];
    for p in phis {
        h[(((p + PI / 2.0) / PI * BINS as f64) as usize).min(BINS - 1)] += 1.0;
    }
    let s: Vec<f64> = (0..BINS).map(|i| (h[(i + BINS - 1) % BINS] + h[i] + h[(i + 1) % BINS]) / 3.0).collect();
    let mut sorted = s.clone();
    sorted.sort_by(f64::total_cmp);
    let (median, max) = (sorted[BINS / 2], sorted[BINS - 1]);
    let mut peaks: Vec<usize> = (0..BINS)
        .filter(|&i| {
            let v = s[i];
            v > s[(i + BINS - 1) % BINS] && v >= s[(i + 1) % BINS] && v >= 0.1 * max && v > 4.0 * median.max(0.5)
        })
        .collect();
    peaks.sort_by(|&a, &b| s[b].total_cmp(&s[a]).then(a.cmp(&b)));
    let angle = |i: usize| -PI / 2.0 + (i as f64 + 0.5) * PI / BINS as f64;
    let mut kept: Vec<f64> = Vec::new();
    for i in peaks {
        let a = angle(i);
        if kept.iter().all(|&k| fold(a - k).abs() > window) {
            kept.push(a);
        }
    }
    kept.sort_by(f64::total_cmp);
    kept
}

/// The intersections near one dominant orientation: each pair by its angle off the dominant
/// one (scaled to metres) and by where its midpoint lies across the dominant direction.
/// Unlike ρ, that offset does not swing with the pair's angle error times its distance from
/// the origin, so a long line of pillars stays compact.
struct Window {
    dominant: f64,
    pairs: Vec<([f64; 2], u32, u32)>,
}

/// Pairs of landmarks, `(normal angle, i, j)`, for every i < j whose two positions can be
/// told apart: landmarks closer than three standard deviations of their difference (one
/// pillar mapped twice) define no line, and hundreds of them made thousands of identical
/// points that overflowed DBSCAN's ball tree.
fn pairs(lms: &[Landmark]) -> Vec<(f32, u32, u32)> {
    let mut out = Vec::with_capacity(lms.len() * lms.len().saturating_sub(1) / 2);
    for i in 0..lms.len() {
        for j in i + 1..lms.len() {
            let (a, b) = (&lms[i], &lms[j]);
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let dist = dx.hypot(dy);
            let w = if dist > 0.0 { [dx / dist, dy / dist] } else { [1.0, 0.0] };
            if dist > 3.0 * a.sd(w).hypot(b.sd(w)) {
                out.push((intersection(a, b).0 as f32, i as u32, j as u32));
            }
        }
    }
    out
}

/// The window of intersections around `coarse`. With `parallel` (the global constraints: every
/// line runs at the dominant angle) a pair whose two landmarks lie apart across that angle by
/// more than three standard deviations is not of one line: such pairs of two neighbouring
/// lines would otherwise chain into a cluster between them.
fn window(lms: &[Landmark], inter: &[(f32, u32, u32)], coarse: f64, parallel: bool, p: &LandmarkParams) -> Window {
    let half = p.orientation_window_deg.to_radians();
    let within = |centre: f64| {
        inter.iter().filter_map(move |&(phi, i, j)| {
            let d = fold(f64::from(phi) - centre);
            (d.abs() <= half).then_some((d, i, j))
        })
    };
    // the histogram's bin centre, refined to the median angle of the window
    let mut ds: Vec<f64> = within(coarse).map(|t| t.0).collect();
    let dominant = if ds.is_empty() {
        coarse
    } else {
        let mid = ds.len() / 2;
        fold(coarse + *ds.select_nth_unstable_by(mid, f64::total_cmp).1)
    };
    let (sin, cos) = dominant.sin_cos();
    let pairs = within(dominant)
        .filter_map(|(d, i, j)| {
            let (a, b) = (&lms[i as usize], &lms[j as usize]);
            let (ca, cb) = (a.x * cos + a.y * sin, b.x * cos + b.y * sin);
            let apart = (ca - cb).abs() > 3.0 * a.sd([cos, sin]).hypot(b.sd([cos, sin])) + 0.02;
            (!(parallel && apart)).then_some(([d * p.angle_scale_m, (ca + cb) / 2.0], i, j))
        })
        .collect();
    Window { dominant, pairs }
}

/// The normal angle of the corridors' lines: along a corridor every pillar stands midway
/// between its two neighbours, d to either side, while across a rack (front and back pillars,
/// then an aisle) and along the grid's diagonals its neighbours are one-sided. Each landmark
/// votes with the closest pair of its eight nearest neighbours that it is the midpoint of (to
/// within a tenth of their distance); the mode of the votes' 1° histogram, refined to their
/// median, is the direction. A map of halls with racks at other angles has a mode per hall
/// (Paper A §3.2: regional constraints): every mode with a third of the top one's votes,
/// farther than `window` from a stronger one, counts (the ends of lines in a regular grid
/// vote across it, with fewer votes). None when fewer than a quarter of the landmarks vote.
fn corridor_normals(lms: &[Landmark], window: f64) -> Vec<f64> {
    const BINS: usize = 180;
    const K: usize = 8;
    let mut votes: Vec<f64> = Vec::new();
    for (i, a) in lms.iter().enumerate() {
        let mut near: Vec<(f64, usize)> =
            lms.iter().enumerate().filter(|&(j, _)| j != i).map(|(j, b)| ((b.x - a.x).hypot(b.y - a.y), j)).collect();
        let k = near.len().min(K);
        if k < 2 {
            return Vec::new();
        }
        near.select_nth_unstable_by(k - 1, |x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        near.truncate(k);
        near.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let symmetric = (0..k).flat_map(|u| (u + 1..k).map(move |v| (u, v))).filter_map(|(u, v)| {
            let (b, c) = (&lms[near[u].1], &lms[near[v].1]);
            let span = (b.x - c.x).hypot(b.y - c.y);
            let off = (b.x + c.x - 2.0 * a.x).hypot(b.y + c.y - 2.0 * a.y);
            (off <= 0.1 * span / 2.0).then_some((span, fold((c.y - b.y).atan2(c.x - b.x) + PI / 2.0)))
        });
        if let Some((_, normal)) = symmetric.min_by(|x, y| x.0.total_cmp(&y.0)) {
            votes.push(normal);
        }
    }
    if votes.len() * 4 < lms.len() {
        return Vec::new();
    }
    let mut h = [0usize; BINS];
    for &v in &votes {
        h[(((v + PI / 2.0) / PI * BINS as f64) as usize).min(BINS - 1)] += 1;
    }
    // circular: a direction near ±90° straddles the first and the last bin
    let at = |i: usize| h[(i + BINS - 1) % BINS] + h[i] + h[(i + 1) % BINS];
    let top = (0..BINS).map(at).max().unwrap_or(0);
    let mut peaks: Vec<usize> = (0..BINS)
        .filter(|&i| at(i) * 3 >= top && at(i) > at((i + BINS - 1) % BINS) && at(i) >= at((i + 1) % BINS))
        .collect();
    peaks.sort_by_key(|&i| (std::cmp::Reverse(at(i)), i));
    let mut normals: Vec<f64> = Vec::new();
    for i in peaks {
        let centre = -PI / 2.0 + (i as f64 + 0.5) * PI / BINS as f64;
        let mut near: Vec<f64> = votes.iter().map(|&v| fold(v - centre)).filter(|d| d.abs() <= PI / 90.0).collect();
        near.sort_by(f64::total_cmp);
        let normal = fold(centre + near[near.len() / 2]);
        if normals.iter().all(|&n| fold(n - normal).abs() > window) {
            normals.push(normal);
        }
    }
    normals
}

/// Segments the map into aligned sets (§2.1). With the global constraints only the corridors'
/// orientations are clustered (§3.1: this is what keeps the two million intersections of a
/// large map tractable), and every set takes its window's angle.
pub(super) fn segment(lms: &[Landmark], p: &LandmarkParams) -> Vec<AlignedSet> {
    let inter = pairs(lms);
    let min_points = (p.min_pillars * p.min_pillars.saturating_sub(1) / 4).max(2);
    let window_rad = p.orientation_window_deg.to_radians();
    let corridors = if p.global_constraints { corridor_normals(lms, window_rad) } else { Vec::new() };
    let parallel = !corridors.is_empty();
    let orientations =
        if parallel { corridors } else { dominant_orientations(inter.iter().map(|t| f64::from(t.0)), window_rad) };
    let windows: Vec<Window> = orientations
        .into_iter()
        .map(|coarse| window(lms, &inter, coarse, parallel, p))
        .filter(|w| w.pairs.len() >= min_points)
        .collect();
    drop(inter);
    // votes[landmark][cluster] over the clusters of every window, and each cluster's angles
    let mut votes: Vec<BTreeMap<usize, usize>> = vec![BTreeMap::new(); lms.len()];
    let mut clusters: Vec<(usize, Vec<f64>)> = Vec::new();
    for (w, win) in windows.iter().enumerate() {
        let obs = ndarray::Array2::from_shape_fn((win.pairs.len(), 2), |(k, c)| win.pairs[k].0[c]);
        // a ball tree answers the many range queries inside dense clusters faster than the
        // default k-d tree (0.57 s against 1.28 s on the benchmark's window)
        let dbscan = Dbscan::params_with(min_points, L2Dist, CommonNearestNeighbour::BallTree);
        let Ok(labels) = dbscan.tolerance(p.cluster_radius_m).transform(&obs) else { continue };
        let first = clusters.len();
        let count = labels.iter().flatten().max().map_or(0, |m| m + 1);
        clusters.extend((0..count).map(|_| (w, Vec::new())));
        for (k, l) in labels.iter().enumerate() {
            if let Some(c) = *l {
                let (q, i, j) = win.pairs[k];
                *votes[i as usize].entry(first + c).or_default() += 1;
                *votes[j as usize].entry(first + c).or_default() += 1;
                clusters[first + c].1.push(q[0] / p.angle_scale_m);
            }
        }
    }
    // each landmark joins the cluster it meets most often (a pillar where two lines cross
    // goes to one of them)
    let mut members = vec![Vec::new(); clusters.len()];
    for (i, v) in votes.iter().enumerate() {
        if let Some((&c, &n)) = v.iter().max_by_key(|&(c, n)| (*n, std::cmp::Reverse(*c))) {
            if n * 2 >= p.min_pillars.saturating_sub(1) {
                members[c].push(i);
            }
        }
    }
    // with the global constraints every set of a window shares its angle: the dominant one
    // refined by the median of the window's clustered pairs
    let shared: Vec<Option<f64>> = (0..windows.len())
        .map(|w| {
            let mut all: Vec<f64> = clusters.iter().filter(|c| c.0 == w).flat_map(|c| c.1.iter().copied()).collect();
            all.sort_by(f64::total_cmp);
            all.get(all.len() / 2).copied().filter(|_| p.global_constraints)
        })
        .collect();
    let mut sets: Vec<AlignedSet> = members
        .into_iter()
        .zip(clusters)
        .filter(|(m, _)| m.len() >= p.min_pillars)
        .map(|(members, (w, mut a))| {
            a.sort_by(f64::total_cmp);
            let off = shared[w].unwrap_or(a[a.len() / 2]);
            AlignedSet { members, normal: fold(windows[w].dominant + off) }
        })
        .collect();
    sets.sort_by(|a, b| a.members.cmp(&b.members));
    sets
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lm(x: f64, y: f64) -> Landmark {
        Landmark { x, y, cov_xx: 0.0025, cov_xy: 0.0, cov_yy: 0.0025 }
    }

    #[test]
    fn sinusoids_of_two_points_meet_at_their_line() {
        let (phi, rho) = intersection(&lm(0.0, 1.0), &lm(5.0, 1.0));
        assert!((phi.abs() - PI / 2.0).abs() < 1e-12 && (rho.abs() - 1.0).abs() < 1e-12);
        let (phi, rho) = intersection(&lm(2.0, 0.0), &lm(2.0, 7.0));
        assert!(phi.abs() < 1e-12 && (rho - 2.0).abs() < 1e-12);
    }

    #[test]
    fn one_pillar_mapped_many_times_is_no_line() {
        let lms = vec![lm(1.0, 2.0); 200];
        assert!(pairs(&lms).is_empty());
        assert!(segment(&lms, &LandmarkParams::default()).is_empty());
    }

    #[test]
    fn the_corridors_orientation_has_the_most_lines() {
        // 12 lines of 8 pillars along y: the 8 rows across them have more pairs each, but
        // there are fewer of them
        let lms: Vec<Landmark> =
            (0..12).flat_map(|i| (0..8).map(move |j| lm(f64::from(i) * 3.0, f64::from(j) * 2.5))).collect();
        let p = LandmarkParams::default();
        let sets = segment(&lms, &p);
        assert_eq!(sets.len(), 12);
        assert!(sets.iter().all(|s| s.members.len() == 8 && s.normal.abs() < 1e-6));
    }
}
