//! Segmentation by a closed-form Hough transform (Paper A §2.1, §3.1): every pair of
//! landmarks' sinusoids ρ = x cos φ + y sin φ meets once, at the normal φ and offset ρ of the
//! line through both. The intersections' orientation histogram gives the dominant
//! orientations, or, under the global constraints, the corridors' orientation (one per hall
//! whose racks run their own way); only
//! intersections within a window of one are kept, and DBSCAN clusters them per orientation.
//! Each landmark joins the cluster it has the most intersections in.

use super::near::Buckets;
use super::{Landmark, LandmarkParams};
use crate::grid::fold_half_turn as fold;
use linfa::traits::Transformer;
use linfa_clustering::Dbscan;
use linfa_nn::{distance::L2Dist, CommonNearestNeighbour};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// An aligned set of landmarks and the normal angle of its line.
pub(super) struct AlignedSet {
    pub members: Vec<usize>,
    pub normal: f64,
}

/// The intersection of the sinusoids of two points: the normal angle φ ∈ [−π/2, π/2) of the
/// line through both, and its offset ρ.
#[cfg(test)]
fn intersection(a: &Landmark, b: &Landmark) -> (f64, f64) {
    let phi = normal_angle(a, b);
    (phi, a.x * phi.cos() + a.y * phi.sin())
}

/// The normal angle φ ∈ [−π/2, π/2) of the line through two points: the first half of their
/// intersection of sinusoids, all the segmentation needs of each pair.
fn normal_angle(a: &Landmark, b: &Landmark) -> f64 {
    fold((b.y - a.y).atan2(b.x - a.x) + PI / 2.0)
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

/// The most neighbours a landmark pairs with (see [`pairs`]).
const MAX_NEIGHBOURS: usize = 128;

/// Pairs of landmarks, `(normal angle, i, j)` with i < j, of every two landmarks at most
/// `reach` apart whose positions can be told apart: landmarks closer than three standard
/// deviations of their difference (one pillar mapped twice) define no line. Only neighbours
/// pair: all n(n−1)/2 pairs of a 5 000-pillar map are 12.5 M, of 200 000 landmarks 240 GB,
/// while the pairs within a few pillar spacings still put each line's pillars in one cluster.
fn pairs(lms: &[Landmark], near: &Buckets, reach: f64) -> Vec<(f32, u32, u32)> {
    (0..lms.len())
        .into_par_iter()
        .map(|i| {
            let a = &lms[i];
            let mut within = near.within(lms, i, reach);
            // a dense crowd within reach (a map whose spacing comes from a sparser part) pairs
            // with its nearest only, so a landmark makes at most `MAX_NEIGHBOURS` pairs
            if within.len() > MAX_NEIGHBOURS {
                let d = |j: usize| (lms[j].x - a.x).hypot(lms[j].y - a.y);
                within.select_nth_unstable_by(MAX_NEIGHBOURS, |&j, &k| d(j).total_cmp(&d(k)).then(j.cmp(&k)));
                within.truncate(MAX_NEIGHBOURS);
                within.sort_unstable();
            }
            within
                .into_iter()
                .filter(|&j| j > i)
                .filter_map(|j| {
                    let b = &lms[j];
                    let (dx, dy) = (b.x - a.x, b.y - a.y);
                    let dist = dx.hypot(dy);
                    let w = if dist > 0.0 { [dx / dist, dy / dist] } else { [1.0, 0.0] };
                    (dist > 3.0 * a.sd(w).hypot(b.sd(w))).then(|| (normal_angle(a, b) as f32, i as u32, j as u32))
                })
                .collect::<Vec<_>>()
        })
        .collect::<Vec<_>>()
        .concat()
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

/// A landmark's vote for the direction of its line: the closest pair of its eight nearest
/// neighbours that it stands midway between (to within a tenth of their distance), as
/// (their distance, the normal angle of the line through them), with no other of the eight
/// between it and either. Along a corridor every pillar has one, d to either side, while
/// across a rack (front and back pillars, then an aisle) and along the grid's diagonals its
/// neighbours are one-sided, and its like pillars of the racks to either side stand beyond
/// its rack's other pillar.
fn midpoint_votes(lms: &[Landmark], near: &Buckets) -> Vec<Option<(f64, f64)>> {
    const K: usize = 8;
    (0..lms.len())
        .into_par_iter()
        .map(|i| {
            let a = &lms[i];
            let near = near.nearest(lms, i, K);
            let k = near.len();
            (0..k)
                .flat_map(|u| (u + 1..k).map(move |v| (u, v)))
                .filter_map(|(u, v)| {
                    let (b, c) = (&lms[near[u].1], &lms[near[v].1]);
                    let span = (b.x - c.x).hypot(b.y - c.y);
                    let off = (b.x + c.x - 2.0 * a.x).hypot(b.y + c.y - 2.0 * a.y);
                    let tolerance = 0.1 * span / 2.0;
                    // b and c must be a's next neighbours on their line: with a pillar
                    // between, a stands midway between two racks' like pillars across an aisle
                    let (ux, uy) = ((c.x - b.x) / span, (c.y - b.y) / span);
                    let between = |q: &Landmark| {
                        let t = (q.x - b.x) * ux + (q.y - b.y) * uy;
                        let across = (-(q.x - b.x) * uy + (q.y - b.y) * ux).abs();
                        t > tolerance && t < span - tolerance && across <= tolerance
                    };
                    (span > 0.0 && off <= tolerance && !near.iter().any(|&(_, q)| between(&lms[q])))
                        .then_some((span, normal_angle(b, c)))
                })
                .min_by(|x, y| x.0.total_cmp(&y.0))
        })
        .collect()
}

/// The pillar spacing measured from the map: the median of half the spans of the midpoint
/// votes, or where fewer than a quarter of the landmarks vote (no corridors), the median
/// distance from a landmark to its second nearest neighbour; and the same distances' 90th
/// percentile, the spacing of the map's wider-spaced lines (a map may mix pitches).
fn spacing(lms: &[Landmark], near: &Buckets, votes: &[Option<(f64, f64)>]) -> (f64, f64) {
    let mut d: Vec<f64> = votes.iter().flatten().map(|v| v.0 / 2.0).collect();
    if d.len() * 4 < lms.len() {
        d = (0..lms.len()).into_par_iter().filter_map(|i| near.nearest(lms, i, 2).get(1).map(|t| t.0)).collect();
    }
    if d.is_empty() {
        return (0.0, 0.0);
    }
    d.sort_by(f64::total_cmp);
    (d[d.len() / 2], d[d.len() * 9 / 10])
}

/// The normal angle of the corridors' lines: the mode of the midpoint votes' 1° histogram,
/// refined to their median. A map of halls with racks at other angles has a mode per hall
/// (Paper A §3.2: regional constraints): every mode with a third of the top one's votes,
/// farther than `window` from a stronger one, counts (the ends of lines in a regular grid
/// vote across it, with fewer votes). None when fewer than a quarter of the landmarks vote.
fn corridor_normals(votes: &[Option<(f64, f64)>], window: f64) -> Vec<f64> {
    const BINS: usize = 180;
    let landmarks = votes.len();
    let votes: Vec<f64> = votes.iter().flatten().map(|v| v.1).collect();
    if votes.is_empty() || votes.len() * 4 < landmarks {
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
    let (pillars, of) = distinct(lms);
    let mut landmarks_of = vec![Vec::new(); pillars.len()];
    for (i, &k) in of.iter().enumerate() {
        landmarks_of[k].push(i);
    }
    let mut sets: Vec<AlignedSet> = segment_pillars(&pillars, p)
        .into_iter()
        .map(|s| {
            let mut members: Vec<usize> = s.members.iter().flat_map(|&k| landmarks_of[k].iter().copied()).collect();
            members.sort_unstable();
            AlignedSet { members, normal: s.normal }
        })
        .collect();
    sets.sort_by(|a, b| a.members.cmp(&b.members));
    sets
}

/// The map with each pillar mapped several times kept once: landmarks in one square of the
/// median standard deviation's side cannot be told apart (see [`pairs`]), and thousands of
/// them in one place would make every neighbour search scan them all. Returns the distinct
/// landmarks (the first of each square, in map order) and, for each landmark, its distinct one.
fn distinct(lms: &[Landmark]) -> (Vec<Landmark>, Vec<usize>) {
    if lms.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let mut sd: Vec<f64> = lms.iter().map(|l| ((l.cov_xx + l.cov_yy) / 2.0).sqrt()).collect();
    let mid = sd.len() / 2;
    let q = sd.select_nth_unstable_by(mid, f64::total_cmp).1.max(f64::MIN_POSITIVE);
    let mut first: std::collections::HashMap<(i64, i64), usize> = Default::default();
    let mut kept = Vec::new();
    let of = lms
        .iter()
        .map(|l| {
            *first.entry(((l.x / q).floor() as i64, (l.y / q).floor() as i64)).or_insert_with(|| {
                kept.push(*l);
                kept.len() - 1
            })
        })
        .collect();
    (kept, of)
}

/// Two sets of one direction that are one line of pillars modelled twice merge: their lines
/// lie less than a pillar spacing apart across, they overlap along, and their pillars do not
/// stand side by side (those of back-to-back racks, or of a rack's front and back, do: each
/// has a partner at its position along the line).
fn merge_twins(lms: &[Landmark], sets: Vec<AlignedSet>, spacing: f64) -> Vec<AlignedSet> {
    let parallel = super::PARALLEL_SIN.asin();
    let centroids: Vec<[f64; 2]> = sets
        .iter()
        .map(|s| {
            let m = s.members.len() as f64;
            let (x, y) = s.members.iter().fold((0.0, 0.0), |(x, y), &i| (x + lms[i].x, y + lms[i].y));
            [x / m, y / m]
        })
        .collect();
    let mut twins = crate::disjoint::Disjoint::new(sets.len());
    for a in 0..sets.len() {
        let (sin, cos) = sets[a].normal.sin_cos();
        // positions along a's line, in a's frame (b's direction is within 5° of it)
        let along = |k: usize| -> Vec<f64> {
            let mut t: Vec<f64> = sets[k].members.iter().map(|&i| -lms[i].x * sin + lms[i].y * cos).collect();
            t.sort_by(f64::total_cmp);
            t
        };
        let mut along_a: Option<Vec<f64>> = None;
        for b in a + 1..sets.len() {
            let across = (centroids[b][0] - centroids[a][0]) * cos + (centroids[b][1] - centroids[a][1]) * sin;
            if fold(sets[a].normal - sets[b].normal).abs() > parallel || across.abs() >= spacing {
                continue;
            }
            let along_a = along_a.get_or_insert_with(|| along(a));
            let along_b = along(b);
            let overlap = along_a[along_a.len() - 1].min(along_b[along_b.len() - 1]) - along_a[0].max(along_b[0]);
            if overlap <= 0.0 {
                continue;
            }
            let beside = along_b
                .iter()
                .filter(|&&t| {
                    let k = along_a.partition_point(|&u| u < t);
                    [k.wrapping_sub(1), k]
                        .iter()
                        .any(|&k| along_a.get(k).is_some_and(|&u| (u - t).abs() < spacing / 4.0))
                })
                .count();
            if beside * 2 < along_b.len().min(along_a.len()) {
                twins.join(a, b);
            }
        }
    }
    let mut groups: BTreeMap<usize, AlignedSet> = BTreeMap::new();
    for (k, s) in sets.into_iter().enumerate() {
        let root = twins.root(k);
        match groups.get_mut(&root) {
            Some(g) => {
                if s.members.len() > g.members.len() {
                    g.normal = s.normal;
                }
                g.members.extend(s.members);
            }
            None => {
                groups.insert(root, s);
            }
        }
    }
    groups
        .into_values()
        .map(|mut g| {
            g.members.sort_unstable();
            g
        })
        .collect()
}

/// [`segment`] on distinct landmarks.
fn segment_pillars(lms: &[Landmark], p: &LandmarkParams) -> Vec<AlignedSet> {
    let near = Buckets::new(lms);
    let votes = midpoint_votes(lms, &near);
    let (spacing, wide) = spacing(lms, &near, &votes);
    if spacing <= 0.0 {
        return Vec::new();
    }
    // reaching as far along the wider-spaced lines as along the others: an end pillar's
    // pairs decide whether it joins its line (`could` below)
    let inter = pairs(lms, &near, p.pair_reach * wide);
    let min_points = (p.min_pillars * p.min_pillars.saturating_sub(1) / 4).max(2);
    let window_rad = p.orientation_window_deg.to_radians();
    let corridors = if p.global_constraints { corridor_normals(&votes, window_rad) } else { Vec::new() };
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
    // goes to one of them), when it meets it in half the pairs it could: those with its
    // line's other pillars, of which the one at a line's end pairs with `pair_reach`
    let could = (p.min_pillars.saturating_sub(1) as f64).min(p.pair_reach.floor());
    let mut members = vec![Vec::new(); clusters.len()];
    for (i, v) in votes.iter().enumerate() {
        if let Some((&c, &n)) = v.iter().max_by_key(|&(c, n)| (*n, std::cmp::Reverse(*c))) {
            if n as f64 * 2.0 >= could {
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
    let sets: Vec<AlignedSet> = members
        .into_iter()
        .zip(clusters)
        .filter(|(m, _)| m.len() >= p.min_pillars)
        .map(|(members, (w, mut a))| {
            a.sort_by(f64::total_cmp);
            let off = shared[w].unwrap_or(a[a.len() / 2]);
            AlignedSet { members, normal: fold(windows[w].dominant + off) }
        })
        .collect();
    merge_twins(lms, sets, spacing)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinusoids_of_two_points_meet_at_their_line() {
        let (phi, rho) = intersection(&Landmark::at(0.0, 1.0), &Landmark::at(5.0, 1.0));
        assert!((phi.abs() - PI / 2.0).abs() < 1e-12 && (rho.abs() - 1.0).abs() < 1e-12);
        let (phi, rho) = intersection(&Landmark::at(2.0, 0.0), &Landmark::at(2.0, 7.0));
        assert!(phi.abs() < 1e-12 && (rho - 2.0).abs() < 1e-12);
    }

    #[test]
    fn one_pillar_mapped_many_times_is_no_line() {
        let lms = vec![Landmark::at(1.0, 2.0); 200];
        assert_eq!(distinct(&lms).0.len(), 1);
        assert!(segment(&lms, &LandmarkParams::default()).is_empty());
    }

    #[test]
    fn a_line_split_in_two_sets_merges_and_back_to_back_rows_do_not() {
        // one line along y of 20 pillars 2.7 m apart, its pillars dealt to two sets in turn;
        // a second line 0.3 m beside it (back to back), its pillars at the same positions
        let mut lms: Vec<Landmark> = (0..20).map(|j| Landmark::at(0.0, 2.7 * f64::from(j))).collect();
        lms.extend((0..20).map(|j| Landmark::at(0.3, 2.7 * f64::from(j))));
        let set = |members: Vec<usize>| AlignedSet { members, normal: 0.0 };
        let sets = vec![set((0..20).step_by(2).collect()), set((1..20).step_by(2).collect()), set((20..40).collect())];
        let merged = merge_twins(&lms, sets, 2.7);
        assert_eq!(merged.len(), 2);
        assert_eq!(merged[0].members, (0..20).collect::<Vec<_>>());
        assert_eq!(merged[1].members, (20..40).collect::<Vec<_>>());
    }

    #[test]
    fn like_pillars_of_racks_across_an_aisle_are_no_corridor() {
        // 12 lines of 30 pillars 1.9 m apart along y, racks of two lines 0.4 m apart with
        // 3 m aisles, one pillar in seven missing: beside a gap a pillar stands midway
        // between its like pillars of the racks to either side, its rack's other pillar
        // between, which must not make the rows across a second corridor orientation
        let lms: Vec<Landmark> = (0..12)
            .flat_map(|i: i32| {
                let x = f64::from(i / 2) * 3.4 + f64::from(i % 2) * 0.4;
                (0..30).filter(move |j| (j + i) % 7 != 3).map(move |j| Landmark::at(x, f64::from(j) * 1.9))
            })
            .collect();
        let near = Buckets::new(&lms);
        let normals = corridor_normals(&midpoint_votes(&lms, &near), 5f64.to_radians());
        assert_eq!(normals.len(), 1, "{normals:?}");
        assert!(normals[0].abs() < 1e-6);
    }

    #[test]
    fn the_corridors_orientation_has_the_most_lines() {
        // 12 lines of 8 pillars along y: the 8 rows across them have more pairs each, but
        // there are fewer of them
        let lms: Vec<Landmark> =
            (0..12).flat_map(|i| (0..8).map(move |j| Landmark::at(f64::from(i) * 3.0, f64::from(j) * 2.5))).collect();
        let p = LandmarkParams::default();
        let sets = segment(&lms, &p);
        assert_eq!(sets.len(), 12);
        assert!(sets.iter().all(|s| s.members.len() == 8 && s.normal.abs() < 1e-6));
    }
}
