//! Polygonal buildings: a regular N-gon hall with a concentric inner ring of walls, whose
//! N sides give N dominant orientations when N is odd (five for a pentagon) — a test that
//! orientation detection never assumes two perpendicular directions.

use super::scene::{Scene, Survey};
use super::{label, GroundTruth, Hall, SynthMap};
use crate::grid::fold_half_turn;

/// A regular polygonal building; lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct PolygonParams {
    pub sides: usize,
    pub radius_m: f64,
    pub resolution: f64,
    pub rotation_deg: f64,
    pub wall_thickness: f64,
    pub survey: Survey,
}

impl Default for PolygonParams {
    fn default() -> Self {
        Self {
            sides: 5,
            radius_m: 18.0,
            resolution: 0.05,
            rotation_deg: 0.0,
            wall_thickness: 0.3,
            survey: Survey::Ideal,
        }
    }
}

/// A polygonal building.
pub fn polygon_building(p: &PolygonParams, seed: u64) -> SynthMap {
    let n = p.sides.max(3);
    let step = 2.0 * std::f64::consts::PI / n as f64;
    let a0 = std::f64::consts::FRAC_PI_2 + p.rotation_deg.to_radians();
    let vertex = |k: usize, r: f64| {
        let a = a0 + step * k as f64;
        [r * a.cos(), r * a.sin()]
    };
    let thick = p.wall_thickness / (step / 2.0).cos();
    let (ro, ri) = (p.radius_m, p.radius_m * 0.55);
    let mut s = Scene::default();
    let outer: Vec<[f64; 2]> = (0..n).map(|k| vertex(k, ro)).collect();
    let inner: Vec<[f64; 2]> = (0..n).map(|k| vertex(k, ri)).collect();
    s.interiors.push(outer.clone());
    s.labels.push((label::CORRIDOR, outer.clone()));
    s.labels.push((label::OFFICE, inner.clone()));
    let lerp = |a: [f64; 2], b: [f64; 2], t: f64| [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
    let mut orientations = Vec::new();
    for k in 0..n {
        let k1 = (k + 1) % n;
        let band = |r: f64, t0: f64, t1: f64| {
            let (a, b, c, d) = (vertex(k, r), vertex(k1, r), vertex(k1, r - thick), vertex(k, r - thick));
            vec![lerp(a, b, t0), lerp(a, b, t1), lerp(d, c, t1), lerp(d, c, t0)]
        };
        s.solids.push(band(ro, 0.0, 1.0));
        s.labels.push((label::STRUCTURE, band(ro, 0.0, 1.0)));
        // the inner ring has a door in the middle of every side
        let side = 2.0 * ri * (step / 2.0).sin();
        let g = 0.6 / side;
        for (t0, t1) in [(0.0, 0.5 - g), (0.5 + g, 1.0)] {
            s.solids.push(band(ri, t0, t1));
            s.labels.push((label::STRUCTURE, band(ri, t0, t1)));
        }
        let (a, b) = (outer[k], outer[k1]);
        let dir = fold_half_turn((b[1] - a[1]).atan2(b[0] - a[0])).to_degrees();
        if orientations.iter().all(|o: &f64| ((o - dir + 90.0).rem_euclid(180.0) - 90.0).abs() > 0.5) {
            orientations.push(dir);
        }
    }
    orientations.sort_by(f64::total_cmp);
    let ring: Vec<[f64; 2]> = (0..=n).map(|k| vertex(k % n, (ro + ri) / 2.0)).collect();
    s.paths.push(ring);
    for k in 0..n {
        let mid = lerp(vertex(k, (ro + ri) / 2.0), vertex((k + 1) % n, (ro + ri) / 2.0), 0.5);
        s.paths.push(vec![mid, [0.0, 0.0]]);
    }
    let mut truth = GroundTruth { kind: "polygon".into(), seed, ..GroundTruth::default() };
    truth.halls.push(Hall { polygon: outer, rotation_deg: p.rotation_deg, orientations_deg: orientations });
    for (v, name) in label::NAMES.iter().enumerate() {
        truth.labels.insert(v as u8, name);
    }
    let (grid, labels) = s.survey(p.resolution, &p.survey, seed);
    SynthMap { grid, labels, truth, pillars: Vec::new(), paths: s.paths }
}
