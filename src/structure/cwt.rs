//! Peak detection by continuous wavelet transform with a Ricker wavelet (Du, Kibbe and Lin
//! 2006, "Improved peak detection in mass spectrum by incorporating continuous wavelet
//! transform-based pattern matching"), following the steps of SciPy's `find_peaks_cwt`:
//! CWT over a range of widths, ridge lines of local maxima from coarse to fine scales, and
//! ridges kept by length and signal-to-noise ratio.

use serde::{Deserialize, Serialize};

/// Parameters of the CWT peak detector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CwtPeakParams {
    /// Smallest wavelet width (σ of the Ricker wavelet), in samples.
    pub min_width: f64,
    /// Largest wavelet width, in samples.
    pub max_width: f64,
    /// Number of widths between the two, spaced geometrically: fine scales get as many rows
    /// as coarse ones, so the ridge of a narrow peak beside another is long enough to keep.
    pub num_widths: usize,
    /// Minimum ratio of a ridge's CWT coefficient to the local noise.
    pub min_snr: f64,
    /// Percentile of the magnitudes of the finest-scale coefficients taken as the local
    /// noise (never below a thousandth of the largest coefficient).
    pub noise_percentile: f64,
    /// Window (in samples) for the noise estimate; 0 means a twentieth of the signal.
    pub noise_window: usize,
}

impl Default for CwtPeakParams {
    fn default() -> Self {
        Self { min_width: 1.0, max_width: 20.0, num_widths: 20, min_snr: 1.0, noise_percentile: 10.0, noise_window: 0 }
    }
}

impl CwtPeakParams {
    fn widths(&self) -> Vec<f64> {
        let n = self.num_widths.max(1);
        if n == 1 || self.max_width <= self.min_width {
            return vec![self.min_width];
        }
        let ratio = (self.max_width / self.min_width).powf(1.0 / (n - 1) as f64);
        (0..n).map(|i| self.min_width * ratio.powi(i as i32)).collect()
    }
}

/// A detected peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CwtPeak {
    /// Sample index of the peak at the finest scale of its ridge.
    pub index: usize,
    /// Width at which the ridge's CWT coefficient is largest.
    pub width: f64,
    /// That largest coefficient.
    pub strength: f64,
    /// Ratio of the ridge's finest-scale coefficient to the local noise.
    pub snr: f64,
}

/// The Ricker ("Mexican hat") wavelet of width `a` sampled at `points` points.
fn ricker(points: usize, a: f64) -> Vec<f64> {
    let amp = 2.0 / ((3.0 * a).sqrt() * std::f64::consts::PI.powf(0.25));
    let wsq = a * a;
    let mid = (points as f64 - 1.0) / 2.0;
    (0..points)
        .map(|i| {
            let x = i as f64 - mid;
            let xsq = x * x;
            amp * (1.0 - xsq / wsq) * (-xsq / (2.0 * wsq)).exp()
        })
        .collect()
}

/// Convolution of `data` with `kernel`, same length as `data` (zero padding), or with the
/// signal repeated periodically when `periodic`.
fn convolve_same(data: &[f64], kernel: &[f64], periodic: bool) -> Vec<f64> {
    let n = data.len() as isize;
    let k = kernel.len() as isize;
    let half = (k - 1) / 2;
    (0..n)
        .map(|i| {
            let mut s = 0.0;
            for (j, &kv) in kernel.iter().enumerate() {
                let idx = i + half - j as isize;
                let v = if periodic {
                    data[idx.rem_euclid(n) as usize]
                } else if (0..n).contains(&idx) {
                    data[idx as usize]
                } else {
                    continue;
                };
                s += v * kv;
            }
            s
        })
        .collect()
}

/// Finds the peaks of `signal`; `periodic` treats the signal as one period of a cycle.
///
/// Complexity O(N · Σ widths) for the transform plus O(N · window) for the noise floor.
///
/// ```
/// use semmap::structure::{find_peaks_cwt, CwtPeakParams};
/// let signal: Vec<f64> = (0..200)
///     .map(|i| {
///         let (a, b) = ((i as f64 - 60.0) / 3.0, (i as f64 - 140.0) / 5.0);
///         (-a * a).exp() + 0.5 * (-b * b).exp()
///     })
///     .collect();
/// let peaks = find_peaks_cwt(&signal, &CwtPeakParams::default(), false);
/// let at: Vec<usize> = peaks.iter().map(|p| p.index).collect();
/// assert_eq!(at, vec![60, 140]);
/// ```
pub fn find_peaks_cwt(signal: &[f64], p: &CwtPeakParams, periodic: bool) -> Vec<CwtPeak> {
    let n = signal.len();
    if n < 3 {
        return Vec::new();
    }
    let widths = p.widths();
    let cwt: Vec<Vec<f64>> = widths
        .iter()
        .map(|&w| {
            // an odd length keeps the wavelet centred on a sample, so peaks do not shift
            let len = ((10.0 * w) as usize).clamp(1, n) | 1;
            convolve_same(signal, &ricker(len, w), periodic)
        })
        .collect();
    let maxima: Vec<Vec<usize>> = cwt.iter().map(|row| local_maxima(row, periodic)).collect();
    // Ridge lines, from the coarsest scale that has maxima down to the finest.
    let Some(start) = (0..widths.len()).rev().find(|&r| !maxima[r].is_empty()) else {
        return Vec::new();
    };
    let closed = ridges(&maxima, &widths, start, periodic, n);
    // Noise floor: a low percentile of the finest-scale coefficients around each sample.
    let window = if p.noise_window > 0 { p.noise_window } else { n.div_ceil(20) };
    let (half, odd) = (window / 2, window % 2);
    let row0 = &cwt[0];
    // a floor on the noise keeps numerical ripples in flat stretches from passing as peaks
    let floor = 1e-3 * row0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let noise_at = |i: usize| -> f64 {
        let (a, b) = (i.saturating_sub(half), (i + half + odd).min(n));
        let mut v: Vec<f64> = row0[a..b].iter().map(|x| x.abs()).collect();
        percentile(&mut v, p.noise_percentile).max(floor)
    };
    let min_length = (widths.len() as f64 / 4.0).ceil() as usize;
    let mut peaks: Vec<CwtPeak> = closed
        .into_iter()
        .filter(|r| r.rows.len() >= min_length)
        .filter_map(|r| {
            // the finest-scale point of the ridge
            let k = (0..r.rows.len()).min_by_key(|&k| r.rows[k]).expect("non-empty ridge");
            let (row, col) = (r.rows[k], r.cols[k]);
            let noise = noise_at(col);
            let snr = if noise > 0.0 { cwt[row][col] / noise } else { 0.0 };
            if snr < p.min_snr {
                return None;
            }
            let best = (0..r.rows.len())
                .max_by(|&a, &b| cwt[r.rows[a]][r.cols[a]].total_cmp(&cwt[r.rows[b]][r.cols[b]]))
                .expect("non-empty ridge");
            Some(CwtPeak { index: col, width: widths[r.rows[best]], strength: cwt[r.rows[best]][r.cols[best]], snr })
        })
        .collect();
    peaks.sort_by_key(|p| p.index);
    peaks.dedup_by_key(|p| p.index);
    peaks
}

/// The samples of `row` above both neighbours (around the ends where `periodic`).
fn local_maxima(row: &[f64], periodic: bool) -> Vec<usize> {
    let n = row.len();
    let is_max = |c: usize| -> bool {
        let (l, r) = if periodic {
            (row[(c + n - 1) % n], row[(c + 1) % n])
        } else {
            if c == 0 || c + 1 == n {
                return false;
            }
            (row[c - 1], row[c + 1])
        };
        row[c] > l && row[c] > r
    };
    (0..n).filter(|&c| is_max(c)).collect()
}

/// A ridge line: the rows (scales) and columns of the maxima it joins, and how many rows it
/// has gone without one.
struct Ridge {
    rows: Vec<usize>,
    cols: Vec<usize>,
    gap: usize,
}

/// The ridge lines through the maxima of each row of a signal `n` samples long, from row
/// `start` down to the finest.
fn ridges(maxima: &[Vec<usize>], widths: &[f64], start: usize, periodic: bool, n: usize) -> Vec<Ridge> {
    let dist = |a: usize, b: usize| -> usize {
        let d = a.abs_diff(b);
        if periodic {
            d.min(n - d)
        } else {
            d
        }
    };
    let gap_thresh = widths[0].ceil() as usize;
    let mut open: Vec<Ridge> =
        maxima[start].iter().map(|&c| Ridge { rows: vec![start], cols: vec![c], gap: 0 }).collect();
    let mut closed: Vec<Ridge> = Vec::new();
    for row in (0..start).rev() {
        // SciPy's widths/4, but at least one sample: at fine scales a peak's maximum moves by
        // a sample from one width to the next, which would otherwise cut its ridge apart
        let max_distance = (widths[row] / 4.0).max(1.0);
        for r in &mut open {
            r.gap += 1;
        }
        let prev: Vec<usize> = open.iter().map(|r| *r.cols.last().expect("ridge")).collect();
        for &c in &maxima[row] {
            let closest = prev.iter().enumerate().min_by_key(|(_, &pc)| dist(c, pc));
            match closest {
                Some((i, &pc)) if dist(c, pc) as f64 <= max_distance => {
                    open[i].rows.push(row);
                    open[i].cols.push(c);
                    open[i].gap = 0;
                }
                _ => open.push(Ridge { rows: vec![row], cols: vec![c], gap: 0 }),
            }
        }
        let mut i = open.len();
        while i > 0 {
            i -= 1;
            if open[i].gap > gap_thresh {
                closed.push(open.remove(i));
            }
        }
    }
    closed.extend(open);
    closed
}

/// Linear-interpolation percentile (NumPy's default), in place.
fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let pos = (q / 100.0).clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gauss(n: usize, centres: &[(f64, f64, f64)]) -> Vec<f64> {
        (0..n)
            .map(|i| {
                centres
                    .iter()
                    .map(|&(c, s, a)| {
                        let z = (i as f64 - c) / s;
                        a * (-0.5 * z * z).exp()
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn finds_separated_peaks_and_ignores_flat() {
        let s = gauss(500, &[(100.0, 2.0, 1.0), (250.0, 4.0, 2.0), (400.0, 1.0, 0.5)]);
        let at: Vec<usize> = find_peaks_cwt(&s, &CwtPeakParams::default(), false).iter().map(|p| p.index).collect();
        assert_eq!(at, vec![100, 250, 400]);
        assert!(find_peaks_cwt(&[0.0; 100], &CwtPeakParams::default(), false).is_empty());
        // a constant cycle has no peak (without a cycle, zero padding makes it a plateau)
        assert!(find_peaks_cwt(&[1.0; 100], &CwtPeakParams::default(), true).is_empty());
    }

    #[test]
    fn periodic_peak_across_the_seam() {
        let n = 360;
        let s: Vec<f64> = (0..n)
            .map(|i| {
                let d = (i as f64 - 1.0).abs().min(n as f64 - (i as f64 - 1.0).abs());
                (-0.5 * (d / 3.0).powi(2)).exp()
            })
            .collect();
        let p = CwtPeakParams { max_width: 8.0, num_widths: 8, ..Default::default() };
        let at: Vec<usize> = find_peaks_cwt(&s, &p, true).iter().map(|p| p.index).collect();
        assert_eq!(at, vec![1]);
    }

    #[test]
    fn wider_peak_has_wider_width() {
        let s = gauss(400, &[(100.0, 1.5, 1.0), (300.0, 8.0, 1.0)]);
        let peaks = find_peaks_cwt(&s, &CwtPeakParams::default(), false);
        assert_eq!(peaks.len(), 2);
        assert!(peaks[1].width > peaks[0].width, "{peaks:?}");
    }
}
