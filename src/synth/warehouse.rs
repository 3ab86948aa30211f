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

/// What a scanner at foot height sees of a pallet: its blocks (three across the front, the
/// middle and the back), only the front and back rows of blocks, or three stringers running
/// the pallet's depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FootPattern {
    Lattice,
    Sides,
    Stringers,
}

/// The pallets stored in the cells, metres: `width` along the aisle, `depth` into the rack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pallet {
    pub width: f64,
    pub depth: f64,
    pub feet: FootPattern,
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
    /// Floor between the outer racks and the side walls (unless `wall_racks`).
    pub side_corridor_width: f64,
    /// Single racks along both side walls, facing the first and last aisles, instead of side
    /// corridors.
    pub wall_racks: bool,
    pub wall_thickness: f64,
    pub upright: f64,
    /// Whether the uprights and end frames are at the scanner's height.
    pub uprights_in_scan: bool,
    /// Racks as solid blocks, the way rendered and simulated maps draw them.
    pub solid_racks: bool,
    /// Probability that a pallet cell holds a pallet.
    pub fill_probability: f64,
    pub pallet: Pallet,
    /// At goods height, one block of goods per pallet (with gaps between pallets) instead of
    /// one per cell.
    pub goods_per_pallet: bool,
    pub scanner: ScannerHeight,
    /// The share of a hall's aisles the surveying robot drives (from the first); the racks
    /// facing only the others are not in the truth, and the floor beyond them is
    /// [`label::UNEXPLORED`].
    pub explored: f64,
    pub survey: Survey,
}

impl Default for WarehouseParams {
    /// The classic layout (`semmap synth --preset classic`), which the goldens are made of.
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
            wall_racks: false,
            wall_thickness: 0.3,
            upright: 0.1,
            uprights_in_scan: true,
            solid_racks: false,
            fill_probability: 0.85,
            pallet: Pallet { width: 0.8, depth: 1.2, feet: FootPattern::Lattice },
            goods_per_pallet: false,
            scanner: ScannerHeight::Goods,
            explored: 1.0,
            survey: Survey::Lidar(Default::default()),
        }
    }
}

impl WarehouseParams {
    /// A layout of the warehouse family drawn from `seed` (issue #19): cells 0.9–3.0 m wide
    /// and 0.8–1.6 m deep, aisles 2.4–5.0 m, flues 0–0.4 m, racks along the walls or not,
    /// 3–14 cells a block, 0–60 % empty cells, uprights thick, thin or out of the scan,
    /// three foot patterns, either scanner height, any rotation, some halls partly explored
    /// and some racks drawn solid.
    pub fn family(seed: u64) -> Self {
        let mut r = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5EED_FA41_17F0_0D5E);
        let cell_width = r.gen_range(0.9..3.0);
        let rack_depth = r.gen_range(0.8..1.6);
        let upright = if r.gen_bool(0.5) { r.gen_range(0.10..0.16) } else { r.gen_range(0.05..0.08) };
        let uprights_in_scan = r.gen_bool(0.75);
        // the Euro and industrial pallets, either way round, that fit the cell
        let sizes = [(0.8, 1.2), (1.0, 1.2), (1.2, 1.0), (1.2, 0.8)];
        let fits: Vec<(f64, f64)> =
            sizes.into_iter().filter(|&(w, d)| w <= cell_width - upright - 0.05 && d <= rack_depth + 0.1).collect();
        let (pw, pd) = if fits.is_empty() {
            ((cell_width - upright - 0.1).min(0.8), (rack_depth - 0.05).min(1.2))
        } else {
            fits[r.gen_range(0..fits.len())]
        };
        let feet = [FootPattern::Lattice, FootPattern::Sides, FootPattern::Stringers][r.gen_range(0..3)];
        let solid_racks = r.gen_bool(0.15);
        let explored = if r.gen_bool(0.75) { 1.0 } else { r.gen_range(0.5..0.9) };
        let survey = if solid_racks && r.gen_bool(0.5) {
            Survey::Ideal
        } else {
            Survey::Lidar(super::LidarParams {
                range_noise_m: r.gen_range(0.0..0.03),
                step_m: r.gen_range(0.5..1.5),
                ..Default::default()
            })
        };
        let aisle_width = r.gen_range(2.4..5.0);
        let flue = if r.gen_bool(0.2) { 0.0 } else { r.gen_range(0.05..0.4) };
        let (cells_per_block, cross_aisle_width) = (r.gen_range(3..=14), r.gen_range(2.4..5.0));
        let (main_corridor_width, side_corridor_width) = (r.gen_range(3.0..6.0), r.gen_range(2.4..5.0));
        let (wall_racks, wall_thickness) = (r.gen_bool(0.4), r.gen_range(0.2..0.5));
        // the hall fits its racks: rows of double racks across it, blocks of cells along it,
        // with a centimetre to spare so that the layout places all of them
        let double = 2.0 * rack_depth + flue;
        let rows = r.gen_range(2..=7) as f64;
        let outer = if wall_racks { 2.0 * (rack_depth + aisle_width) } else { 2.0 * side_corridor_width };
        let width_m = 2.0 * wall_thickness + outer + rows * double + (rows - 1.0) * aisle_width + 0.01;
        let block = cells_per_block as f64 * cell_width;
        let length = |n: f64| 2.0 * (wall_thickness + main_corridor_width) + n * block + (n - 1.0) * cross_aisle_width;
        let most = (1..=4).rev().find(|&n| length(n as f64) <= 90.0).unwrap_or(1);
        let length_m = length(r.gen_range(1..=most) as f64) + 0.01;
        Self {
            width_m,
            length_m,
            resolution: 0.05,
            rotation_deg: if r.gen_bool(0.3) { 0.0 } else { r.gen_range(-45.0..45.0) },
            second_hall_deg: r.gen_bool(0.1).then(|| r.gen_range(-45.0..45.0)),
            aisle_width,
            rack_depth,
            flue,
            cell_width,
            cells_per_block,
            cross_aisle_width,
            main_corridor_width,
            side_corridor_width,
            wall_racks,
            wall_thickness,
            upright,
            uprights_in_scan,
            solid_racks,
            fill_probability: r.gen_range(0.4..1.0),
            pallet: Pallet { width: pw, depth: pd, feet },
            goods_per_pallet: r.gen_bool(0.5),
            scanner: if r.gen_bool(0.5) { ScannerHeight::Goods } else { ScannerHeight::Foot },
            explored,
            survey,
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
    racks: Vec<Polygon>,
    aisles: Vec<Polygon>,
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

/// A rack seen from above: its x extent, its blocks along y (start, cells) and its rows of
/// cells, each facing one aisle strip.
struct Column {
    x0: f64,
    x1: f64,
    blocks: Vec<(f64, usize)>,
    /// Per row: the x of its front and whether it extends towards +x from there, and the
    /// strip it faces.
    rows: Vec<(f64, bool, usize)>,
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
    let block_len = p.cells_per_block as f64 * p.cell_width;
    let blocks = layout(t, l - t, block_len, p.cross_aisle_width, p.main_corridor_width);
    let (columns, xs) = columns(p, &blocks, block_len);
    // strips between blocks along the hall (y), the first and last main corridors
    let mut ys = vec![(t, blocks.first().copied().unwrap_or(l - t))];
    ys.extend(blocks.windows(2).map(|b| (b[0] + block_len, b[1])));
    ys.push((blocks.last().map_or(t, |b| b + block_len), l - t));
    // the robot drives the first `explored` strips
    let explored = ((p.explored.clamp(0.0, 1.0) * xs.len() as f64).ceil() as usize).clamp(1, xs.len());
    let racked = !columns.is_empty() && !blocks.is_empty();
    floor(p, &xs, &ys, explored, racked, &mut s, &mut truth);
    for c in &columns {
        racks(p, c, explored, rng, &mut s, &mut truth);
    }
    if explored < xs.len() {
        // beyond the back of the first row facing an unexplored strip
        let x = xs[explored - 1].1 + p.rack_depth;
        s.labels.push((label::UNEXPLORED, rect(x, 0.0, w, l)));
    }
    (s, truth)
}

/// The hall's columns of racks, with its blocks of cells along them (starting at `blocks`,
/// `block_len` long), and the strips between them across the hall (x); without wall racks
/// the first and last strips are side corridors.
fn columns(p: &WarehouseParams, blocks: &[f64], block_len: f64) -> (Vec<Column>, Vec<(f64, f64)>) {
    let (w, t, d, cw) = (p.width_m, p.wall_thickness, p.rack_depth, p.cell_width);
    let double = 2.0 * d + p.flue;
    let per_block: Vec<(f64, usize)> = blocks.iter().map(|&b| (b, p.cells_per_block)).collect();
    let mut columns = Vec::new();
    let mut xs = Vec::new();
    if p.wall_racks {
        let inner = layout(t + d, w - t - d, double, p.aisle_width, p.aisle_width);
        let (y0, y1) = (blocks.first().copied().unwrap_or(t), blocks.last().map_or(t, |b| b + block_len));
        let n = ((y1 - y0) / cw).floor().max(0.0) as usize;
        let run = vec![(y0 + (y1 - y0 - n as f64 * cw) / 2.0, n)];
        columns.push(Column { x0: t, x1: t + d, blocks: run.clone(), rows: vec![(t + d, false, 0)] });
        for (i, &x) in inner.iter().enumerate() {
            columns.push(Column {
                x0: x,
                x1: x + double,
                blocks: per_block.clone(),
                rows: vec![(x, true, i), (x + double, false, i + 1)],
            });
        }
        let last = inner.len();
        columns.push(Column { x0: w - t - d, x1: w - t, blocks: run, rows: vec![(w - t - d, true, last)] });
        xs.extend(columns.windows(2).map(|c| (c[0].x1, c[1].x0)));
    } else {
        let rows = layout(t, w - t, double, p.aisle_width, p.side_corridor_width);
        for (i, &x) in rows.iter().enumerate() {
            columns.push(Column {
                x0: x,
                x1: x + double,
                blocks: per_block.clone(),
                rows: vec![(x, true, i), (x + double, false, i + 1)],
            });
        }
        xs.push((t, rows.first().copied().unwrap_or(w - t)));
        xs.extend(rows.windows(2).map(|r| (r[0] + double, r[1])));
        xs.push((rows.last().map_or(t, |r| r + double), w - t));
    }
    (columns, xs)
}

/// The floor between the racks: the junctions where the strips `xs` across the hall and
/// `ys` along it cross (where the hall has racks, `racked`), the robot's paths along the
/// first `explored` strips and across, and the aisles.
fn floor(
    p: &WarehouseParams,
    xs: &[(f64, f64)],
    ys: &[(f64, f64)],
    explored: usize,
    racked: bool,
    s: &mut Scene,
    truth: &mut HallTruth,
) {
    let side = |i: usize| !p.wall_racks && (i == 0 || i + 1 == xs.len());
    if racked {
        for (i, &(x0, x1)) in xs.iter().enumerate().take(explored) {
            for (j, &(y0, y1)) in ys.iter().enumerate() {
                let main = j == 0 || j + 1 == ys.len();
                let kind = match (side(i), main) {
                    (true, true) => continue,
                    (false, false) if !(p.wall_racks && (i == 0 || i + 1 == xs.len())) => "X",
                    _ => "T",
                };
                s.labels.push((label::JUNCTION, rect(x0, y0, x1, y1)));
                truth.junctions.push(Junction { polygon: rect(x0, y0, x1, y1), kind });
            }
        }
    }
    let (ya, yb) = ((ys[0].0 + ys[0].1) / 2.0, (ys[ys.len() - 1].0 + ys[ys.len() - 1].1) / 2.0);
    for &(x0, x1) in &xs[..explored] {
        let cx = (x0 + x1) / 2.0;
        s.paths.push(vec![[cx, ya], [cx, yb]]);
        truth.aisles.push(rect(x0, ys[0].0, x1, ys[ys.len() - 1].1));
    }
    let (xa, xb) = ((xs[0].0 + xs[0].1) / 2.0, (xs[explored - 1].0 + xs[explored - 1].1) / 2.0);
    for &(y0, y1) in ys {
        let cy = (y0 + y1) / 2.0;
        s.paths.push(vec![[xa, cy], [xb, cy]]);
        truth.aisles.push(rect(xs[0].0, y0, xs[explored - 1].1, y1));
    }
}

/// The racks of column `c`: their structure, end frames, cells (stocked at random) and
/// uprights; cells facing a strip beyond the first `explored` are not in the truth.
fn racks(p: &WarehouseParams, c: &Column, explored: usize, rng: &mut impl Rng, s: &mut Scene, truth: &mut HallTruth) {
    let (d, u, cw) = (p.rack_depth, p.upright, p.cell_width);
    for &(y0, n) in c.blocks.iter().filter(|(_, n)| *n > 0) {
        let y1 = y0 + n as f64 * cw;
        // the rack (its rows, end frames and the flue between the rows) is not floor
        // one can drive; its cells are painted over it below
        s.labels.push((label::STRUCTURE, rect(c.x0, y0, c.x1, y1)));
        truth.racks.push(rect(c.x0, y0, c.x1, y1));
        for &(front, _, _) in &c.rows {
            truth.rack_faces.push([[front, y0], [front, y1]]);
        }
        truth.rack_ends.push([[c.x0, y0], [c.x1, y0]]);
        truth.rack_ends.push([[c.x0, y1], [c.x1, y1]]);
        if p.solid_racks {
            s.solids.push(rect(c.x0, y0, c.x1, y1));
        } else if p.uprights_in_scan {
            // end frames close the rack ends
            s.solids.push(rect(c.x0, y0, c.x1, y0 + u));
            s.solids.push(rect(c.x0, y1 - u, c.x1, y1));
        }
        for &(front, inward, strip) in &c.rows {
            // x of a point `depth` behind the front of the row
            let at = |depth: f64| if inward { front + depth } else { front - depth };
            let (xa, xb) = (at(0.0).min(at(d)), at(0.0).max(at(d)));
            for k in 0..n {
                let (ca, cb) = (y0 + k as f64 * cw, y0 + (k + 1) as f64 * cw);
                let cell = rect(xa, ca, xb, cb);
                s.labels.push((label::PALLET_CELL, cell.clone()));
                if strip < explored {
                    truth.pallet_cells.push(cell);
                }
                if !p.solid_racks && rng.gen_bool(p.fill_probability.clamp(0.0, 1.0)) {
                    stock(s, p, rng, &at, ca, cb);
                }
            }
            for k in 0..=n {
                let y = (y0 + k as f64 * cw - u / 2.0).clamp(y0, y1 - u);
                for depth in [0.0, d - u] {
                    let (a, b) = (at(depth), at(depth + u));
                    if p.uprights_in_scan && !p.solid_racks {
                        s.solids.push(rect(a.min(b), y, a.max(b), y + u));
                    }
                    truth.pillars.push([(a + b) / 2.0, y + u / 2.0]);
                }
            }
        }
    }
}

/// Positions along the aisle of the pallets in a cell between `y0` and `y1`.
fn pallets(p: &WarehouseParams, y0: f64, y1: f64) -> impl Iterator<Item = f64> {
    let pw = p.pallet.width;
    let n = (((y1 - y0) - p.upright) / (pw + 0.05)).floor().max(1.0) as usize;
    let gap = ((y1 - y0) - n as f64 * pw) / (n as f64 + 1.0);
    (0..n).map(move |k| y0 + gap + k as f64 * (pw + gap))
}

/// What the scanner sees of a stocked pallet cell between `y0` and `y1`.
fn stock(s: &mut Scene, p: &WarehouseParams, rng: &mut impl Rng, at: &dyn Fn(f64) -> f64, y0: f64, y1: f64) {
    let u = p.upright;
    let (pw, pd) = (p.pallet.width, p.pallet.depth);
    match p.scanner {
        ScannerHeight::Goods => {
            let setback = rng.gen_range(0.0..0.03);
            if p.goods_per_pallet {
                let (a, b) = (at(setback), at(pd.min(p.rack_depth) - 0.05));
                for py in pallets(p, y0, y1) {
                    s.solids.push(rect(a.min(b), py, a.max(b), py + pw));
                }
            } else {
                let (a, b) = (at(setback), at(p.rack_depth - 0.05));
                s.solids.push(rect(a.min(b), y0 + u / 2.0 + 0.05, a.max(b), y1 - u / 2.0 - 0.05));
            }
        }
        ScannerHeight::Foot => {
            // blocks 0.1 m deep and 0.15 m wide, the front row 5 cm over the rack's front
            let (bd, bw) = (0.1, 0.15);
            let depths = [-0.05, (pd - bd) / 2.0 - 0.05, pd - bd - 0.05];
            let offsets = [0.0, (pw - bw) / 2.0, pw - bw];
            for py in pallets(p, y0, y1) {
                match p.pallet.feet {
                    FootPattern::Stringers => {
                        for off in offsets {
                            let (a, b) = (at(depths[0]), at(depths[2] + bd));
                            s.solids.push(rect(a.min(b), py + off, a.max(b), py + off + 0.1));
                        }
                    }
                    feet => {
                        let rows: &[f64] = if feet == FootPattern::Lattice { &depths } else { &[depths[0], depths[2]] };
                        for &depth in rows {
                            for off in offsets {
                                let (a, b) = (at(depth), at(depth + bd));
                                s.solids.push(rect(a.min(b), py + off, a.max(b), py + off + bw));
                            }
                        }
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
    t.racks.iter_mut().flatten().for_each(f);
    t.aisles.iter_mut().flatten().for_each(f);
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
        truth.racks.extend(ht.racks);
        truth.aisles.extend(ht.aisles);
        pillars.extend(ht.pillars);
    }
    if outlines.len() == 2 && w.min(l) / 2.0 - p.wall_thickness > 0.5 {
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
        // 4 m wide, narrower where the halls are so small that its walls would miss them
        let half = 2.0_f64.min(w.min(l) / 2.0 - p.wall_thickness - 0.1);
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
