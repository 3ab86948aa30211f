//! Global constraints on the models (Paper A §3.1): in a structured warehouse the lines along
//! the corridors share their spacing d and length n, and their first pillars lie on a line.
//! The modes of the free fits' d and n and the initialisation lines through their starts are
//! posed on a second fit.

use super::fit::Constraints;
use super::RackModel;
use std::collections::BTreeMap;

/// Width of a bin of the spacings' histogram, metres.
const SPACING_BIN_M: f64 = 0.02;

/// The constraints from freely fitted models sharing one direction, or `None` with fewer
/// than three models (no mode to speak of).
pub(super) fn constraints(free: &[RackModel]) -> Option<Constraints> {
    if free.len() < 3 {
        return None;
    }
    let mut bins: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
    for m in free {
        bins.entry((m.d / SPACING_BIN_M).round() as i64).or_default().push(m.d);
    }
    let count = |b: i64| bins.get(&b).map_or(0, Vec::len);
    // the bin with its neighbours holding the most spacings, and the median of those
    let mode = *bins.keys().max_by_key(|&&b| (count(b - 1) + count(b) + count(b + 1), std::cmp::Reverse(b)))?;
    let mut near: Vec<f64> = (mode - 1..=mode + 1).filter_map(|b| bins.get(&b)).flatten().copied().collect();
    near.sort_by(f64::total_cmp);
    let d = near[near.len() / 2];
    let mut lengths: BTreeMap<usize, usize> = BTreeMap::new();
    for m in free {
        *lengths.entry(m.n).or_default() += 1;
    }
    let n = lengths.iter().max_by_key(|&(n, c)| (*c, *n)).map(|(n, _)| *n)?;
    Some(Constraints { d, n, init_lines: init_lines(free, d) })
}

/// Initialisation lines `along = a + b · across` by linear regression of the models' starts
/// (§3.1, Fig. 7c): the starts sorted along the direction fall into groups (racks beyond a
/// cross aisle start on a line of their own), each of three or more gets a line; the start
/// farthest from it, while farther than d/4 (a line whose first pillar is missing), is left
/// out and the line refitted.
fn init_lines(free: &[RackModel], d: f64) -> Vec<[f64; 2]> {
    let (s, c) = free[0].theta_rad.sin_cos();
    let mut starts: Vec<[f64; 2]> = free.iter().map(|m| [m.x * c + m.y * s, -m.x * s + m.y * c]).collect();
    starts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut groups: Vec<Vec<[f64; 2]>> = Vec::new();
    for p in starts {
        match groups.last_mut() {
            Some(g) if p[0] - g.last().expect("groups are not empty")[0] <= 1.5 * d => g.push(p),
            _ => groups.push(vec![p]),
        }
    }
    groups
        .into_iter()
        .filter_map(|mut g| loop {
            let line = regression(&g)?;
            let residual = |p: &[f64; 2]| (p[0] - line[0] - line[1] * p[1]).abs();
            let (worst, r) = g.iter().enumerate().map(|(k, p)| (k, residual(p))).max_by(|a, b| a.1.total_cmp(&b.1))?;
            if r <= d / 4.0 {
                return Some(line);
            }
            g.remove(worst);
        })
        .collect()
}

/// Least squares `along = a + b · across` through three or more points spread across.
fn regression(pts: &[[f64; 2]]) -> Option<[f64; 2]> {
    if pts.len() < 3 {
        return None;
    }
    let m = pts.len() as f64;
    let (ms, mt) = (pts.iter().map(|p| p[1]).sum::<f64>() / m, pts.iter().map(|p| p[0]).sum::<f64>() / m);
    let sxx: f64 = pts.iter().map(|p| (p[1] - ms).powi(2)).sum();
    if sxx <= 1e-9 {
        return None;
    }
    let b = pts.iter().map(|p| (p[1] - ms) * (p[0] - mt)).sum::<f64>() / sxx;
    Some([mt - b * ms, b])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(n: usize, d: f64, x: f64, y: f64) -> RackModel {
        RackModel { n, d, x, y, theta_rad: 0.0, landmarks: vec![] }
    }

    #[test]
    fn modes_and_an_initialisation_line() {
        // five lines along x, starting on x = 0.1 y + 1; one has lost its first pillar and
        // one its spacing
        let free = vec![
            m(10, 2.70, 1.0, 0.0),
            m(9, 2.71, 3.9, 3.0),
            m(10, 2.69, 1.6, 6.0),
            m(10, 5.4, 1.9, 9.0),
            m(10, 2.7, 2.2, 12.0),
        ];
        let c = constraints(&free).unwrap();
        assert_eq!(c.n, 10);
        assert!((c.d - 2.70).abs() < 0.011, "{}", c.d);
        assert_eq!(c.init_lines.len(), 1);
        let [a, b] = c.init_lines[0];
        assert!((a - 1.0).abs() < 1e-9 && (b - 0.1).abs() < 1e-9, "{a} {b}");
    }
}
