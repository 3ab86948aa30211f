//! Synthetic warehouses: halls of double racks of pallet cells between aisles, cut into
//! blocks by cross aisles, with main corridors at both ends and side corridors along the
//! walls (Paper C's warehouses; Paper B Fig. 8 templates).

use super::scene::{place, rect, Scene, Survey};
use super::{label, GroundTruth, Hall, Junction, Polygon, Segment, SynthMap};
use crate::grid::fold_half_turn;
use rand::{Rng, SeedableRng};

/// Where the scanner looks (Paper C III): at the stored goods, which are then occupied with
/// unknown space behind them, or at the pallets' feet, which leaves dotted footprints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScannerHeight {
    Goods,
    Foot,
}

/// The layout of a synthetic warehouse; lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct WarehouseParams {
    pub width_m: f64,
    pub length_m: f64,
    pub resolution: f64,
    /// Rotation of the (first) hall, degrees.
    pub rotation_deg: f64,
    /// A second hall beside the first, at this rotation, joined by a corridor.
    pub second_hall_deg: Option<f64>,
    pub aisle_width: f64,
    pub rack_depth: f64,
    /// Gap between back-to-back racks.
    pub flue: f64,
    pub cell_width: f64,
    pub cells_per_block: usize,
    pub cross_aisle_width: f64,
    pub main_corridor_width: f64,
    pub side_corridor_width: f64,
    pub wall_thickness: f64,
    pub upright: f64,
    /// Probability that a pallet cell holds a pallet.
    pub fill_probability: f64,
    pub scanner: ScannerHeight,
    pub survey: Survey,
}

impl Default for WarehouseParams {
    fn default() -> Self {
        Self {
            width_m: 60.0,
            length_m: 45.0,
            resolution: 0.05,
            rotation_deg: 0.0,
            second_hall_deg: None,
            aisle_width: 3.2,
            rack_depth: 1.1,
            flue: 0.2,
            cell_width: 2.7,
            cells_per_block: 5,
            cross_aisle_width: 3.0,
            main_corridor_width: 4.0,
            side_corridor_width: 3.0,
            wall_thickness: 0.3,
            upright: 0.1,
            fill_probability: 0.85,
            scanner: ScannerHeight::Goods,
            survey: Survey::Lidar(Default::default()),
        }
    }
}

/// Ground truth of one hall in its local frame.
#[derive(Default)]
struct HallTruth {
    pallet_cells: Vec<Polygon>,
    junctions: Vec<Junction>,
    rack_faces: Vec<Segment>,
    rack_ends: Vec<Segment>,
    pillars: Vec<[f64; 2]>,
}

/// Evenly centred positions of `n` items of `size` separated by `gap` in [lo, hi].
fn layout(lo: f64, hi: f64, size: f64, gap: f64, margin: f64) -> Vec<f64> {
    let avail = hi - lo - 2.0 * margin;
    let n = ((avail + gap) / (size + gap)).floor().max(0.0) as usize;
    let used = n as f64 * (size + gap) - gap;
    let start = lo + (hi - lo - used) / 2.0;
    (0..n).map(|i| start + i as f64 * (size + gap)).collect()
}

fn hall(p: &WarehouseParams, rng: &mut impl Rng) -> (Scene, HallTruth) {
    let (w, l, t) = (p.width_m, p.length_m, p.wall_thickness);
    let mut s = Scene::default();
    let mut truth = HallTruth::default();
    s.interiors.push(rect(t, t, w - t, l - t));
    s.labels.push((label::CORRIDOR, rect(t, t, w - t, l - t)));
    for wall in [rect(0.0, 0.0, w, t), rect(0.0, l - t, w, l), rect(0.0, t, t, l - t), rect(w - t, t, w, l - t)] {
        s.solids.push(wall.clone());
        s.labels.push((label::STRUCTURE, wall));
    }
    let (d, f, u) = (p.rack_depth, p.flue, p.upright);
    let double = 2.0 * d + f;
    let rows = layout(t, w - t, double, p.aisle_width, p.side_corridor_width);
    let block_len = p.cells_per_block as f64 * p.cell_width;
    let blocks = layout(t, l - t, block_len, p.cross_aisle_width, p.main_corridor_width);

    // strips between racks (x) and between blocks (y); the first and last are boundary strips
    let mut xs = vec![(t, rows.first().copied().unwrap_or(w - t))];
    xs.extend(rows.windows(2).map(|r| (r[0] + double, r[1])));
    xs.push((rows.last().map_or(t, |r| r + double), w - t));
    let mut ys = vec![(t, blocks.first().copied().unwrap_or(l - t))];
    ys.extend(blocks.windows(2).map(|b| (b[0] + block_len, b[1])));
    ys.push((blocks.last().map_or(t, |b| b + block_len), l - t));
    if !rows.is_empty() && !blocks.is_empty() {
        for (i, &(x0, x1)) in xs.iter().enumerate() {
            for (j, &(y0, y1)) in ys.iter().enumerate() {
                let edge_x = i == 0 || i + 1 == xs.len();
                let edge_y = j == 0 || j + 1 == ys.len();
                let kind = match (edge_x, edge_y) {
                    (false, false) => "X",
                    (true, true) => continue,
                    _ => "T",
                };
                s.labels.push((label::JUNCTION, rect(x0, y0, x1, y1)));
                truth.junctions.push(Junction { polygon: rect(x0, y0, x1, y1), kind });
            }
        }
    }
    for &(x0, x1) in &xs {
        let cx = (x0 + x1) / 2.0;
        s.paths.push(vec![[cx, (ys[0].0 + ys[0].1) / 2.0], [cx, (ys[ys.len() - 1].0 + ys[ys.len() - 1].1) / 2.0]]);
    }
    for &(y0, y1) in &ys {
        let cy = (y0 + y1) / 2.0;
        s.paths.push(vec![[(xs[0].0 + xs[0].1) / 2.0, cy], [(xs[xs.len() - 1].0 + xs[xs.len() - 1].1) / 2.0, cy]]);
    }

    for &xr in &rows {
        for &yb in &blocks {
            let ye = yb + block_len;
            // the rack (both rows, end frames and the flue between the rows) is not floor
            // one can drive; its cells are painted over it below
            s.labels.push((label::STRUCTURE, rect(xr, yb, xr + double, ye)));
            truth.rack_faces.push([[xr, yb], [xr, ye]]);
            truth.rack_faces.push([[xr + double, yb], [xr + double, ye]]);
            truth.rack_ends.push([[xr, yb], [xr + double, yb]]);
            truth.rack_ends.push([[xr, ye], [xr + double, ye]]);
            // end frames close the rack ends
            s.solids.push(rect(xr, yb, xr + double, yb + u));
            s.solids.push(rect(xr, ye - u, xr + double, ye));
            // x of a point `depth` behind the front of the left (0) or right (1) rack
            for side in 0..2 {
                let at = |depth: f64| if side == 0 { xr + depth } else { xr + double - depth };
                let (xa, xb) = (at(0.0).min(at(d)), at(0.0).max(at(d)));
                for c in 0..p.cells_per_block {
                    let (y0, y1) = (yb + c as f64 * p.cell_width, yb + (c + 1) as f64 * p.cell_width);
                    let cell = rect(xa, y0, xb, y1);
                    s.labels.push((label::PALLET_CELL, cell.clone()));
                    truth.pallet_cells.push(cell);
                    if rng.gen_bool(p.fill_probability.clamp(0.0, 1.0)) {
                        stock(&mut s, p, rng, &at, y0, y1);
                    }
                }
                for c in 0..=p.cells_per_block {
                    let y = (yb + c as f64 * p.cell_width - u / 2.0).clamp(yb, ye - u);
                    for depth in [0.0, d - u] {
                        let (a, b) = (at(depth), at(depth + u));
                        s.solids.push(rect(a.min(b), y, a.max(b), y + u));
                        truth.pillars.push([(a + b) / 2.0, y + u / 2.0]);
                    }
                }
            }
        }
    }
    (s, truth)
}

/// What the scanner sees of a stocked pallet cell between `y0` and `y1`.
fn stock(s: &mut Scene, p: &WarehouseParams, rng: &mut impl Rng, at: &dyn Fn(f64) -> f64, y0: f64, y1: f64) {
    let u = p.upright;
    match p.scanner {
        ScannerHeight::Goods => {
            let setback = rng.gen_range(0.0..0.03);
            let (a, b) = (at(setback), at(p.rack_depth - 0.05));
            s.solids.push(rect(a.min(b), y0 + u / 2.0 + 0.05, a.max(b), y1 - u / 2.0 - 0.05));
        }
        ScannerHeight::Foot => {
            // Euro pallets, 0.8 m wide and 1.2 m deep, three blocks deep by three wide
            let n = (((y1 - y0) - u) / 0.85).floor().max(1.0) as usize;
            let gap = ((y1 - y0) - n as f64 * 0.8) / (n as f64 + 1.0);
            for k in 0..n {
                let py = y0 + gap + k as f64 * (0.8 + gap);
                for depth in [-0.05, 0.5, 1.05] {
                    for off in [0.0, 0.325, 0.65] {
                        let (a, b) = (at(depth), at(depth + 0.1));
                        s.solids.push(rect(a.min(b), py + off, a.max(b), py + off + 0.15));
                    }
                }
            }
        }
    }
}

fn transform_truth(t: &mut HallTruth, c: [f64; 2], a: f64, to: [f64; 2]) {
    let f = |p: &mut [f64; 2]| *p = place(*p, c, a, to);
    t.pallet_cells.iter_mut().flatten().for_each(f);
    t.junctions.iter_mut().flat_map(|j| j.polygon.iter_mut()).for_each(f);
    t.rack_faces.iter_mut().flatten().for_each(f);
    t.rack_ends.iter_mut().flatten().for_each(f);
    t.pillars.iter_mut().for_each(f);
}

/// A synthetic warehouse for a seed.
pub fn warehouse(p: &WarehouseParams, seed: u64) -> SynthMap {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let (w, l) = (p.width_m, p.length_m);
    let centre = [w / 2.0, l / 2.0];
    let angles: Vec<f64> = std::iter::once(p.rotation_deg).chain(p.second_hall_deg).collect();
    let extent = |a: f64| w * a.to_radians().cos().abs() + l * a.to_radians().sin().abs();
    let gap = 4.0;
    let positions: Vec<[f64; 2]> = if angles.len() == 1 {
        vec![[0.0, 0.0]]
    } else {
        vec![[-(extent(angles[0]) + gap) / 2.0, 0.0], [(extent(angles[1]) + gap) / 2.0, 0.0]]
    };
    let mut scene = Scene::default();
    let mut truth = GroundTruth { kind: "warehouse".into(), seed, ..GroundTruth::default() };
    let mut outlines = Vec::new();
    let mut pillars = Vec::new();
    for (&deg, &to) in angles.iter().zip(&positions) {
        let a = deg.to_radians();
        let (s, mut ht) = hall(p, &mut rng);
        transform_truth(&mut ht, centre, a, to);
        scene.extend(s.placed(centre, a, to));
        let outline: Polygon = rect(0.0, 0.0, w, l).into_iter().map(|q| place(q, centre, a, to)).collect();
        outlines.push(outline.clone());
        let fold = |x: f64| fold_half_turn(x.to_radians()).to_degrees();
        let mut orientations = vec![fold(deg), fold(deg + 90.0)];
        orientations.sort_by(f64::total_cmp);
        truth.halls.push(Hall { polygon: outline, rotation_deg: deg, orientations_deg: orientations });
        truth.pallet_cells.extend(ht.pallet_cells);
        truth.junctions.extend(ht.junctions);
        truth.rack_faces.extend(ht.rack_faces);
        truth.cross_aisle_boundaries.extend(ht.rack_ends);
        pillars.extend(ht.pillars);
    }
    if outlines.len() == 2 {
        // a corridor from the first hall's right wall to the second's left wall along y = 0
        // where a hall's outline crosses the horizontal line at `y`, on its right or left side
        let exit = |poly: &Polygon, right: bool, y: f64| -> f64 {
            let xs = (0..poly.len()).filter_map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                ((a[1] <= y) != (b[1] <= y)).then(|| a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]))
            });
            if right {
                xs.fold(f64::NEG_INFINITY, f64::max)
            } else {
                xs.fold(f64::INFINITY, f64::min)
            }
        };
        let (xa, xb) = (exit(&outlines[0], true, 0.0), exit(&outlines[1], false, 0.0));
        let half = 2.0;
        let reach = 1.5;
        scene.interiors.push(rect(xa - reach, -half, xb + reach, half));
        scene.clear.push(rect(xa - reach, -half, xb + reach, half));
        scene.labels.push((label::CORRIDOR, rect(xa - reach, -half, xb + reach, half)));
        for y in [-half - p.wall_thickness, half] {
            // each wall runs from one hall's outline to the other's at its own height, so a
            // slanted hall leaves no gap for the scanner to see out of
            let at = |right: bool| [y, y + p.wall_thickness].map(|v| exit(&outlines[usize::from(!right)], right, v));
            let (a, b) = (at(true), at(false));
            let wall = rect(a[0].min(a[1]), y, b[0].max(b[1]), y + p.wall_thickness);
            scene.solids.push(wall.clone());
            scene.labels.push((label::STRUCTURE, wall));
        }
        scene.paths.push(vec![[xa - reach, 0.0], [xb + reach, 0.0]]);
    }
    for (v, name) in label::NAMES.iter().enumerate() {
        truth.labels.insert(v as u8, name);
    }
    let (grid, labels) = scene.survey(p.resolution, &p.survey, seed);
    SynthMap { grid, labels, truth, pillars, paths: scene.paths }
}
