//! Fitting one model to an aligned set (Paper A §2.2–2.3): the set projected onto its axis as
//! a sum of 1-D Gaussians (eq. 5), whose spectrum's dominant frequency gives the spacing d;
//! every landmark then gets its index along the line, and a regression of positions on
//! indices refines d and n (missing pillars in between keep their index); (x, y) maximises
//! the sum of the landmarks' densities at the model's points (eq. 7).

use super::{Landmark, RackModel};
use crate::grid::fold_half_turn as fold;
use std::f64::consts::PI;

/// The global constraints of §3.1, in the frame of the shared direction θ: `along` is the
/// position along θ, `across` the position across it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Constraints {
    /// The dominant spacing: indices are counted in it.
    pub d: f64,
    /// The dominant number of pillars: a model anchored on an initialisation line that
    /// shows fewer is extended to it.
    pub n: usize,
    /// Initialisation lines `along = a + b · across`, on which the lines' first pillars lie.
    pub init_lines: Vec<[f64; 2]>,
}

/// The most pillars missing in a row before a line is taken to end.
const MAX_MISSING: f64 = 3.0;

/// The spacing of positions along a line from the spectrum of their Gaussian sum (eq. 5–6).
pub(super) fn spacing(t: &[f64], sigma: &[f64]) -> Option<f64> {
    let (lo, hi) = t.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let span = hi - lo;
    if span <= 0.0 {
        return None;
    }
    let h = 0.01_f64.min(span / 256.0);
    let len = ((span + 1.0) / h).ceil() as usize;
    let n = (len * 8).next_power_of_two();
    let mut buf = vec![rustfft::num_complex::Complex::new(0.0, 0.0); n];
    for (&tj, &sj) in t.iter().zip(sigma) {
        let s = sj.max(h);
        // a Gaussian is nothing beyond 6σ; summing it only there keeps this linear in the span
        let (k0, k1) = (
            ((tj - 6.0 * s - lo + 0.5) / h).floor().max(0.0) as usize,
            ((tj + 6.0 * s - lo + 0.5) / h).ceil() as usize,
        );
        for (k, b) in buf.iter_mut().enumerate().take(len.min(k1 + 1)).skip(k0) {
            let x = lo - 0.5 + k as f64 * h;
            b.re += (-(x - tj).powi(2) / (2.0 * s * s)).exp() / (s * (2.0 * PI).sqrt());
        }
    }
    // a plan computes its twiddle factors (n sines and cosines): planned once per size and
    // thread, not once per line, it was two thirds of a 3 000-pillar map's time
    thread_local! {
        static PLANNER: std::cell::RefCell<rustfft::FftPlanner<f64>> = std::cell::RefCell::new(rustfft::FftPlanner::new());
    }
    PLANNER.with(|p| p.borrow_mut().plan_fft_forward(n)).process(&mut buf);
    // the peak of the squared magnitudes is the peak of the magnitudes, without n/2 roots
    let power: Vec<f64> = buf[..n / 2].iter().map(|c| c.norm_sqr()).collect();
    // below one cycle over the span is the envelope, not the spacing
    let k_min = ((n as f64 * h / span).ceil() as usize + 1).max(2);
    let k0 = (k_min..power.len() - 1).max_by(|&a, &b| power[a].total_cmp(&power[b]))?;
    let (a, b, c) = (buf[k0 - 1].norm(), buf[k0].norm(), buf[k0 + 1].norm());
    let shift = if a - 2.0 * b + c != 0.0 { 0.5 * (a - c) / (a - 2.0 * b + c) } else { 0.0 };
    Some(n as f64 * h / (k0 as f64 + shift))
}

/// A landmark in the line's frame.
#[derive(Debug, Clone, Copy)]
struct Projected {
    along: f64,
    across: f64,
    sd_along: f64,
    index: usize,
}

/// Splits landmarks sorted along the line into runs on one grid of spacing `d`: a landmark
/// that falls between the grid's points while the next one is on it is dropped (a pillar of
/// a crossing line); a gap off the grid, or longer than `MAX_MISSING` pillars, ends a run (a
/// cross aisle between two racks on one line).
fn runs(pts: &[Projected], d: f64) -> Vec<Vec<Projected>> {
    let on_grid = |a: &Projected, b: &Projected| on_grid(a, b, d);
    let mut out: Vec<Vec<Projected>> = Vec::new();
    let mut k = 0;
    while k < pts.len() {
        let Some(run) = out.last_mut().filter(|r| on_grid(r.last().expect("runs are not empty"), &pts[k])) else {
            let last = out.last().and_then(|r| r.last());
            // an intruder: off the grid of the run, which goes on at the next landmark
            if let (Some(l), Some(next)) = (last, pts.get(k + 1)) {
                if on_grid(l, next) {
                    k += 1;
                    continue;
                }
            }
            out.push(vec![pts[k]]);
            k += 1;
            continue;
        };
        run.push(pts[k]);
        k += 1;
    }
    out
}

/// Whether the gap from `a` to `b` is a whole number of spacings `d`, at most `MAX_MISSING`
/// pillars missing in it.
fn on_grid(a: &Projected, b: &Projected, d: f64) -> bool {
    let k = ((b.along - a.along) / d).round();
    // 4σ of the gap: at 3σ, noise alone cuts one gap in 370, a 44-pillar line one time in nine
    let tol = (4.0 * a.sd_along.hypot(b.sd_along)).max(0.05 * d).min(d / 4.0);
    (1.0..=MAX_MISSING + 1.0).contains(&k) && (b.along - a.along - k * d).abs() <= tol
}

/// The spectrum's peak may be a harmonic of the spacing (a stray pillar, or two racks on one
/// line out of phase, put energy there): the largest multiple of `d` that most consecutive
/// gaps are whole numbers of.
fn fundamental(pts: &[Projected], d: f64) -> f64 {
    let share = |m: f64| pts.windows(2).filter(|w| on_grid(&w[0], &w[1], m)).count() as f64 / (pts.len() - 1) as f64;
    (1..=4).rev().map(|k| k as f64 * d).find(|&m| share(m) >= 0.6).unwrap_or(d)
}

/// Fits models to an aligned set whose line has the normal angle `normal`: one model per row
/// across and run of landmarks on one grid (§2.2–2.3), under the global constraints when
/// there are some.
pub(super) fn fit(lms: &[Landmark], set: &[usize], normal: f64, c: Option<&Constraints>) -> Vec<RackModel> {
    let theta = fold(normal + PI / 2.0);
    let (s, co) = theta.sin_cos();
    let (u, v) = ([co, s], [-s, co]);
    let mut pts: Vec<Projected> = set
        .iter()
        .map(|&i| {
            let l = &lms[i];
            Projected { along: l.x * u[0] + l.y * u[1], across: l.x * v[0] + l.y * v[1], sd_along: l.sd(u), index: i }
        })
        .collect();
    // rows across the line: two rows of back-to-back racks 0.3 m apart can fall in one set
    pts.sort_by(|a, b| a.across.total_cmp(&b.across).then(a.index.cmp(&b.index)));
    if pts.is_empty() {
        return Vec::new();
    }
    let mut sds: Vec<f64> = pts.iter().map(|p| lms[p.index].sd(v)).collect();
    let mid = sds.len() / 2;
    let sd = *sds.select_nth_unstable_by(mid, f64::total_cmp).1;
    rows(pts, sd)
        .into_iter()
        .filter_map(|mut row| {
            // a pillar of a crossing line that happens to lie near this one is not of it: off
            // the row by more than four standard deviations (three dropped one pillar in 400
            // of Gaussian noise)
            let middle = row[row.len() / 2].across;
            row.retain(|p| (p.across - middle).abs() <= 4.0 * lms[p.index].sd(v).max(0.02));
            (row.len() >= 3).then_some(row)
        })
        .flat_map(|row| fit_row(lms, row, theta, c))
        .collect()
}

/// Landmarks sorted across the line, split into rows: at the split that best separates two
/// groups of three or more (the largest between-group variance), when their means lie
/// farther apart than three standard deviations of the difference of two landmarks (`sd`
/// each), and again within each group. One row of noisy pillars splits at its middle, its
/// halves' means about 1.6 standard deviations apart.
fn rows(pts: Vec<Projected>, sd: f64) -> Vec<Vec<Projected>> {
    let n = pts.len();
    if n < 6 {
        return vec![pts];
    }
    let mut prefix = vec![0.0; n + 1];
    for (k, p) in pts.iter().enumerate() {
        prefix[k + 1] = prefix[k] + p.across;
    }
    let means = |k: usize| (prefix[k] / k as f64, (prefix[n] - prefix[k]) / (n - k) as f64);
    let best = (3..=n - 3).max_by(|&a, &b| {
        let between = |k: usize| {
            let (ma, mb) = means(k);
            (k * (n - k)) as f64 * (mb - ma).powi(2)
        };
        between(a).total_cmp(&between(b)).then(b.cmp(&a))
    });
    match best {
        Some(k)
            if {
                let (ma, mb) = means(k);
                mb - ma > 3.0 * std::f64::consts::SQRT_2 * sd
            } =>
        {
            let mut pts = pts;
            let upper = pts.split_off(k);
            let mut out = rows(pts, sd);
            out.extend(rows(upper, sd));
            out
        }
        _ => vec![pts],
    }
}

/// [`fit`] of one row of landmarks across the line.
fn fit_row(lms: &[Landmark], mut pts: Vec<Projected>, theta: f64, c: Option<&Constraints>) -> Vec<RackModel> {
    pts.sort_by(|a, b| a.along.total_cmp(&b.along));
    let t: Vec<f64> = pts.iter().map(|p| p.along).collect();
    let sig: Vec<f64> = pts.iter().map(|p| p.sd_along).collect();
    let Some(d0) = c.map(|c| c.d).or_else(|| spacing(&t, &sig).map(|d| fundamental(&pts, d))) else {
        return Vec::new();
    };
    runs(&pts, d0).into_iter().filter(|r| r.len() >= 3).filter_map(|run| fit_run(lms, &run, d0, theta, c)).collect()
}

/// One model from a run of landmarks on one grid of spacing about `d0`.
fn fit_run(lms: &[Landmark], run: &[Projected], d0: f64, theta: f64, c: Option<&Constraints>) -> Option<RackModel> {
    let (s, co) = theta.sin_cos();
    let (u, v) = ([co, s], [-s, co]);
    let t0 = run[0].along;
    let idx: Vec<f64> = run.iter().map(|p| ((p.along - t0) / d0).round()).collect();
    let m = idx.len() as f64;
    let (mi, mt) = (idx.iter().sum::<f64>() / m, run.iter().map(|p| p.along).sum::<f64>() / m);
    let sxx: f64 = idx.iter().map(|k| (k - mi).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let d = idx.iter().zip(run).map(|(k, p)| (k - mi) * (p.along - mt)).sum::<f64>() / sxx;
    let mut a = mt - d * mi;
    let mut n = *idx.last()? as usize + 1;
    let offset = run.iter().map(|p| p.across).sum::<f64>() / m;
    if let Some(c) = c {
        // the initialisation line the run starts on, its first pillars perhaps missing
        let shift = c.init_lines.iter().filter_map(|l| {
            let k = (a - (l[0] + l[1] * offset)) / d;
            let r = k.round();
            (r >= 0.0 && (k - r).abs() <= 0.25 && n + r as usize <= c.n.max(n)).then_some(r as usize)
        });
        if let Some(k) = shift.min() {
            a -= k as f64 * d;
            n = (n + k).max(c.n);
        }
    }
    let start = optimise(lms, run, [a * u[0] + offset * v[0], a * u[1] + offset * v[1]], n, d, u);
    let mut landmarks: Vec<usize> = run.iter().map(|p| p.index).collect();
    landmarks.sort_unstable();
    Some(RackModel { n, d, x: start[0], y: start[1], theta_rad: theta, landmarks })
}

/// Eq. 7 by fixed-point iteration from `start`: the weighted mean of (landmark − model
/// offset), each pair weighted by the landmark's density at the model point, in the
/// landmark's metric.
fn optimise(lms: &[Landmark], run: &[Projected], mut start: [f64; 2], n: usize, d: f64, u: [f64; 2]) -> [f64; 2] {
    for _ in 0..20 {
        let (mut acc, mut info) = ([0.0; 2], [[0.0; 2]; 2]);
        for p in run {
            let l = &lms[p.index];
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
    start
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_of_a_regular_row() {
        let t: Vec<f64> = (0..12).map(|k| 1.0 + 2.5 * k as f64).collect();
        let d = spacing(&t, &[0.05; 12]).unwrap();
        assert!((d - 2.5).abs() < 0.05, "{d}");
    }

    #[test]
    fn back_to_back_rows_in_one_set_give_a_model_each() {
        // two rows of 12 pillars 0.3 m apart with ±4 cm across: one set, two models
        let lm = |x: f64, y: f64| Landmark { x, y, cov_xx: 0.0009, cov_xy: 0.0, cov_yy: 0.0009 };
        let wobble = |k: usize| [0.04, -0.03, 0.0, 0.02, -0.04, 0.01][k % 6];
        let mut lms: Vec<Landmark> = (0..12).map(|k| lm(wobble(k), 2.7 * k as f64)).collect();
        lms.extend((0..12).map(|k| lm(0.3 + wobble(k + 3), 2.7 * k as f64)));
        let set: Vec<usize> = (0..lms.len()).collect();
        let models = fit(&lms, &set, 0.0, None);
        assert_eq!(models.len(), 2, "{models:?}");
        assert_eq!(models[0].landmarks, (0..12).collect::<Vec<_>>());
        assert_eq!(models[1].landmarks, (12..24).collect::<Vec<_>>());
        // one row alone stays one
        assert_eq!(fit(&lms, &set[..12], 0.0, None).len(), 1);
    }

    #[test]
    fn long_noisy_lines_stay_one_model_each() {
        // twelve lines of 60 pillars 2.2 m apart with Gaussian noise of 4 cm (fixed draws):
        // 59 gaps each, of which noise alone puts one past 3σ one time in six
        let mut state = 0x2545_F491_4F6C_DD1D_u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut gauss = || (-2.0 * uniform().max(1e-300).ln()).sqrt() * (2.0 * PI * uniform()).cos() * 0.04;
        for _ in 0..12 {
            let lms: Vec<Landmark> = (0..60)
                .map(|k| Landmark {
                    x: gauss(),
                    y: 2.2 * k as f64 + gauss(),
                    cov_xx: 0.0016,
                    cov_xy: 0.0,
                    cov_yy: 0.0016,
                })
                .collect();
            let set: Vec<usize> = (0..lms.len()).collect();
            let models = fit(&lms, &set, 0.0, None);
            assert_eq!(models.iter().map(|m| m.landmarks.len()).collect::<Vec<_>>(), [60], "{models:?}");
        }
    }

    #[test]
    fn a_cross_aisle_splits_a_line_and_an_intruder_is_dropped() {
        let lm = |y: f64| Landmark { x: 0.0, y, cov_xx: 0.0025, cov_xy: 0.0, cov_yy: 0.0025 };
        // two racks of 6 pillars 2.7 m apart on x = 0, a 3.5 m cross aisle between them (off
        // the grid by 11σ of a gap), and a stray pillar between two of the first rack's
        let mut lms: Vec<Landmark> = (0..6).map(|k| lm(2.7 * k as f64)).collect();
        lms.extend((0..6).map(|k| lm(13.5 + 3.5 + 2.7 * k as f64)));
        lms.push(lm(4.0));
        let set: Vec<usize> = (0..lms.len()).collect();
        let models = fit(&lms, &set, 0.0, None);
        assert_eq!(models.len(), 2, "{models:?}");
        for m in &models {
            assert_eq!((m.n, m.landmarks.len()), (6, 6));
            assert!((m.d - 2.7).abs() < 1e-6);
        }
        assert!(models.iter().all(|m| !m.landmarks.contains(&12)));
    }
}
