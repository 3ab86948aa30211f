//! Scores a semantic map against a synthetic map's ground truth: pallet-cell detection (a
//! cell counts when most of its area has a storage label), intersection over union of
//! drivable space (corridor ∪ junction) and of junctions (floor never explored left out),
//! storage faces on the truth's drivable floor, the share of rooms labelled office, and how
//! the route graph's stations sit in the true cells (issue #7: one station per detected
//! cell, none where the hall has no cell). Maps the project did not make are scored against
//! racks and floor marked by hand ([`MarkedMap`]).

use crate::decomposition::Decomposition;
use crate::geometry::{convex_spans, inside_convex, polygon_edges, Span};
use crate::grid::MapFrame;
use crate::structure::RegionStructure;
use crate::synth::{label, GroundTruth};
use serde::Serialize;

/// How a labelling compares with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct Score {
    pub pallet_cells: usize,
    pub pallet_cells_detected: usize,
    pub pallet_detection: f64,
    pub drivable_iou: f64,
    /// Intersection over union of the truth's junctions and the faces labelled `junction`.
    pub junction_iou: f64,
    /// Faces labelled pallet cell on the truth's drivable floor ([`pallet_faces_on_drivable`]).
    pub pallet_faces_on_drivable: usize,
    pub rooms: usize,
    pub rooms_as_office: usize,
    pub office_rate: f64,
    pub stations: StationScore,
}

/// Where a route graph's stations lie: a station counts for the true cell holding its
/// position.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StationScore {
    pub stations: usize,
    /// Stations in no true cell: a wall, the floor beyond it, a rack's flue.
    pub outside_cells: usize,
    /// Detected cells ([`detected_cells`]) with no station, one, and more than one.
    pub detected_without: usize,
    pub detected_with_one: usize,
    pub detected_with_more: usize,
}

/// Scores station positions (map metres) against the truth's cells and which are detected.
pub fn station_score(truth: &GroundTruth, detected: &[bool], stations: &[[f64; 2]]) -> StationScore {
    let mut per_cell = vec![0usize; truth.pallet_cells.len()];
    let mut s = StationScore { stations: stations.len(), ..StationScore::default() };
    for &p in stations {
        match truth.pallet_cells.iter().position(|c| inside_convex(c, p)) {
            Some(k) => per_cell[k] += 1,
            None => s.outside_cells += 1,
        }
    }
    for (&n, _) in per_cell.iter().zip(detected).filter(|(_, d)| **d) {
        match n {
            0 => s.detected_without += 1,
            1 => s.detected_with_one += 1,
            _ => s.detected_with_more += 1,
        }
    }
    s
}

/// The pixel spans of a convex polygon in map metres.
fn spans_of(frame: &MapFrame, poly: &[[f64; 2]]) -> Vec<Span> {
    let g: Vec<[f64; 2]> = poly.iter().map(|&p| frame.to_grid(p)).collect();
    convex_spans(&polygon_edges(&g), frame.height, frame.width)
}

/// Whether raster value `v` (0 = none, else `names[v − 1]`) is one of the labels `set`.
fn labelled_as(v: u8, names: &[&str], set: &[&str]) -> bool {
    v > 0 && names.get(v as usize - 1).is_some_and(|n| set.contains(n))
}

/// `a / b`, 1 when there is nothing to count.
fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        1.0
    } else {
        a as f64 / b as f64
    }
}

/// The share of a (convex, map-metre) polygon's pixels whose predicted label is one of `want`.
fn share(frame: &MapFrame, poly: &[[f64; 2]], predicted: &[u8], names: &[&str], want: &[&str]) -> f64 {
    let (mut n, mut hit) = (0usize, 0usize);
    for s in spans_of(frame, poly) {
        for c in s.cols.0..s.cols.1 {
            n += 1;
            hit += usize::from(labelled_as(predicted[s.row * frame.width + c], names, want));
        }
    }
    if n == 0 {
        0.0
    } else {
        hit as f64 / n as f64
    }
}

/// Whether each of the truth's pallet cells is detected: most of its area labelled with one
/// of the `storage` labels (`predicted[i]` indexes `names`, 0 = none).
pub fn detected_cells(
    frame: &MapFrame,
    truth: &GroundTruth,
    predicted: &[u8],
    names: &[&str],
    storage: &[&str],
) -> Vec<bool> {
    truth.pallet_cells.iter().map(|p| share(frame, p, predicted, names, storage) > 0.5).collect()
}

/// Corridor or junction in the truth raster.
fn truly_drivable(t: u8) -> bool {
    t == label::CORRIDOR || t == label::JUNCTION
}

/// A face labelled pallet cell on at least this much of the truth's drivable floor (m²) is a
/// piece of aisle, not a sliver along a rack's front.
const DRIVABLE_FACE_MIN_M2: f64 = 0.5;

/// Faces with a `storage` label (`face_labels` index `names`) most of whose pixels, and at
/// least `DRIVABLE_FACE_MIN_M2` of them, the truth raster calls corridor or junction: a
/// strip of aisle taken for an empty cell cuts the aisle for the route graph.
pub fn pallet_faces_on_drivable(
    frame: &MapFrame,
    faces: &[Vec<Span>],
    face_labels: &[Option<usize>],
    names: &[&str],
    storage: &[&str],
    truth_raster: &[u8],
) -> usize {
    let pixel_m2 = frame.resolution * frame.resolution;
    faces
        .iter()
        .zip(face_labels)
        .filter(|(_, l)| l.is_some_and(|k| storage.contains(&names[k])))
        .filter(|(spans, _)| {
            let (mut n, mut on) = (0usize, 0usize);
            for s in spans.iter() {
                for &t in &truth_raster[s.row * frame.width + s.cols.0..s.row * frame.width + s.cols.1] {
                    n += 1;
                    on += usize::from(truly_drivable(t));
                }
            }
            2 * on > n && on as f64 * pixel_m2 >= DRIVABLE_FACE_MIN_M2
        })
        .count()
}

/// The labels of a rule file that count as drivable floor and as storage.
pub struct Roles<'a> {
    pub drivable: Vec<&'a str>,
    pub storage: Vec<&'a str>,
}

impl<'a> Roles<'a> {
    pub fn of(program: &'a crate::rules::Program) -> Self {
        use crate::rules::ast::Role;
        let with = |role| program.labels.iter().filter(|l| l.roles.contains(&role)).map(|l| l.name.as_str()).collect();
        Roles { drivable: with(Role::Drivable), storage: with(Role::Storage) }
    }
}

/// Compares the labelled faces (`face_labels[f]` indexes `names`) with the truth raster and
/// polygons, and `stations` (map metres) with the truth's cells.
pub fn score(
    d: &Decomposition,
    truth: &GroundTruth,
    truth_raster: &[u8],
    face_labels: &[Option<usize>],
    names: &[&str],
    roles: &Roles,
    stations: &[[f64; 2]],
) -> Score {
    let frame = &d.frame;
    let predicted = crate::products::labels_raster(d, face_labels);
    let cells = detected_cells(frame, truth, &predicted, names, &roles.storage);
    let detected = cells.iter().filter(|&&d| d).count();
    let offices = truth.rooms.iter().filter(|p| share(frame, p, &predicted, names, &["office"]) > 0.5).count();
    // (intersection, union) of drivable floor and of junctions, where the robot has been
    let (mut drive, mut junction) = ([0usize; 2], [0usize; 2]);
    for (&t, &p) in truth_raster.iter().zip(&predicted).filter(|(&t, _)| t != label::UNEXPLORED) {
        for (counts, a, b) in [
            (&mut drive, truly_drivable(t), labelled_as(p, names, &roles.drivable)),
            (&mut junction, t == label::JUNCTION, labelled_as(p, names, &["junction"])),
        ] {
            counts[0] += usize::from(a && b);
            counts[1] += usize::from(a || b);
        }
    }
    Score {
        pallet_cells: truth.pallet_cells.len(),
        pallet_cells_detected: detected,
        pallet_detection: ratio(detected, truth.pallet_cells.len()),
        drivable_iou: ratio(drive[0], drive[1]),
        junction_iou: ratio(junction[0], junction[1]),
        pallet_faces_on_drivable: pallet_faces_on_drivable(
            frame,
            &d.spans,
            face_labels,
            names,
            &roles.storage,
            truth_raster,
        ),
        rooms: truth.rooms.len(),
        rooms_as_office: offices,
        office_rate: ratio(offices, truth.rooms.len()),
        stations: station_score(truth, &cells, stations),
    }
}

/// For every hall of the truth, the region holding its centre and the worst difference
/// (degrees) between the hall's true orientations and the nearest of that region's; `None`
/// per hall whose centre lies in no region. Angles compare modulo 180°.
pub fn hall_orientation_errors(frame: &MapFrame, truth: &GroundTruth, regions: &[RegionStructure]) -> Vec<Option<f64>> {
    let diff = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(180.0);
        d.min(180.0 - d)
    };
    truth
        .halls
        .iter()
        .map(|h| {
            let n = h.polygon.len().max(1) as f64;
            let c = frame.to_grid([
                h.polygon.iter().map(|p| p[0]).sum::<f64>() / n,
                h.polygon.iter().map(|p| p[1]).sum::<f64>() / n,
            ]);
            let r = regions
                .iter()
                .find(|r| c[0] >= r.rect[0] && c[0] <= r.rect[2] && c[1] >= r.rect[1] && c[1] <= r.rect[3])?;
            let found: Vec<f64> =
                r.orientations.angles.iter().map(|&a| frame.orientation_to_world(a).to_degrees()).collect();
            h.orientations_deg
                .iter()
                .map(|&t| found.iter().map(|&f| diff(t, f)).fold(f64::INFINITY, f64::min))
                .reduce(f64::max)
        })
        .collect()
}

/// The base of the maps the evaluation makes semantic.
const BASE: &str = "https://example.org/eval/";

/// Runs the whole pipeline (decomposition, regions, categories, facts, rules) on a synthetic
/// map with `program` and scores it, with the stations of its route graph: the score and
/// [`hall_orientation_errors`].
pub fn evaluate(
    map: &crate::synth::SynthMap,
    program: &crate::rules::Program,
    params: &crate::params::Params,
) -> anyhow::Result<(Score, Vec<Option<f64>>)> {
    let sm = crate::pipeline::semantic_map(&map.grid, params, program, BASE)?;
    let route = crate::route::RouteGraph::from_store(&sm.store)?;
    Ok(score_semantic_map(map, program, &sm, &route))
}

/// Scores `sm`, the semantic map of synthetic `map` under `program`, with the stations of
/// `route`: the score and [`hall_orientation_errors`].
pub fn score_semantic_map(
    map: &crate::synth::SynthMap,
    program: &crate::rules::Program,
    sm: &crate::pipeline::SemanticMap,
    route: &crate::route::RouteGraph,
) -> (Score, Vec<Option<f64>>) {
    let names: Vec<&str> = program.labels.iter().map(|l| l.name.as_str()).collect();
    let stations: Vec<[f64; 2]> = route.stations.iter().map(|s| s.position).collect();
    let roles = Roles::of(program);
    let score = score(&sm.decomposition, &map.truth, &map.labels, &sm.labels.face_label, &names, &roles, &stations);
    (score, hall_orientation_errors(map.grid.frame(), &map.truth, &sm.structure.regions))
}

/// The rule file a site's operator would write for a synthetic warehouse drawn with `p`:
/// `program`, stating the cell width (`param cell_width`) where the map draws the racks as
/// solid blocks and shows no cells to measure; as it is elsewhere.
pub fn site_program(program: &crate::rules::Program, p: &crate::synth::WarehouseParams) -> crate::rules::Program {
    let mut site = program.clone();
    if p.solid_racks {
        site.params.insert("cell_width".into(), p.cell_width);
    }
    site
}

/// The minimum, 10th percentile and median of `values` (nearest rank), NaN for none.
pub fn distribution(values: &[f64]) -> [f64; 3] {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v.get(((q * v.len() as f64).ceil() as usize).saturating_sub(1)).copied().unwrap_or(f64::NAN);
    [at(0.0), at(0.1), at(0.5)]
}

impl StationScore {
    /// The share of detected cells with exactly one station (1 when none is detected).
    pub fn one_per_cell(&self) -> f64 {
        ratio(self.detected_with_one, self.detected_without + self.detected_with_one + self.detected_with_more)
    }
}

/// Truth marked by hand on a map the project did not make (`tests/public_maps/*.json`):
/// racks and drivable floor as convex polygons in map metres.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct MarkedMap {
    /// The map YAML, relative to the folder of public maps.
    pub map: String,
    pub racks: Vec<Marked>,
    pub drivable: Vec<Marked>,
}

#[derive(Debug, Clone, serde::Deserialize)]
pub struct Marked {
    pub polygon: Vec<[f64; 2]>,
}

/// How a labelling compares with a [`MarkedMap`].
#[derive(Debug, Clone, Serialize)]
pub struct MarkedScore {
    pub rack_area_m2: f64,
    /// The share of the marked racks' area labelled with a storage label.
    pub rack_storage: f64,
    pub drivable_area_m2: f64,
    /// The share of the marked drivable floor labelled drivable.
    pub drivable_recall: f64,
    /// Marked drivable floor labelled storage (m²).
    pub storage_on_floor_m2: f64,
    /// Storage faces narrower than the narrowest pallet ([`MarkedScore::THIN_M`]).
    pub thin_storage_faces: usize,
    /// Storage faces most of which lies outside the hall: beyond the convex hull of the marked
    /// racks and floor (the truth, so that it does not lean on the pipeline's own exterior).
    pub exterior_storage_faces: usize,
}

impl MarkedScore {
    /// A strip narrower than this (m) holds no pallet (issue #19).
    pub const THIN_M: f64 = 0.6;
}

/// A mask of the pixels inside any of `polygons` (map metres).
fn mask(frame: &MapFrame, polygons: &[Marked]) -> Vec<bool> {
    let mut m = vec![false; frame.width * frame.height];
    for p in polygons {
        for s in spans_of(frame, &p.polygon) {
            m[s.row * frame.width + s.cols.0..s.row * frame.width + s.cols.1].fill(true);
        }
    }
    m
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain).
fn convex_hull(mut points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * points.len());
    for pass in [&points[..], &points.iter().rev().copied().collect::<Vec<_>>()[..]] {
        let floor = hull.len();
        for &p in pass {
            while hull.len() >= floor + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Scores labelled faces (`face_labels[f]` indexes `names`) against marked truth.
pub fn score_marked(
    d: &Decomposition,
    face_labels: &[Option<usize>],
    names: &[&str],
    roles: &Roles,
    marked: &MarkedMap,
) -> MarkedScore {
    let frame = &d.frame;
    let predicted = crate::products::labels_raster(d, face_labels);
    let (racks, floor) = (mask(frame, &marked.racks), mask(frame, &marked.drivable));
    let (mut rack, mut rack_storage, mut drive, mut drive_ok, mut on_floor) = (0usize, 0usize, 0usize, 0usize, 0usize);
    for ((&v, &r), &f) in predicted.iter().zip(&racks).zip(&floor) {
        let storage = labelled_as(v, names, &roles.storage);
        rack += usize::from(r);
        rack_storage += usize::from(r && storage);
        drive += usize::from(f);
        drive_ok += usize::from(f && labelled_as(v, names, &roles.drivable));
        on_floor += usize::from(f && storage);
    }
    let storage_faces: Vec<usize> =
        (0..face_labels.len()).filter(|&f| face_labels[f].is_some_and(|k| roles.storage.contains(&names[k]))).collect();
    let corners: Vec<[f64; 2]> =
        marked.racks.iter().chain(&marked.drivable).flat_map(|m| m.polygon.iter().copied()).collect();
    let hall = mask(frame, &[Marked { polygon: convex_hull(corners) }]);
    let pixel_m2 = frame.resolution * frame.resolution;
    MarkedScore {
        rack_area_m2: rack as f64 * pixel_m2,
        rack_storage: ratio(rack_storage, rack),
        drivable_area_m2: drive as f64 * pixel_m2,
        drivable_recall: ratio(drive_ok, drive),
        storage_on_floor_m2: on_floor as f64 * pixel_m2,
        thin_storage_faces: storage_faces
            .iter()
            .map(|&f| &d.face_stats[f])
            .filter(|s| crate::decomposition::rectangle_sides(s.area_m2, s.elongation).0 < MarkedScore::THIN_M)
            .count(),
        exterior_storage_faces: storage_faces
            .iter()
            .filter(|&&f| {
                let (n, inside) = d.spans[f].iter().fold((0, 0), |(n, inside), s| {
                    let row = s.row * frame.width;
                    (
                        n + s.cols.1 - s.cols.0,
                        inside + hall[row + s.cols.0..row + s.cols.1].iter().filter(|&&h| h).count(),
                    )
                });
                2 * inside < n
            })
            .count(),
    }
}

/// Runs the whole pipeline on `grid` with `program` and scores it against `marked`.
pub fn evaluate_marked(
    grid: &crate::grid::OccupancyGrid,
    marked: &MarkedMap,
    program: &crate::rules::Program,
    params: &crate::params::Params,
) -> anyhow::Result<MarkedScore> {
    let sm = crate::pipeline::semantic_map(grid, params, program, BASE)?;
    let names: Vec<&str> = program.labels.iter().map(|l| l.name.as_str()).collect();
    Ok(score_marked(&sm.decomposition, &sm.labels.face_label, &names, &Roles::of(program), marked))
}

/// How a room segmentation compares with a ground-truth one, by the measures of Bormann et
/// al. (ICRA 2016): per true room the share of it in the found room overlapping it most
/// (recall), per found room the share of it in the true room overlapping it most
/// (precision), each as a mean over rooms (macro) and weighted by area (micro), and the mean
/// over true rooms of the best intersection over union. Only pixels of true rooms count: the
/// borders drawn between them and the space outside belong to no room.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoomScore {
    pub true_rooms: usize,
    pub found_rooms: usize,
    pub recall: f64,
    pub recall_micro: f64,
    pub precision: f64,
    pub precision_micro: f64,
    pub iou: f64,
}

/// The rooms of a ground-truth segmentation image (grey values, row-major): 4-connected
/// regions of white (≥ 250), numbered 1, 2, … in raster order; regions of fewer than
/// `speck_pixels` pixels are specks and get 0 like the borders.
pub fn truth_rooms(grey: &[u8], width: usize, speck_pixels: usize) -> Vec<u32> {
    // whole rows only
    let height = grey.len() / width.max(1);
    let white: Vec<bool> = grey[..width * height].iter().map(|&v| v >= 250).collect();
    let (label, sizes) = crate::places::components(&white, width, height);
    let mut number = vec![0u32; sizes.len() + 1];
    let mut next = 0;
    for (k, &n) in sizes.iter().enumerate() {
        if n >= speck_pixels {
            next += 1;
            number[k + 1] = next;
        }
    }
    label.iter().map(|&l| number[l as usize]).collect()
}

/// Scores `found` (room number + 1 per pixel, 0 none) against `truth` (the same, as
/// [`truth_rooms`] gives); both of one map's size.
pub fn room_score(truth: &[u32], found: &[u32]) -> RoomScore {
    use std::collections::BTreeMap;
    let mut overlap: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    let (mut truth_size, mut found_size): (BTreeMap<u32, usize>, BTreeMap<u32, usize>) = Default::default();
    for (&t, &f) in truth.iter().zip(found) {
        if t == 0 {
            continue;
        }
        *truth_size.entry(t).or_default() += 1;
        if f != 0 {
            *found_size.entry(f).or_default() += 1;
            *overlap.entry((t, f)).or_default() += 1;
        }
    }
    let mean = |v: &[(f64, f64)]| -> (f64, f64) {
        let n = v.len().max(1) as f64;
        let w: f64 = v.iter().map(|x| x.1).sum();
        (v.iter().map(|x| x.0).sum::<f64>() / n, v.iter().map(|x| x.0 * x.1).sum::<f64>() / w.max(1.0))
    };
    let mut recall = Vec::new();
    let mut iou = 0.0;
    for (&t, &n) in &truth_size {
        let row = overlap.range((t, 0)..=(t, u32::MAX));
        let best = row.clone().map(|(_, &o)| o).max().unwrap_or(0);
        let best_iou = row.map(|(&(_, f), &o)| o as f64 / (n + found_size[&f] - o) as f64).fold(0.0, f64::max);
        recall.push((best as f64 / n as f64, n as f64));
        iou += best_iou;
    }
    let mut best_of_found: BTreeMap<u32, usize> = BTreeMap::new();
    for (&(_, f), &o) in &overlap {
        let b = best_of_found.entry(f).or_default();
        *b = (*b).max(o);
    }
    let precision: Vec<(f64, f64)> =
        found_size.iter().map(|(f, &n)| (best_of_found[f] as f64 / n as f64, n as f64)).collect();
    let (r, rw) = mean(&recall);
    let (p, pw) = mean(&precision);
    RoomScore {
        true_rooms: truth_size.len(),
        found_rooms: found_size.len(),
        recall: r,
        recall_micro: rw,
        precision: p,
        precision_micro: pw,
        iou: iou / truth_size.len().max(1) as f64,
    }
}

/// The true rooms (numbers of `truth`, `width` pixels a row) that `tests/room_maps/hallways.json`
/// (read as `marked`) marks as hallways of map `name`: the rooms holding its marked pixels
/// (column, row). None where the file does not name the map.
pub fn marked_hallways(marked: &serde_json::Value, name: &str, truth: &[u32], width: usize) -> Vec<u32> {
    let at = |p: &serde_json::Value| truth.get(p[1].as_u64()? as usize * width + p[0].as_u64()? as usize).copied();
    marked["hallways"][name].as_array().into_iter().flatten().filter_map(at).collect()
}

/// Balanced accuracy of telling hallways from rooms over the pixels of true rooms: the mean
/// of the share of hallway pixels found in a hallway and the share of room pixels found in a
/// room (a pixel in no found room counts as wrong for either). `hallways` holds the true
/// rooms (numbers of `truth`) that are hallways; `found_hallway[k]` says whether found room
/// k + 1 is one. NaN where the truth has no hallway or no room.
pub fn hallway_accuracy(truth: &[u32], hallways: &[u32], found: &[u32], found_hallway: &[bool]) -> f64 {
    let (mut hall, mut room) = ([0usize; 2], [0usize; 2]);
    for (&t, &f) in truth.iter().zip(found) {
        if t == 0 {
            continue;
        }
        let said = (f != 0).then(|| found_hallway.get(f as usize - 1).copied().unwrap_or(false));
        if hallways.contains(&t) {
            hall[0] += 1;
            hall[1] += usize::from(said == Some(true));
        } else {
            room[0] += 1;
            room[1] += usize::from(said == Some(false));
        }
    }
    let share = |x: [usize; 2]| if x[0] == 0 { f64::NAN } else { ratio(x[1], x[0]) };
    (share(hall) + share(room)) / 2.0
}

#[cfg(test)]
mod tests {
    use super::convex_hull;

    #[test]
    fn the_hull_keeps_the_corners_and_drops_what_lies_inside_or_on_an_edge() {
        let square = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
        assert_eq!(convex_hull(square), vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]);
        assert_eq!(convex_hull(vec![[1.0, 1.0], [0.0, 0.0]]), vec![[0.0, 0.0], [1.0, 1.0]]);
    }
}
