//! A Gaussian mixture fitted by expectation–maximisation to a periodic histogram.
//!
//! Paper C II-B uses the mixture as an aggressive low-pass filter of the orientation
//! histogram: noise next to a strong peak merges into it, a stand-alone peak survives.

/// One component: weight, mean and standard deviation, in bin units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    pub weight: f64,
    pub mean: f64,
    pub sigma: f64,
}

/// Fits `k` components to `hist` (one period of a cycle of `hist.len()` bins), starting from
/// evenly spaced means so that the result is deterministic. Complexity O(iterations·k·bins).
pub fn fit_periodic(hist: &[f64], k: usize, iterations: usize, min_sigma: f64) -> Vec<Component> {
    let n = hist.len() as f64;
    let total: f64 = hist.iter().sum();
    if total <= 0.0 || k == 0 || hist.is_empty() {
        return Vec::new();
    }
    let wrap = |d: f64| (d + n / 2.0).rem_euclid(n) - n / 2.0;
    let mut comps: Vec<Component> = (0..k)
        .map(|i| Component { weight: 1.0 / k as f64, mean: (i as f64 + 0.5) * n / k as f64, sigma: n / k as f64 / 2.0 })
        .collect();
    let mut resp = vec![0.0; k];
    for _ in 0..iterations {
        let mut acc = vec![(0.0f64, 0.0f64, 0.0f64); k]; // (Σ r h, Σ r h d, Σ r h d²)
        for (b, &h) in hist.iter().enumerate() {
            if h <= 0.0 {
                continue;
            }
            let x = b as f64 + 0.5;
            let mut sum = 0.0;
            for (j, c) in comps.iter().enumerate() {
                let d = wrap(x - c.mean);
                resp[j] = c.weight / c.sigma * (-0.5 * (d / c.sigma).powi(2)).exp();
                sum += resp[j];
            }
            if sum <= 0.0 {
                continue;
            }
            for (j, c) in comps.iter().enumerate() {
                let r = resp[j] / sum * h;
                let d = wrap(x - c.mean);
                acc[j].0 += r;
                acc[j].1 += r * d;
                acc[j].2 += r * d * d;
            }
        }
        let mut moved = 0.0f64;
        for (c, &(s0, s1, s2)) in comps.iter_mut().zip(&acc) {
            if s0 <= total * 1e-12 {
                c.weight = 0.0;
                continue;
            }
            let shift = s1 / s0;
            let var = (s2 / s0 - shift * shift).max(min_sigma * min_sigma);
            moved = moved.max(shift.abs());
            c.mean = (c.mean + shift).rem_euclid(n);
            c.sigma = var.sqrt();
            c.weight = s0 / total;
        }
        comps.retain(|c| c.weight > 0.0);
        if moved < 1e-6 {
            break;
        }
    }
    comps
}

/// The mixture's density at each bin centre, scaled to the histogram's total mass.
pub fn density(comps: &[Component], bins: usize, total: f64) -> Vec<f64> {
    let n = bins as f64;
    let norm = total / (2.0 * std::f64::consts::PI).sqrt();
    (0..bins)
        .map(|b| {
            let x = b as f64 + 0.5;
            comps
                .iter()
                .map(|c| {
                    // nearest images of the component on the cycle
                    let d = (x - c.mean + n / 2.0).rem_euclid(n) - n / 2.0;
                    [d - n, d, d + n].iter().map(|&e| (-0.5 * (e / c.sigma).powi(2)).exp()).sum::<f64>() * c.weight
                        / c.sigma
                })
                .sum::<f64>()
                * norm
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_two_modes_across_the_seam() {
        let n = 360;
        let hist: Vec<f64> = (0..n)
            .map(|b| {
                let x = b as f64 + 0.5;
                let d1 = ((x - 2.0 + 180.0_f64).rem_euclid(360.0)) - 180.0;
                let d2 = x - 180.0;
                100.0 * (-0.5 * (d1 / 3.0).powi(2)).exp() + 50.0 * (-0.5 * (d2 / 4.0).powi(2)).exp() + 0.1
            })
            .collect();
        let comps = fit_periodic(&hist, 12, 300, 0.75);
        let dens = density(&comps, n, hist.iter().sum());
        let argmax = (0..n).max_by(|&a, &b| dens[a].total_cmp(&dens[b])).unwrap();
        assert!(argmax <= 4 || argmax >= 358, "{argmax}");
        assert!(dens[180] > 10.0 * dens[90]);
    }
}
