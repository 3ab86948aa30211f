//! Synthetic offices: a building with a main corridor and a cross corridor, rooms along them
//! with doors, and furniture as a scanner at knee height sees it (cabinets solid, desks as
//! four legs).

use super::scene::{place, rect, Scene, Survey};
use super::{label, GroundTruth, Hall, Junction, Polygon, SynthMap};
use crate::grid::fold_half_turn;
use rand::{Rng, SeedableRng};

/// The layout of a synthetic office; lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct OfficeParams {
    pub width_m: f64,
    pub length_m: f64,
    pub resolution: f64,
    pub rotation_deg: f64,
    pub corridor_width: f64,
    pub room_min_width: f64,
    pub room_max_width: f64,
    pub door_width: f64,
    pub wall_thickness: f64,
    pub survey: Survey,
}

impl Default for OfficeParams {
    fn default() -> Self {
        Self {
            width_m: 40.0,
            length_m: 24.0,
            resolution: 0.05,
            rotation_deg: 0.0,
            corridor_width: 2.0,
            room_min_width: 3.0,
            room_max_width: 5.0,
            door_width: 0.9,
            wall_thickness: 0.15,
            survey: Survey::Lidar(Default::default()),
        }
    }
}

/// Splits [lo, hi] into room widths between `min` and `max`.
fn split(lo: f64, hi: f64, min: f64, max: f64, rng: &mut impl Rng) -> Vec<f64> {
    let mut cuts = vec![lo];
    let mut x = lo;
    while hi - x > max {
        let step = rng.gen_range(min..max);
        if hi - (x + step) < min {
            break;
        }
        x += step;
        cuts.push(x);
    }
    cuts.push(hi);
    cuts
}

/// A synthetic office for a seed.
pub fn office(p: &OfficeParams, seed: u64) -> SynthMap {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let (w, l, t, ti, cw) = (p.width_m, p.length_m, 0.25, p.wall_thickness, p.corridor_width);
    let mut s = Scene::default();
    let mut truth = GroundTruth { kind: "office".into(), seed, ..GroundTruth::default() };
    s.interiors.push(rect(t, t, w - t, l - t));
    s.labels.push((label::CORRIDOR, rect(t, t, w - t, l - t)));
    for wall in [rect(0.0, 0.0, w, t), rect(0.0, l - t, w, l), rect(0.0, t, t, l - t), rect(w - t, t, w, l - t)] {
        s.solids.push(wall.clone());
        s.labels.push((label::STRUCTURE, wall));
    }
    let (cy0, cy1) = (l / 2.0 - cw / 2.0, l / 2.0 + cw / 2.0);
    let (cx0, cx1) = (w / 2.0 - cw / 2.0, w / 2.0 + cw / 2.0);
    s.labels.push((label::JUNCTION, rect(cx0, cy0, cx1, cy1)));
    truth.junctions.push(Junction { polygon: rect(cx0, cy0, cx1, cy1), kind: "X" });
    s.paths.push(vec![[t + 1.0, l / 2.0], [w - t - 1.0, l / 2.0]]);
    s.paths.push(vec![[w / 2.0, t + 1.0], [w / 2.0, l - t - 1.0]]);

    // quadrants: x range, y range, whether the main corridor lies above (rooms below it)
    let quads = [
        ((t, cx0 - ti), (t, cy0 - ti), true),
        ((cx1 + ti, w - t), (t, cy0 - ti), true),
        ((t, cx0 - ti), (cy1 + ti, l - t), false),
        ((cx1 + ti, w - t), (cy1 + ti, l - t), false),
    ];
    for &((x0, x1), (y0, y1), below) in &quads {
        // walls along the main corridor and the cross corridor
        let wall_y = if below { rect(x0, y1, x1 + ti, y1 + ti) } else { rect(x0, y0 - ti, x1 + ti, y0) };
        let cross_x = if x0 < w / 2.0 { rect(x1, y0, x1 + ti, y1) } else { rect(x0 - ti, y0, x0, y1) };
        let wall_y = if x0 < w / 2.0 { wall_y } else { rect(x0 - ti, wall_y[0][1], x1, wall_y[2][1]) };
        for wall in [wall_y, cross_x] {
            s.solids.push(wall.clone());
            s.labels.push((label::STRUCTURE, wall));
        }
        let cuts = split(x0, x1, p.room_min_width, p.room_max_width, &mut rng);
        for k in 0..cuts.len() - 1 {
            let (a, b) = (
                cuts[k] + if k > 0 { ti / 2.0 } else { 0.0 },
                cuts[k + 1] - if k + 2 < cuts.len() { ti / 2.0 } else { 0.0 },
            );
            if k > 0 {
                let part = rect(cuts[k] - ti / 2.0, y0, cuts[k] + ti / 2.0, y1);
                s.solids.push(part.clone());
                s.labels.push((label::STRUCTURE, part));
            }
            let room = rect(a, y0, b, y1);
            s.labels.push((label::OFFICE, room.clone()));
            truth.rooms.push(room);
            // a door onto the main corridor
            let dx = rng.gen_range(
                a + 0.4 + p.door_width / 2.0..(b - 0.4 - p.door_width / 2.0).max(a + 0.41 + p.door_width / 2.0),
            );
            let (wy0, wy1) = if below { (y1, y1 + ti) } else { (y0 - ti, y0) };
            s.clear.push(rect(dx - p.door_width / 2.0, wy0, dx + p.door_width / 2.0, wy1));
            s.labels.push((label::OFFICE, rect(dx - p.door_width / 2.0, wy0, dx + p.door_width / 2.0, wy1)));
            truth
                .doors
                .push([[dx - p.door_width / 2.0, (wy0 + wy1) / 2.0], [dx + p.door_width / 2.0, (wy0 + wy1) / 2.0]]);
            let centre = [(a + b) / 2.0, (y0 + y1) / 2.0];
            s.paths.push(vec![
                [dx, l / 2.0],
                [dx, (wy0 + wy1) / 2.0],
                centre,
                [a + 0.8, centre[1]],
                [b - 0.8, centre[1]],
            ]);
            furnish(&mut s, &mut rng, (a, b), (y0, y1), below);
        }
    }
    let c = [w / 2.0, l / 2.0];
    let a = p.rotation_deg.to_radians();
    let s = s.placed(c, a, [0.0, 0.0]);
    let f = |poly: &mut Polygon| poly.iter_mut().for_each(|q| *q = place(*q, c, a, [0.0, 0.0]));
    truth.rooms.iter_mut().for_each(f);
    truth.junctions.iter_mut().for_each(|j| f(&mut j.polygon));
    truth.doors.iter_mut().flatten().for_each(|q| *q = place(*q, c, a, [0.0, 0.0]));
    let fold = |x: f64| fold_half_turn(x.to_radians()).to_degrees();
    let mut orientations = vec![fold(p.rotation_deg), fold(p.rotation_deg + 90.0)];
    orientations.sort_by(f64::total_cmp);
    let outline = rect(0.0, 0.0, w, l).into_iter().map(|q| place(q, c, a, [0.0, 0.0])).collect();
    truth.halls.push(Hall { polygon: outline, rotation_deg: p.rotation_deg, orientations_deg: orientations });
    for (v, name) in label::NAMES.iter().enumerate() {
        truth.labels.insert(v as u8, name);
    }
    let (grid, labels) = s.survey(p.resolution, &p.survey, seed);
    SynthMap { grid, labels, truth, pillars: Vec::new(), paths: s.paths }
}

/// Cabinets against the outer wall and desks (four legs) in a room.
fn furnish(s: &mut Scene, rng: &mut impl Rng, (a, b): (f64, f64), (y0, y1): (f64, f64), below: bool) {
    let n = rng.gen_range(1..=3);
    for _ in 0..n {
        if rng.gen_bool(0.5) && b - a > 1.4 {
            let x = rng.gen_range(a + 0.1..b - 1.0);
            let (ya, yb) = if below { (y0, y0 + 0.45) } else { (y1 - 0.45, y1) };
            s.solids.push(rect(x, ya, x + 0.9, yb));
        } else if b - a > 2.2 && y1 - y0 > 2.2 {
            let x = rng.gen_range(a + 0.5..b - 1.9);
            let y = rng.gen_range(y0 + 0.6..y1 - 1.3);
            for (lx, ly) in [(0.0, 0.0), (1.35, 0.0), (0.0, 0.65), (1.35, 0.65)] {
                s.solids.push(rect(x + lx, y + ly, x + lx + 0.05, y + ly + 0.05));
            }
        }
    }
}
