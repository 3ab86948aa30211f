//! Dominant orientations (Paper B II-A, Paper C II-B): a magnitude-weighted histogram of
//! oriented gradients, smoothed by a Gaussian mixture, with peaks found by CWT; each peak is
//! then refined to the angle at which the radiogram of its edge points is sharpest.

use super::cwt::{find_peaks_cwt, CwtPeakParams};
use super::gmm;
use super::gradient::{EdgeField, EdgePoint};
use crate::grid::fold_half_turn;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Parameters of orientation detection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OrientationParams {
    /// Number of dominant orientations; `None` finds it from the histogram.
    pub count: Option<usize>,
    /// Histogram bins over 180°.
    pub bins: usize,
    /// Components of the Gaussian mixture that smooths the histogram.
    pub gmm_components: usize,
    /// EM iterations at most.
    pub gmm_iterations: usize,
    /// Smallest component standard deviation, in degrees.
    pub gmm_min_sigma_deg: f64,
    /// Largest CWT width for the smoothed histogram, in degrees.
    pub cwt_max_width_deg: f64,
    /// A peak is kept when its smoothed height is at least this fraction of the highest.
    pub min_relative_peak: f64,
    /// A peak square (within `min_separation_deg`) to a kept one is kept when its height is
    /// at least this fraction of the highest: buildings and racks are mostly rectangular, and
    /// where one orientation's boundary is long and dense (rows of pallet feet or stringers
    /// seen at floor height) the walls and cell ends across it are a small share of the
    /// histogram, yet where the cells part.
    pub square_min_relative_peak: f64,
    /// A peak weaker than this fraction of the highest, within `skirt_max_gap_deg` of a
    /// stronger orientation and with none square to it, is dropped as that one's skirt.
    pub skirt_max_relative: f64,
    /// Degrees: as far as the radiograms' alignment tolerance (`[lines]`), within which the
    /// lines of the two orientations would be voted for by the same edges.
    pub skirt_max_gap_deg: f64,
    /// Peaks closer than this (degrees) are one orientation.
    pub min_separation_deg: f64,
    /// Half-width (degrees) of the search that refines each peak by radiogram sharpness; 0
    /// turns refinement off.
    pub refine_window_deg: f64,
    /// Edge points whose gradient is within this angle (degrees) of a line's normal vote for it.
    pub alignment_tolerance_deg: f64,
}

impl Default for OrientationParams {
    fn default() -> Self {
        Self {
            count: None,
            bins: 360,
            gmm_components: 12,
            gmm_iterations: 200,
            gmm_min_sigma_deg: 2.0,
            cwt_max_width_deg: 4.0,
            min_relative_peak: 0.12,
            square_min_relative_peak: 0.03,
            skirt_max_relative: 0.25,
            skirt_max_gap_deg: 20.0,
            min_separation_deg: 6.0,
            refine_window_deg: 3.0,
            alignment_tolerance_deg: 15.0,
        }
    }
}

/// The dominant orientations of a map and the signals they were found in.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Orientations {
    /// Direction angles in radians, grid frame, in [−π/2, π/2), ascending.
    pub angles: Vec<f64>,
    /// Smoothed histogram height at each orientation (relative to the highest, in (0, 1]).
    pub strengths: Vec<f64>,
    /// The weighted histogram of oriented gradients (bin b covers −90° + b·180°/bins).
    pub histogram: Vec<f64>,
    /// The histogram as modelled by the Gaussian mixture.
    pub smoothed: Vec<f64>,
}

/// Direction of the line through an edge point: perpendicular to its gradient.
pub(crate) fn line_angle(e: &EdgePoint) -> f64 {
    fold_half_turn(f64::from(e.gy).atan2(f64::from(e.gx)) + PI / 2.0)
}

/// Finds the dominant orientations of an edge field.
///
/// Complexity O(P) for the histogram of P edge points, O(iterations · components · bins) for
/// the mixture, and O(P · steps) for the refinement.
pub fn dominant_orientations(field: &EdgeField, p: &OrientationParams) -> Orientations {
    let bins = p.bins.max(8);
    let bin_deg = 180.0 / bins as f64;
    let mut hist = vec![0.0; bins];
    for e in &field.points {
        let a = line_angle(e).to_degrees();
        let b = (((a + 90.0) / bin_deg).floor() as usize).min(bins - 1);
        hist[b] += f64::from(e.magnitude());
    }
    let total: f64 = hist.iter().sum();
    let comps = gmm::fit_periodic(&hist, p.gmm_components, p.gmm_iterations, p.gmm_min_sigma_deg / bin_deg);
    let smoothed = gmm::density(&comps, bins, total);
    let cwt = CwtPeakParams {
        min_width: 1.0,
        max_width: (p.cwt_max_width_deg / bin_deg).max(1.0),
        num_widths: 8,
        ..CwtPeakParams::default()
    };
    let top = smoothed.iter().copied().fold(0.0, f64::max);
    let all: Vec<(f64, f64)> = if top > 0.0 {
        find_peaks_cwt(&smoothed, &cwt, true)
            .into_iter()
            .map(|pk| (smoothed[pk.index], -90.0 + (pk.index as f64 + 0.5) * bin_deg))
            .collect()
    } else {
        Vec::new()
    };
    let strong: Vec<f64> = all.iter().filter(|pk| pk.0 >= p.min_relative_peak * top).map(|pk| pk.1).collect();
    let mut peaks: Vec<(f64, f64)> = all
        .into_iter()
        .filter(|&(h, deg)| {
            h >= p.min_relative_peak * top
                || (h >= p.square_min_relative_peak * top
                    && strong.iter().any(|&s| angular_gap_deg(s + 90.0, deg) < p.min_separation_deg))
        })
        .collect();
    // strongest first; a peak too close to a stronger one is the same orientation
    peaks.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.total_cmp(&b.1)));
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for pk in peaks {
        if kept.iter().all(|k| angular_gap_deg(k.1, pk.1) >= p.min_separation_deg) {
            kept.push(pk);
        }
    }
    if let Some(n) = p.count {
        kept.truncate(n);
    }
    let refined: Vec<(f64, f64)> = kept
        .par_iter()
        .map(|&(h, deg)| {
            let a = deg.to_radians();
            let a = if p.refine_window_deg > 0.0 {
                refine(field, a, p.refine_window_deg.to_radians(), p.alignment_tolerance_deg.to_radians())
            } else {
                a
            };
            (fold_half_turn(a), h / top)
        })
        .collect();
    // refinement may bring two peaks of one orientation (the two horns that a rasterised
    // edge's oscillating gradient leaves in the histogram) together: merge them again
    let mut out: Vec<(f64, f64)> = Vec::new();
    for r in refined {
        if out.iter().all(|o| angular_gap_deg(o.0.to_degrees(), r.0.to_degrees()) >= p.min_separation_deg) {
            out.push(r);
        }
    }
    // a weak peak beside a stronger orientation, with none square to it, is the stronger
    // one's skirt (small obstacles such as pallet feet spread their gradients around the
    // racks' direction) rather than boundary of its own
    if p.count.is_none() {
        let deg = |o: &(f64, f64)| o.0.to_degrees();
        let skirt = |o: &(f64, f64)| {
            o.1 < p.skirt_max_relative
                && out.iter().any(|s| s.1 > o.1 && angular_gap_deg(deg(s), deg(o)) < p.skirt_max_gap_deg)
                && !out.iter().any(|s| angular_gap_deg(deg(s), deg(o) + 90.0) < p.min_separation_deg)
        };
        out = out.iter().filter(|o| !skirt(o)).copied().collect();
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Orientations {
        angles: out.iter().map(|o| o.0).collect(),
        strengths: out.iter().map(|o| o.1).collect(),
        histogram: hist,
        smoothed,
    }
}

fn angular_gap_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// The edge points that vote for lines of direction `theta`, and their weights.
pub(crate) fn aligned_points(field: &EdgeField, theta: f64, tolerance: f64) -> Vec<([f64; 2], f64)> {
    let n = [-theta.sin(), theta.cos()];
    let cos_tol = tolerance.cos();
    field
        .points
        .iter()
        .filter_map(|e| {
            let (gx, gy) = (f64::from(e.gx), f64::from(e.gy));
            let m = gx.hypot(gy);
            let c = (gx * n[0] + gy * n[1]).abs() / m;
            (c >= cos_tol).then(|| ([f64::from(e.x), f64::from(e.y)], m * c))
        })
        .collect()
}

/// Sharpness of the projection of weighted points onto the normal of `theta`: Σ h·(g∗h),
/// with h the radiogram in quarter-pixel bins and g a Gaussian of σ = ½ px. Unlike Σ h² on
/// 1-px bins, it does not favour angles at which points happen to fall on bin centres.
fn sharpness(points: &[([f64; 2], f64)], theta: f64, span: f64) -> f64 {
    const SUB: f64 = 4.0;
    const KERNEL: [f64; 7] = [0.0111, 0.0439, 0.1353, 0.3247, 0.6065, 0.8825, 1.0];
    let n = [-theta.sin(), theta.cos()];
    let len = (2.0 * span * SUB) as usize + 3;
    let mut h = vec![0.0; len];
    for &(p, w) in points {
        let r = (n[0] * p[0] + n[1] * p[1] + span) * SUB;
        let b = r.floor();
        let f = r - b;
        let b = b as usize;
        if b + 1 < len {
            h[b] += w * (1.0 - f);
            h[b + 1] += w * f;
        }
    }
    // symmetric kernel exp(-k²/(2·2²)) for k = −6..6 (σ = 2 sub-bins); KERNEL holds k = 6 down to 0
    let weight = |k: usize| if k <= 6 { KERNEL[6 - k] } else { 0.0 };
    let mut s = 0.0;
    for i in 0..len {
        if h[i] == 0.0 {
            continue;
        }
        let mut acc = h[i] * weight(0);
        for k in 1..=6 {
            if i >= k {
                acc += h[i - k] * weight(k);
            }
            if i + k < len {
                acc += h[i + k] * weight(k);
            }
        }
        s += h[i] * acc;
    }
    s
}

/// Refines an orientation by maximising radiogram sharpness within ±`window`.
fn refine(field: &EdgeField, theta0: f64, window: f64, tolerance: f64) -> f64 {
    let mut pts = aligned_points(field, theta0, tolerance);
    if pts.len() < 10 {
        return theta0;
    }
    // deterministic thinning keeps the search fast on very large maps
    const MAX_POINTS: usize = 400_000;
    if pts.len() > MAX_POINTS {
        let step = pts.len().div_ceil(MAX_POINTS);
        pts = pts.into_iter().step_by(step).collect();
    }
    let span = (field.width as f64).hypot(field.height as f64) + 2.0;
    let search = |centre: f64, half: f64, steps: usize| -> f64 {
        let cand: Vec<f64> = (0..=2 * steps).map(|k| centre - half + half * k as f64 / steps as f64).collect();
        let scores: Vec<f64> = cand.par_iter().map(|&t| sharpness(&pts, t, span)).collect();
        let best = (0..cand.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b])).expect("candidates");
        if best == 0 || best + 1 == cand.len() {
            return cand[best];
        }
        // parabola through the best and its neighbours
        let (l, c, r) = (scores[best - 1], scores[best], scores[best + 1]);
        let den = l - 2.0 * c + r;
        let off = if den < 0.0 { 0.5 * (l - r) / den } else { 0.0 };
        cand[best] + off.clamp(-1.0, 1.0) * half / steps as f64
    };
    let coarse = search(theta0, window, 30);
    search(coarse, window / 15.0, 10)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of_lines(angles_deg: &[f64], size: usize) -> EdgeField {
        // edge points along several parallel lines for each angle, gradients along the normal
        let mut points = Vec::new();
        for &a in angles_deg {
            let t = a.to_radians();
            let (d, n) = ([t.cos(), t.sin()], [-t.sin(), t.cos()]);
            for k in -3i32..=3 {
                let off = f64::from(k) * 40.0;
                for s in -300..300 {
                    let p = [
                        size as f64 / 2.0 + d[0] * f64::from(s) + n[0] * off,
                        size as f64 / 2.0 + d[1] * f64::from(s) + n[1] * off,
                    ];
                    let q = [p[0].floor() + 0.5, p[1].floor() + 0.5];
                    points.push(EdgePoint {
                        x: q[0] as f32,
                        y: q[1] as f32,
                        gx: (4.0 * n[0]) as f32,
                        gy: (4.0 * n[1]) as f32,
                    });
                }
            }
        }
        EdgeField { points, width: size, height: size }
    }

    #[test]
    fn finds_three_non_perpendicular_orientations() {
        let f = field_of_lines(&[-50.0, 10.0, 70.0], 800);
        let o = dominant_orientations(&f, &OrientationParams::default());
        let got: Vec<f64> = o.angles.iter().map(|a| a.to_degrees()).collect();
        assert_eq!(got.len(), 3, "{got:?}");
        for (g, w) in got.iter().zip([-50.0, 10.0, 70.0]) {
            assert!((g - w).abs() < 0.3, "{got:?}");
        }
    }

    /// The lines at `weak`, and `times` as much boundary along each of `strong`.
    fn weighted(weak: &[f64], strong: &[f64], times: usize) -> EdgeField {
        let mut f = field_of_lines(weak, 800);
        let more = field_of_lines(strong, 800);
        for _ in 0..times {
            f.points.extend(more.points.iter().copied());
        }
        f
    }

    /// The orientations found, in whole degrees.
    fn found(f: &EdgeField, p: &OrientationParams) -> Vec<i64> {
        dominant_orientations(f, p).angles.iter().map(|a| a.to_degrees().round() as i64).collect()
    }

    #[test]
    fn a_weak_orientation_is_kept_only_square_to_a_strong_one() {
        // rows of pallet feet: a boundary fifteen times as long along the rows as across them
        let mixed = |across: f64| weighted(&[across], &[3.0], 15);
        let p = OrientationParams::default();
        assert_eq!(found(&mixed(93.0), &p), vec![-87, 3]);
        assert_eq!(found(&mixed(48.0), &p), vec![3], "not square: a minor boundary");
        let strict = OrientationParams { square_min_relative_peak: p.min_relative_peak, ..p };
        assert_eq!(found(&mixed(93.0), &strict), vec![3]);
    }

    #[test]
    fn a_weak_peak_beside_a_strong_one_is_its_skirt_unless_square_to_another() {
        // a hall at 0° and 90°, and a sixth as much boundary at 8° (or at 8° and 98°)
        let field = |weak: &[f64]| weighted(weak, &[0.0, 90.0], 6);
        let p = OrientationParams::default();
        assert_eq!(found(&field(&[8.0]), &p), vec![-90, 0]);
        assert_eq!(found(&field(&[8.0, 98.0]), &p), vec![-90, -82, 0, 8], "a second hall, square");
        let keep = OrientationParams { skirt_max_relative: 0.0, ..p };
        assert_eq!(found(&field(&[8.0]), &keep), vec![-90, 0, 8]);
    }

    #[test]
    fn given_count_keeps_strongest() {
        let f = field_of_lines(&[0.0, 45.0], 800);
        let o = dominant_orientations(&f, &OrientationParams { count: Some(1), ..Default::default() });
        assert_eq!(o.angles.len(), 1);
    }
}
