//! Landmark maps of rack pillars modelled by repetitive canonical models (Paper A): each line of
//! pillars is M(n, d, x, y, θ) — n pillars d metres apart from (x, y) along θ.
//!
//! 1. Segmentation by a closed-form Hough transform (§2.1): every pair of landmarks' sinusoids
//!    ρ = x cos φ + y sin φ intersects once, at the normal φ and offset ρ of the line through
//!    both. The intersections' orientation histogram gives the dominant orientations (§3.1);
//!    only intersections within ±5° of one are kept, and DBSCAN clusters them per orientation
//!    (with at least n(n−1)/4 samples for the shortest line expected). Each landmark joins the
//!    cluster it has the most intersections in.
//! 2. Spacing by Fourier transform (§2.2): the set projected onto its axis as a sum of 1-D
//!    Gaussians (eq. 5), its spectrum's dominant frequency gives d; every landmark then gets
//!    its index along the line, and a regression of positions on indices refines d and n
//!    (missing pillars in between keep their index).
//! 3. Fitting (§2.3): (x, y) maximises the sum of the landmarks' densities at the model's
//!    points (eq. 7), by fixed-point iteration from the regression's start.

use linfa::traits::Transformer;
use linfa_clustering::Dbscan;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

/// A pillar: position (metres) and covariance (m², eq. 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Landmark {
    pub x: f64,
    pub y: f64,
    pub cov_xx: f64,
    pub cov_xy: f64,
    pub cov_yy: f64,
}

/// A landmark map that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{path}{at}: {message}", at = line.map_or(String::new(), |l| format!(":{l}")))]
pub struct LandmarkError {
    pub path: String,
    pub line: Option<usize>,
    pub message: String,
}

/// Parameters of the modelling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandmarkParams {
    /// The fewest pillars a line may have (DBSCAN's minimum samples are n(n−1)/4 of it).
    pub min_pillars: usize,
    /// Intersections kept around each dominant orientation, degrees (Paper A: 5).
    pub orientation_window_deg: f64,
    /// DBSCAN's radius in (angle × `angle_scale_m`, ρ) space, metres.
    pub cluster_radius_m: f64,
    /// Metres per radian of Hough angle when clustering.
    pub angle_scale_m: f64,
}

impl Default for LandmarkParams {
    fn default() -> Self {
        Self { min_pillars: 6, orientation_window_deg: 5.0, cluster_radius_m: 0.15, angle_scale_m: 10.0 }
    }
}

/// One model M(n, d, x, y, θ) and the landmarks it was fitted to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RackModel {
    pub n: usize,
    pub d: f64,
    pub x: f64,
    pub y: f64,
    /// Direction, radians in [−π/2, π/2).
    pub theta_rad: f64,
    /// Indices into the landmark map.
    pub landmarks: Vec<usize>,
}

impl RackModel {
    /// The model's points p_j = (x, y) + j·d·(cos θ, sin θ), 0 ≤ j < n (eq. 3).
    pub fn points(&self) -> Vec<[f64; 2]> {
        let (s, c) = self.theta_rad.sin_cos();
        (0..self.n).map(|j| [self.x + j as f64 * self.d * c, self.y + j as f64 * self.d * s]).collect()
    }
}

/// Reads a landmark map: CSV with the header `x,y,cov_xx,cov_xy,cov_yy`, or a JSON array of
/// objects with those fields. Covariances must be positive definite.
pub fn read(path: &Path) -> Result<Vec<Landmark>, LandmarkError> {
    let err = |line: Option<usize>, message: String| LandmarkError { path: path.display().to_string(), line, message };
    let text = std::fs::read_to_string(path).map_err(|e| err(None, e.to_string()))?;
    let mut out = Vec::new();
    if text.trim_start().starts_with('[') {
        let items: Vec<Landmark> =
            serde_json::from_str(&text).map_err(|e| err(Some(e.line()), format!("column {}: {e}", e.column())))?;
        for (k, l) in items.into_iter().enumerate() {
            check(&l).map_err(|m| err(None, format!("landmark {k}: {m}")))?;
            out.push(l);
        }
    } else {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let header: Vec<String> =
            lines.next().map(|(_, h)| h.split(',').map(|s| s.trim().to_string()).collect()).unwrap_or_default();
        if header != ["x", "y", "cov_xx", "cov_xy", "cov_yy"] {
            return Err(err(Some(1), "the header must be x,y,cov_xx,cov_xy,cov_yy".into()));
        }
        for (i, line) in lines {
            let v: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
            let v = v.map_err(|e| err(Some(i + 1), format!("{e}: {line:?}")))?;
            let [x, y, cov_xx, cov_xy, cov_yy] = v[..] else {
                return Err(err(Some(i + 1), format!("5 numbers expected, found {}", v.len())));
            };
            let l = Landmark { x, y, cov_xx, cov_xy, cov_yy };
            check(&l).map_err(|m| err(Some(i + 1), m))?;
            out.push(l);
        }
    }
    if out.len() < 3 {
        return Err(err(None, format!("{} landmarks: at least 3 are needed", out.len())));
    }
    Ok(out)
}

fn check(l: &Landmark) -> Result<(), String> {
    let finite = [l.x, l.y, l.cov_xx, l.cov_xy, l.cov_yy].iter().all(|v| v.is_finite());
    if !finite {
        return Err("values must be finite".into());
    }
    if !(l.cov_xx > 0.0 && l.cov_xx * l.cov_yy - l.cov_xy * l.cov_xy > 0.0) {
        return Err(format!(
            "covariance [[{}, {}], [{}, {}]] is not positive definite",
            l.cov_xx, l.cov_xy, l.cov_xy, l.cov_yy
        ));
    }
    Ok(())
}

/// An angle folded into [−π/2, π/2).
fn fold(a: f64) -> f64 {
    (a + PI / 2.0).rem_euclid(PI) - PI / 2.0
}

/// The intersection of the sinusoids of two points: the normal angle φ ∈ [−π/2, π/2) and
/// offset ρ of the line through both.
fn intersection(a: &Landmark, b: &Landmark) -> (f64, f64) {
    let phi = fold((b.y - a.y).atan2(b.x - a.x) + PI / 2.0);
    (phi, a.x * phi.cos() + a.y * phi.sin())
}

/// Dominant orientations (normal angles) of the intersections: peaks of a 1° histogram
/// (circular, smoothed over 3°) standing out from its median, the higher of two closer than
/// `window` kept.
fn dominant_orientations(phis: &[f64], window: f64) -> Vec<f64> {
    const BINS: usize = 180;
    let mut h = vec![0.0; BINS];
    for &p in phis {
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

/// Segments the map into aligned sets (§2.1): each set's landmarks and its Hough normal angle.
fn segment(lms: &[Landmark], p: &LandmarkParams) -> Vec<(Vec<usize>, f64)> {
    let mut inter = Vec::with_capacity(lms.len() * lms.len().saturating_sub(1) / 2);
    for i in 0..lms.len() {
        for j in i + 1..lms.len() {
            inter.push((intersection(&lms[i], &lms[j]).0, i, j));
        }
    }
    let phis: Vec<f64> = inter.iter().map(|t| t.0).collect();
    let window = p.orientation_window_deg.to_radians();
    let min_points = (p.min_pillars * p.min_pillars.saturating_sub(1) / 4).max(2);
    // votes[landmark][cluster] over the clusters of every orientation, and each cluster's angles
    let mut votes: Vec<std::collections::BTreeMap<usize, usize>> = vec![Default::default(); lms.len()];
    let mut angles: Vec<(f64, Vec<f64>)> = Vec::new();
    for coarse in dominant_orientations(&phis, window) {
        let offsets = |centre: f64| -> Vec<(f64, usize, usize)> {
            inter
                .iter()
                .filter_map(|&(phi, i, j)| {
                    let d = fold(phi - centre);
                    (d.abs() <= window).then_some((d, i, j))
                })
                .collect()
        };
        // the histogram's bin centre, refined to the median angle of the window
        let mut ds: Vec<f64> = offsets(coarse).iter().map(|t| t.0).collect();
        if ds.len() < min_points {
            continue;
        }
        ds.sort_by(f64::total_cmp);
        let dominant = fold(coarse + ds[ds.len() / 2]);
        // each pair by its angle off the dominant one and by where its midpoint lies across
        // the dominant direction: unlike ρ, that offset does not swing with the pair's angle
        // error times its distance from the origin, so a long line of pillars stays compact
        let (sin, cos) = dominant.sin_cos();
        let near: Vec<(f64, f64, usize, usize)> = offsets(dominant)
            .into_iter()
            .map(|(d, i, j)| {
                let mid = [(lms[i].x + lms[j].x) / 2.0, (lms[i].y + lms[j].y) / 2.0];
                (d, mid[0] * cos + mid[1] * sin, i, j)
            })
            .collect();
        let obs = ndarray::Array2::from_shape_fn((near.len(), 2), |(k, c)| {
            if c == 0 {
                near[k].0 * p.angle_scale_m
            } else {
                near[k].1
            }
        });
        let Ok(labels) = Dbscan::params(min_points).tolerance(p.cluster_radius_m).transform(&obs) else { continue };
        let first = angles.len();
        let clusters = labels.iter().flatten().max().map_or(0, |m| m + 1);
        angles.extend((0..clusters).map(|_| (dominant, Vec::new())));
        for (k, l) in labels.iter().enumerate() {
            if let Some(c) = *l {
                *votes[near[k].2].entry(first + c).or_default() += 1;
                *votes[near[k].3].entry(first + c).or_default() += 1;
                angles[first + c].1.push(near[k].0);
            }
        }
    }
    // each landmark joins the cluster it meets most often (a pillar where two lines cross
    // goes to one of them)
    let mut members = vec![Vec::new(); angles.len()];
    for (i, v) in votes.iter().enumerate() {
        if let Some((&c, &n)) = v.iter().max_by_key(|&(c, n)| (*n, std::cmp::Reverse(*c))) {
            if n * 2 >= p.min_pillars.saturating_sub(1) {
                members[c].push(i);
            }
        }
    }
    let mut sets: Vec<(Vec<usize>, f64)> = members
        .into_iter()
        .zip(angles)
        .filter(|(m, _)| m.len() >= p.min_pillars)
        .map(|(m, (dominant, mut a))| {
            a.sort_by(f64::total_cmp);
            (m, fold(dominant + a[a.len() / 2]))
        })
        .collect();
    sets.sort_by(|a, b| a.0.cmp(&b.0));
    sets
}

/// The spacing of positions along a line from the spectrum of their Gaussian sum (eq. 5–6).
fn spacing(t: &[f64], sigma: &[f64]) -> Option<f64> {
    let (lo, hi) = t.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let span = hi - lo;
    if span <= 0.0 {
        return None;
    }
    let h = 0.01_f64.min(span / 256.0);
    let len = ((span + 1.0) / h).ceil() as usize;
    let n = (len * 8).next_power_of_two();
    let mut buf: Vec<rustfft::num_complex::Complex<f64>> = vec![rustfft::num_complex::Complex::new(0.0, 0.0); n];
    for (&tj, &sj) in t.iter().zip(sigma) {
        let s = sj.max(h);
        for (k, b) in buf.iter_mut().enumerate().take(len) {
            let x = lo - 0.5 + k as f64 * h;
            b.re += (-(x - tj).powi(2) / (2.0 * s * s)).exp() / (s * (2.0 * PI).sqrt());
        }
    }
    rustfft::FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let mag: Vec<f64> = buf[..n / 2].iter().map(|c| c.norm()).collect();
    // below one cycle over the span is the envelope, not the spacing
    let k_min = ((n as f64 * h / span).ceil() as usize + 1).max(2);
    let k0 = (k_min..mag.len() - 1).max_by(|&a, &b| mag[a].total_cmp(&mag[b]))?;
    let (a, b, c) = (mag[k0 - 1], mag[k0], mag[k0 + 1]);
    let shift = if a - 2.0 * b + c != 0.0 { 0.5 * (a - c) / (a - 2.0 * b + c) } else { 0.0 };
    Some(n as f64 * h / (k0 as f64 + shift))
}

/// Fits one model to an aligned set (§2.2–2.3).
fn fit(lms: &[Landmark], set: &[usize], normal: f64) -> Option<RackModel> {
    let theta = fold(normal + PI / 2.0);
    let (s, c) = theta.sin_cos();
    let u = [c, s];
    let v = [-s, c];
    let sd = |l: &Landmark, w: [f64; 2]| {
        (w[0] * w[0] * l.cov_xx + 2.0 * w[0] * w[1] * l.cov_xy + w[1] * w[1] * l.cov_yy).sqrt()
    };
    // (along, across, σ along (eq. 5), index)
    let mut pts: Vec<(f64, f64, f64, usize)> = set
        .iter()
        .map(|&i| {
            let l = &lms[i];
            (l.x * u[0] + l.y * u[1], l.x * v[0] + l.y * v[1], sd(l, u), i)
        })
        .collect();
    // a pillar of a crossing line that happens to lie near this one is not of it: off the
    // line by more than three standard deviations
    let mut across: Vec<f64> = pts.iter().map(|p| p.1).collect();
    across.sort_by(f64::total_cmp);
    let middle = across[across.len() / 2];
    pts.retain(|p| (p.1 - middle).abs() <= 3.0 * sd(&lms[p.3], v).max(0.02));
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if pts.len() < 3 {
        return None;
    }
    let t: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let sig: Vec<f64> = pts.iter().map(|p| p.2).collect();
    let d0 = spacing(&t, &sig)?;
    // each landmark's index along the line, then a regression of position on index
    let idx: Vec<f64> = t.iter().map(|&tj| ((tj - t[0]) / d0).round()).collect();
    let m = idx.len() as f64;
    let (mi, mt) = (idx.iter().sum::<f64>() / m, t.iter().sum::<f64>() / m);
    let sxx: f64 = idx.iter().map(|k| (k - mi).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let d = idx.iter().zip(&t).map(|(k, tj)| (k - mi) * (tj - mt)).sum::<f64>() / sxx;
    let a = mt - d * mi;
    // ... nor is one that falls between the pillars
    let on_grid: Vec<bool> = idx.iter().zip(&t).map(|(k, tj)| (tj - a - k * d).abs() <= d / 4.0).collect();
    if on_grid.iter().any(|&g| !g) {
        let set: Vec<usize> = pts.iter().zip(&on_grid).filter(|(_, &g)| g).map(|(p, _)| p.3).collect();
        return if set.len() >= 3 && set.len() < pts.len() { fit(lms, &set, normal) } else { None };
    }
    let n = *idx.last()? as usize + 1;
    let offset = pts.iter().map(|p| p.1).sum::<f64>() / m;
    let mut start = [a * u[0] + offset * v[0], a * u[1] + offset * v[1]];
    // eq. 7 by fixed-point iteration: the weighted mean of (landmark − model offset), each
    // pair weighted by the landmark's density at the model point, in the landmark's metric
    for _ in 0..20 {
        let (mut acc, mut info) = ([0.0; 2], [[0.0; 2]; 2]);
        for &(_, _, _, i) in &pts {
            let l = &lms[i];
            let det = l.cov_xx * l.cov_yy - l.cov_xy * l.cov_xy;
            let inv = [[l.cov_yy / det, -l.cov_xy / det], [-l.cov_xy / det, l.cov_xx / det]];
            for j in 0..n {
                let o = [j as f64 * d * u[0], j as f64 * d * u[1]];
                let r = [l.x - o[0] - start[0], l.y - o[1] - start[1]];
                let q = r[0] * (inv[0][0] * r[0] + inv[0][1] * r[1]) + r[1] * (inv[1][0] * r[0] + inv[1][1] * r[1]);
                let w = (-0.5 * q).exp() / (2.0 * PI * det.sqrt());
                if w < 1e-12 {
                    continue;
                }
                let target = [l.x - o[0], l.y - o[1]];
                for (r, row) in inv.iter().enumerate() {
                    for (k, &g) in row.iter().enumerate() {
                        info[r][k] += w * g;
                    }
                    acc[r] += w * (row[0] * target[0] + row[1] * target[1]);
                }
            }
        }
        let det = info[0][0] * info[1][1] - info[0][1] * info[1][0];
        if det <= 0.0 {
            break;
        }
        let next =
            [(info[1][1] * acc[0] - info[0][1] * acc[1]) / det, (-info[1][0] * acc[0] + info[0][0] * acc[1]) / det];
        let moved = (next[0] - start[0]).hypot(next[1] - start[1]);
        start = next;
        if moved < 1e-6 {
            break;
        }
    }
    let mut landmarks: Vec<usize> = pts.iter().map(|p| p.3).collect();
    landmarks.sort_unstable();
    Some(RackModel { n, d, x: start[0], y: start[1], theta_rad: theta, landmarks })
}

/// Models every line of pillars in a landmark map, ordered by their first landmark.
pub fn model(lms: &[Landmark], p: &LandmarkParams) -> Vec<RackModel> {
    let mut models: Vec<RackModel> = segment(lms, p).iter().filter_map(|(set, phi)| fit(lms, set, *phi)).collect();
    models.sort_by(|a, b| a.landmarks.cmp(&b.landmarks));
    models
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
    fn spacing_of_a_regular_row() {
        let t: Vec<f64> = (0..12).map(|k| 1.0 + 2.5 * k as f64).collect();
        let d = spacing(&t, &[0.05; 12]).unwrap();
        assert!((d - 2.5).abs() < 0.05, "{d}");
    }

    #[test]
    fn bad_covariances_are_refused() {
        assert!(check(&Landmark { x: 0.0, y: 0.0, cov_xx: 1.0, cov_xy: 2.0, cov_yy: 1.0 }).is_err());
        assert!(check(&lm(0.0, 0.0)).is_ok());
    }
}
