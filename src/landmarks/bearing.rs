//! Bearing-only mapping of pillars from a known vehicle pose (Paper A §3): an extended Kalman
//! filter after Bailey (2003) with constrained initialisation. The vehicle's pose comes from
//! its localisation system, so it is neither predicted nor updated; with a known pose the
//! pillars' estimates are independent, and each tracked pillar is a 2-D filter of its own.
//!
//! A bearing alone says nothing of range, so a track is not initialised at its first sight:
//! its rays are held until the angle between the first and the latest reaches a parallax at
//! which their intersection is well conditioned (Bailey's constraint), then triangulated by
//! weighted least squares for a mean and covariance, and every later bearing updates it.
//! Tracks of one pillar seen on separate passes are fused where their estimates agree.

use super::{Landmark, LandmarkError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

/// One bearing: the vehicle's pose (metres, radians) when it saw a pillar, the bearing to it
/// in the vehicle's frame (radians, counter-clockwise from ahead) and the track the pillar
/// detector gave it (consecutive sightings of one pillar).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub bearing: f64,
    pub track: u64,
}

/// Parameters of the mapping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BearingParams {
    /// Standard deviation of a bearing, degrees.
    pub bearing_sd_deg: f64,
    /// Parallax a track's rays must span before it is initialised, degrees.
    pub min_parallax_deg: f64,
    /// Squared Mahalanobis distance under which two tracks are one pillar. The χ² 99% gate
    /// (9.21) left 10 duplicates among 480 pillars: tracks seen at a glancing angle come out a
    /// few centimetres off with a covariance too small for that (6 to 20 apart); two pillars
    /// of back-to-back racks, 0.3 m apart, are 280 and more apart.
    pub merge_gate: f64,
}

impl Default for BearingParams {
    fn default() -> Self {
        Self { bearing_sd_deg: 0.5, min_parallax_deg: 10.0, merge_gate: 25.0 }
    }
}

/// Reads observations: CSV with the header `x,y,theta,bearing,track`.
pub fn read_observations(path: &Path) -> Result<Vec<Observation>, LandmarkError> {
    let err = |line: Option<usize>, message: String| LandmarkError { path: path.display().to_string(), line, message };
    let text = crate::files::read_text(path, 256 << 20).map_err(|e| err(None, e.to_string()))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().map(|(_, h)| h.split(',').map(str::trim).collect()).unwrap_or_default();
    if header != ["x", "y", "theta", "bearing", "track"] {
        return Err(err(Some(1), "the header must be x,y,theta,bearing,track".into()));
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let [x, y, theta, bearing, track] = fields[..] else {
            return Err(err(Some(i + 1), format!("5 fields expected, found {}", fields.len())));
        };
        let num = |s: &str| match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(err(Some(i + 1), format!("not a finite number: {s:?}"))),
        };
        let track = track.parse::<u64>().map_err(|e| err(Some(i + 1), format!("track {track:?}: {e}")))?;
        out.push(Observation { x: num(x)?, y: num(y)?, theta: num(theta)?, bearing: num(bearing)?, track });
    }
    if out.is_empty() {
        return Err(err(None, "no observations".into()));
    }
    Ok(out)
}

/// A pillar's estimate: mean and covariance.
#[derive(Debug, Clone, Copy)]
struct Estimate {
    mean: [f64; 2],
    /// (xx, xy, yy)
    cov: [f64; 3],
}

impl Estimate {
    fn landmark(&self) -> Landmark {
        let [xx, xy, yy] = self.cov;
        Landmark { x: self.mean[0], y: self.mean[1], cov_xx: xx, cov_xy: xy, cov_yy: yy }
    }

    /// The EKF update with one bearing `alpha` (world frame) from `origin`.
    fn update(&mut self, origin: [f64; 2], alpha: f64, var: f64) {
        let (dx, dy) = (self.mean[0] - origin[0], self.mean[1] - origin[1]);
        let r2 = dx * dx + dy * dy;
        if r2 < 1e-6 {
            return;
        }
        let h = [-dy / r2, dx / r2];
        let [xx, xy, yy] = self.cov;
        let ph = [xx * h[0] + xy * h[1], xy * h[0] + yy * h[1]];
        let s = h[0] * ph[0] + h[1] * ph[1] + var;
        let k = [ph[0] / s, ph[1] / s];
        let innovation = wrap(alpha - dy.atan2(dx));
        self.mean = [self.mean[0] + k[0] * innovation, self.mean[1] + k[1] * innovation];
        // P − K S Kᵀ
        self.cov = [xx - k[0] * k[0] * s, xy - k[0] * k[1] * s, yy - k[1] * k[1] * s];
    }
}

/// An angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

/// A ray towards a pillar: the vehicle's position and the bearing in the world frame.
type Ray = ([f64; 2], f64);

/// The weighted least-squares intersection of rays (origin, world bearing): each ray says the
/// pillar lies on its line, to within its bearing's standard deviation times the range.
fn triangulate(rays: &[Ray], var: f64) -> Option<Estimate> {
    let mut guess: Option<[f64; 2]> = None;
    let mut est = None;
    // twice: the second pass weights each ray by the range the first pass found
    for _ in 0..2 {
        let (mut a, mut b) = ([[0.0; 2]; 2], [0.0; 2]);
        for &(o, alpha) in rays {
            let nrm = [-alpha.sin(), alpha.cos()];
            let r2 = guess.map_or(1.0, |g| ((g[0] - o[0]).powi(2) + (g[1] - o[1]).powi(2)).max(0.01));
            let w = 1.0 / (r2 * var);
            let c = nrm[0] * o[0] + nrm[1] * o[1];
            for i in 0..2 {
                for j in 0..2 {
                    a[i][j] += w * nrm[i] * nrm[j];
                }
                b[i] += w * nrm[i] * c;
            }
        }
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det <= 0.0 || !det.is_finite() {
            return None;
        }
        let mean = [(a[1][1] * b[0] - a[0][1] * b[1]) / det, (a[0][0] * b[1] - a[1][0] * b[0]) / det];
        // ahead of the rays, not behind them
        if rays.iter().any(|&(o, alpha)| (mean[0] - o[0]) * alpha.cos() + (mean[1] - o[1]) * alpha.sin() <= 0.0) {
            return None;
        }
        guess = Some(mean);
        est = Some(Estimate { mean, cov: [a[1][1] / det, -a[0][1] / det, a[0][0] / det] });
    }
    est
}

/// Maps pillars from bearings: one landmark per pillar, with its covariance, in the order of
/// the tracks' first sightings.
pub fn map_bearings(obs: &[Observation], p: &BearingParams) -> Vec<Landmark> {
    let var = p.bearing_sd_deg.to_radians().powi(2);
    let parallax = p.min_parallax_deg.to_radians();
    let mut tracks: BTreeMap<u64, (usize, Vec<Ray>)> = BTreeMap::new();
    for (k, o) in obs.iter().enumerate() {
        tracks.entry(o.track).or_insert_with(|| (k, Vec::new())).1.push(([o.x, o.y], o.theta + o.bearing));
    }
    let mut ordered: Vec<(usize, Vec<Ray>)> = tracks.into_values().collect();
    ordered.sort_by_key(|t| t.0);
    let mut estimates: Vec<Estimate> = Vec::new();
    for (_, rays) in ordered {
        // held until the rays span the parallax, then initialised and updated
        let Some(ready) = rays.iter().position(|r| wrap(r.1 - rays[0].1).abs() >= parallax) else { continue };
        let Some(mut e) = triangulate(&rays[..=ready], var) else { continue };
        for &(o, alpha) in &rays[ready + 1..] {
            e.update(o, alpha, var);
        }
        estimates.push(e);
    }
    fuse(estimates, p.merge_gate).iter().map(Estimate::landmark).collect()
}

/// Fuses estimates of one pillar (information-weighted), greedily in order.
fn fuse(estimates: Vec<Estimate>, gate: f64) -> Vec<Estimate> {
    let mut out: Vec<Estimate> = Vec::new();
    // estimates ordered by x, so only those within reach are compared
    let mut by_x: Vec<(f64, usize)> = Vec::new();
    for e in estimates {
        let reach = 3.0 * e.cov[0].max(e.cov[2]).sqrt() + 0.5;
        let lo = by_x.partition_point(|&(x, _)| x < e.mean[0] - reach);
        let hi = by_x.partition_point(|&(x, _)| x <= e.mean[0] + reach);
        let close = by_x[lo..hi].iter().map(|&(_, k)| k).find(|&k| mahalanobis2(&out[k], &e) < gate);
        match close {
            Some(k) => out[k] = combine(&out[k], &e),
            None => {
                let at = by_x.partition_point(|&(x, _)| x < e.mean[0]);
                by_x.insert(at, (e.mean[0], out.len()));
                out.push(e);
            }
        }
    }
    out
}

fn mahalanobis2(a: &Estimate, b: &Estimate) -> f64 {
    let d = [a.mean[0] - b.mean[0], a.mean[1] - b.mean[1]];
    let s = [a.cov[0] + b.cov[0], a.cov[1] + b.cov[1], a.cov[2] + b.cov[2]];
    let det = s[0] * s[2] - s[1] * s[1];
    if det <= 0.0 {
        return f64::INFINITY;
    }
    (d[0] * d[0] * s[2] - 2.0 * d[0] * d[1] * s[1] + d[1] * d[1] * s[0]) / det
}

fn inverse(c: [f64; 3]) -> [f64; 3] {
    let det = c[0] * c[2] - c[1] * c[1];
    [c[2] / det, -c[1] / det, c[0] / det]
}

fn combine(a: &Estimate, b: &Estimate) -> Estimate {
    let (ia, ib) = (inverse(a.cov), inverse(b.cov));
    let info = [ia[0] + ib[0], ia[1] + ib[1], ia[2] + ib[2]];
    let cov = inverse(info);
    let v = |i: [f64; 3], m: [f64; 2]| [i[0] * m[0] + i[1] * m[1], i[1] * m[0] + i[2] * m[1]];
    let (va, vb) = (v(ia, a.mean), v(ib, b.mean));
    let sum = [va[0] + vb[0], va[1] + vb[1]];
    Estimate { mean: [cov[0] * sum[0] + cov[1] * sum[1], cov[1] * sum[0] + cov[2] * sum[1]], cov }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pillar_from_bearings_along_a_straight_path() {
        // the vehicle drives along y = 0 heading +x; the pillar is at (10, 3)
        let obs: Vec<Observation> = (0..40)
            .map(|k| {
                let x = k as f64 * 0.5;
                Observation { x, y: 0.0, theta: 0.0, bearing: (3.0_f64).atan2(10.0 - x), track: 7 }
            })
            .collect();
        let lms = map_bearings(&obs, &BearingParams::default());
        assert_eq!(lms.len(), 1);
        assert!((lms[0].x - 10.0).abs() < 1e-6 && (lms[0].y - 3.0).abs() < 1e-6, "{:?}", lms[0]);
        assert!(lms[0].cov_xx > 0.0 && lms[0].cov_xx * lms[0].cov_yy > lms[0].cov_xy.powi(2));
        // two passes of one pillar are one landmark
        let mut twice = obs.clone();
        twice.extend(obs.iter().map(|o| Observation { track: 8, ..*o }));
        assert_eq!(map_bearings(&twice, &BearingParams::default()).len(), 1);
    }
}
