//! Lines by radiography (Paper B II-B): the edge points whose gradient is perpendicular to a
//! dominant orientation are projected onto that orientation's normal; each peak of the
//! resulting signal (found by CWT) is a line. Peak magnitude (importance) and width set the
//! resolution of the decomposition.

use super::cwt::{find_peaks_cwt, CwtPeakParams};
use super::gradient::EdgeField;
use super::orientations::aligned_points;
use super::Line;
use serde::{Deserialize, Serialize};

/// Which lines make the decomposition: coarse for labelling, fine for paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    #[default]
    Coarse,
    Fine,
}

/// Thresholds that select the lines of one resolution level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LevelFilter {
    /// Least importance (metres of aligned boundary) of a line.
    pub min_importance_m: f64,
    /// Least importance relative to the strongest line of the same orientation.
    pub min_relative: f64,
    /// Widest matching wavelet (pixels) of a line; wider peaks are blurred structure.
    pub max_width_px: f64,
}

impl Default for LevelFilter {
    fn default() -> Self {
        Self { min_importance_m: 1.0, min_relative: 0.02, max_width_px: 20.0 }
    }
}

/// Parameters of line detection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LineParams {
    /// Edge points whose gradient is within this angle (degrees) of the normal are projected.
    pub alignment_tolerance_deg: f64,
    /// The CWT peak detector on the radiogram (widths in pixels).
    pub cwt: CwtPeakParams,
    /// Lines of one orientation closer than this (pixels) are one line, the more important kept.
    pub min_separation_px: f64,
    /// Lines of the coarse decomposition.
    pub coarse: LevelFilter,
    /// Lines of the fine decomposition.
    pub fine: LevelFilter,
    /// Which of the two levels the decomposition uses.
    pub level: Level,
}

impl Default for LineParams {
    fn default() -> Self {
        Self {
            alignment_tolerance_deg: 20.0,
            cwt: CwtPeakParams::default(),
            min_separation_px: 2.0,
            coarse: LevelFilter { min_importance_m: 2.0, min_relative: 0.06, max_width_px: 20.0 },
            fine: LevelFilter { min_importance_m: 0.4, min_relative: 0.0, max_width_px: 20.0 },
            level: Level::Coarse,
        }
    }
}

/// Sobel weight of one metre of a clean occupied/free boundary, per pixel of resolution: two
/// pixels straddle the boundary, each with magnitude 4.
const WEIGHT_PER_BOUNDARY_PX: f64 = 8.0;

/// The radiogram of `field` along direction `theta`: the weighted projection of aligned edge
/// points onto the normal in 1-px bins, and the offset ρ of the first bin's centre.
pub fn radiogram(field: &EdgeField, theta: f64, tolerance: f64) -> (Vec<f64>, f64) {
    let n = [-theta.sin(), theta.cos()];
    let (w, h) = (field.width as f64, field.height as f64);
    let corners = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]].map(|c: [f64; 2]| n[0] * c[0] + n[1] * c[1]);
    let lo = corners.iter().copied().fold(f64::INFINITY, f64::min).floor();
    let hi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max).ceil();
    let len = (hi - lo) as usize + 2;
    let mut sig = vec![0.0; len];
    for (p, wt) in aligned_points(field, theta, tolerance) {
        let r = n[0] * p[0] + n[1] * p[1] - lo - 0.5;
        let b = r.floor();
        let f = r - b;
        if b < 0.0 {
            continue;
        }
        let b = b as usize;
        if b + 1 < len {
            sig[b] += wt * (1.0 - f);
            sig[b + 1] += wt * f;
        }
    }
    (sig, lo + 0.5)
}

/// All line candidates along the given orientations (grid-frame radians), strongest first
/// within each orientation; `resolution` (m/px) converts importance to metres.
///
/// Lines are not yet filtered by level: see [`select_lines`].
pub fn detect_lines(field: &EdgeField, angles: &[f64], resolution: f64, p: &LineParams) -> Vec<Line> {
    let tol = p.alignment_tolerance_deg.to_radians();
    let mut out = Vec::new();
    for (oi, &theta) in angles.iter().enumerate() {
        let (sig, rho0) = radiogram(field, theta, tol);
        let mut lines: Vec<Line> = peak_candidates(&sig, &p.cwt)
            .into_iter()
            .map(|(index, width)| {
                let (a, b) = (index.saturating_sub(2), (index + 3).min(sig.len()));
                let mass: f64 = sig[a..b].iter().sum();
                let centroid =
                    if mass > 0.0 { (a..b).map(|i| i as f64 * sig[i]).sum::<f64>() / mass } else { index as f64 };
                Line {
                    theta,
                    rho: rho0 + centroid,
                    importance: mass / WEIGHT_PER_BOUNDARY_PX * resolution,
                    width,
                    orientation: oi,
                }
            })
            .filter(|l| l.importance > 0.0)
            .collect();
        lines.sort_by(|a, b| b.importance.total_cmp(&a.importance).then(a.rho.total_cmp(&b.rho)));
        let mut kept: Vec<Line> = Vec::new();
        for l in lines {
            if kept.iter().all(|k| (k.rho - l.rho).abs() >= p.min_separation_px) {
                kept.push(l);
            }
        }
        out.extend(kept);
    }
    out
}

/// Peak positions (sample index, wavelet width) of a radiogram.
///
/// The CWT ridges of Du et al. give the peaks and their widths; each is moved to the
/// radiogram's own maximum within half its width, because a ridge that spans two nearby
/// structures at coarse scales can end between them.
fn peak_candidates(sig: &[f64], cwt: &CwtPeakParams) -> Vec<(usize, f64)> {
    let n = sig.len();
    let mut out: Vec<(usize, f64)> = find_peaks_cwt(sig, cwt, false)
        .into_iter()
        .map(|pk| {
            let r = ((pk.width / 2.0).ceil() as usize).max(2);
            let (a, b) = (pk.index.saturating_sub(r), (pk.index + r + 1).min(n));
            let at = (a..b).max_by(|&x, &y| sig[x].total_cmp(&sig[y]).then(y.cmp(&x))).unwrap_or(pk.index);
            (at, pk.width)
        })
        .collect();
    out.sort_unstable_by_key(|c| c.0);
    out.dedup_by_key(|c| c.0);
    out
}

/// The lines of the level `p.level`, ordered by orientation then offset.
pub fn select_lines(lines: &[Line], p: &LineParams) -> Vec<Line> {
    let f = match p.level {
        Level::Coarse => &p.coarse,
        Level::Fine => &p.fine,
    };
    let strongest = |o: usize| lines.iter().filter(|l| l.orientation == o).map(|l| l.importance).fold(0.0, f64::max);
    let mut out: Vec<Line> = lines
        .iter()
        .filter(|l| {
            l.importance >= f.min_importance_m
                && l.importance >= f.min_relative * strongest(l.orientation)
                && l.width <= f.max_width_px
        })
        .copied()
        .collect();
    out.sort_by(|a, b| a.orientation.cmp(&b.orientation).then(a.rho.total_cmp(&b.rho)));
    out
}
