//! Where the cells are served from: a station per cell, along the fronts of the storage
//! faces (cut by the measured pitch or the declared cell width), or per opening of a rack
//! model.

use super::distance;
use super::read::{has, Declared, Faces, LinkRow, Opening};
use crate::geometry::Segment;
use crate::rules::ast::Role;
use crate::vocab::local_number;
use std::collections::{BTreeMap, BTreeSet};

mod runs;

use runs::{phases, rows, runs, Run, Track};

/// Where a station goes: ids for it and its interaction node, the middle of the boundary it
/// is served across, and its position.
pub(super) struct StationAt {
    pub(super) id: String,
    pub(super) access: String,
    pub(super) mid: [f64; 2],
    pub(super) position: [f64; 2],
}

/// A storage face's storage-access boundary on one side: the links across it (to faces of the
/// main networks) share the outward normal of the face's edge they cross.
struct Front {
    normal: [f64; 2],
    /// Every link across it: (link number, serving face, edge end points), in link order.
    links: Vec<(usize, usize, [[f64; 2]; 2])>,
}

impl Front {
    /// The summed length of its edges.
    fn length(&self) -> f64 {
        self.links.iter().map(|(_, _, [p, q])| distance(*p, *q)).sum()
    }

    /// The number and edge midpoint of its longest link (the first in link order of equals).
    fn longest(&self) -> (usize, [f64; 2]) {
        let (number, _, [p, q]) = self
            .links
            .iter()
            .max_by(|a, b| distance(a.2[0], a.2[1]).total_cmp(&distance(b.2[0], b.2[1])).then(b.0.cmp(&a.0)))
            .expect("a front has a link");
        (*number, [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0])
    }

    /// The end points of its edges.
    fn ends(&self) -> impl Iterator<Item = &[f64; 2]> {
        self.links.iter().flat_map(|(_, _, e)| e.iter())
    }

    /// Its direction along the face's boundary, a point on its line, and the span of its
    /// edges along it from that point: (direction, origin, start, end).
    fn span(&self) -> ([f64; 2], [f64; 2], f64, f64) {
        let dir = [-self.normal[1], self.normal[0]];
        let origin = self.longest().1;
        let (t0, t1) = extent(origin, dir, self.ends());
        (dir, origin, t0, t1)
    }
}

/// The least and greatest of how far `points` lie from `origin` in the direction `dir`.
fn extent<'a>(origin: [f64; 2], dir: [f64; 2], points: impl Iterator<Item = &'a [f64; 2]>) -> (f64, f64) {
    points.map(|&p| along(origin, dir, p)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)))
}

/// How far `p` lies from `origin` in the direction `dir`.
fn along(origin: [f64; 2], dir: [f64; 2], p: [f64; 2]) -> f64 {
    (p[0] - origin[0]) * dir[0] + (p[1] - origin[1]) * dir[1]
}

/// Two outward normals of a convex face's edges this close (cosine) lie on one side.
const SAME_SIDE_COS: f64 = 0.995;

/// The width of the cells along the fronts of a region's storage faces: the largest of the
/// fronts' lengths (at least `depth_min`, the least depth of a cell) that at least four in five of them are
/// whole multiples of, within 15 %; none where fewer than eight fronts are that long or no
/// length fits. Where the scanner saw no gap between two stored pallets one face holds both
/// cells, and its front is twice as long as the others.
fn cell_width(fronts: &[f64], depth_min: f64) -> Option<f64> {
    let long: Vec<f64> = fronts.iter().copied().filter(|&l| l >= depth_min).collect();
    if long.len() < 8 {
        return None;
    }
    let fits = |d: f64| {
        let whole = |l: f64| (l / d).round() >= 1.0 && ((l / d) - (l / d).round()).abs() <= 0.15;
        long.iter().filter(|&&l| whole(l)).count() * 5 >= long.len() * 4
    };
    let mut candidates = long.clone();
    candidates.sort_by(|a, b| b.total_cmp(a));
    candidates.into_iter().find(|&d| fits(d))
}

/// A station placed along a run, before it has its ids.
struct Placed {
    serve: usize,
    cell: usize,
    /// The nearest point of the edge it is served across, and where the station is.
    mid: [f64; 2],
    position: [f64; 2],
    /// Where the middle of its cell is: its position, but where the run fronts only part of
    /// the cell, beyond the run's end.
    centre: [f64; 2],
    /// How much of its cell's width the run fronts (metres).
    fronted: f64,
    /// The link it is served across.
    link: usize,
    /// Its front's outward normal (from the cell towards the floor serving it).
    normal: [f64; 2],
    /// Its run's direction and length, and the region's cell pitch, if measured.
    dir: [f64; 2],
    run_length: f64,
    pitch: Option<f64>,
}

/// Where a cell's edge `[p, q]` fronts a sliver of floor that no vehicle reaches (cut finer
/// than a vehicle's passage, by rows of pallet feet before a cell, say), and across the
/// sliver, within `passage_min`, the sliver has an edge on a served face (of `edges`:
/// (served face, edge)): the served face, and the stretch of that edge across from `[p, q]`;
/// of several, the longest stretch.
fn across_sliver(edges: &[(usize, Segment)], [p, q]: Segment, passage_min: f64) -> Option<(usize, Segment)> {
    let length = distance(p, q);
    let dir = [(q[0] - p[0]) / length, (q[1] - p[1]) / length];
    edges
        .iter()
        .filter_map(|&(g, [u, v])| {
            let l = distance(u, v);
            let e = [(v[0] - u[0]) / l, (v[1] - u[1]) / l];
            let off = ((p[0] - u[0]) * e[1] - (p[1] - u[1]) * e[0]).abs();
            if !(l > 0.0 && (dir[0] * e[0] + dir[1] * e[1]).abs() >= SAME_SIDE_COS && off <= passage_min) {
                return None;
            }
            let (a, b) = (along(u, e, p), along(u, e, q));
            let (lo, hi) = (a.min(b).max(0.0), a.max(b).min(l));
            let at = |t: f64| [u[0] + t * e[0], u[1] + t * e[1]];
            (hi > lo).then(|| (g, [at(lo), at(hi)], hi - lo))
        })
        .max_by(|x, y| x.2.total_cmp(&y.2))
        .map(|(g, e, _)| (g, e))
}

/// Stations of storage faces: one per face, served across its longest storage-access front
/// (the sum of its collinear storage-access edges). A face served from both sides as well,
/// and two cells deep — a double rack that no line split along its flue, or two empty cells
/// back to back seen as one — holds a cell behind each front, half way to its centroid. A
/// front that is k cells of its region long ([`cell_width`]) holds k cells side by side. A
/// front narrower than the declared opening with the face's centroid more than a cell deep
/// behind it — the end of a rack's flue — holds none.
/// Where the region's cell pitch was measured on the grid (`sm:cellPitch`, see
/// [`crate::pitch`]), the cells are what the pitch cuts a run of fronts into, however many
/// faces the decomposition cut them into: each face is served across the front of the
/// longest run it is on, and a run holds a cell wherever it fronts at least
/// `min_fronted` ([`RouteParams`](crate::params::RouteParams)) of one of the cells that
/// [`phases`] places along it; without a whole run
/// in the region, a run k pitches long holds k cells. A face fronting a sliver of floor no
/// vehicle reaches is served across the sliver ([`across_sliver`]). In a region without a
/// pitch a front k cells long holds k stations, the cell width being the rule file's
/// (`declared`) or else the one the fronts' lengths say ([`cell_width`]). The least opening,
/// cell depth and passage are the rule file's (`declared`), none where it states none.
/// Each station is served across the link at the middle of its stretch of front. Returns
/// (serving face, storage face, where); `served` maps the faces of the main networks to
/// their nodes.
pub(super) fn face_stations(
    faces: &Faces,
    links: &[LinkRow],
    served: &BTreeMap<usize, usize>,
    pitches: &Pitches,
    declared: &Declared,
) -> Vec<(usize, usize, StationAt)> {
    let pitch = |cell: usize| measured(faces, pitches, cell).map(|&(p, _)| p);
    let fronts = storage_fronts(faces, links, served, pitches, declared);
    let chosen = chosen_fronts(&fronts, faces, pitches, declared);
    let widths = region_widths(&chosen, faces, declared);
    // runs of the chosen fronts where the region has a pitch; elsewhere each front is its own
    let both: BTreeSet<usize> = chosen.iter().filter(|(_, fs)| fs.len() > 1).map(|(c, _)| *c).collect();
    let ordered = chosen.iter().flat_map(|(c, fs)| fs.iter().map(move |f| (*c, *f)));
    let (joined, single): (Vec<_>, Vec<_>) =
        ordered.enumerate().map(|(order, (c, f))| (order, c, f)).partition(|(_, c, _)| pitch(*c).is_some());
    let gap = declared.route.front_gap_m;
    let mut all_runs = rows(runs(joined, gap), declared.passage_min, gap);
    all_runs.extend(single.into_iter().map(|item| Run { fronts: vec![item] }));
    all_runs.sort_by_key(|r| r.fronts[0].0);
    let tracks: Vec<Option<Track>> = all_runs
        .iter()
        .map(|r| {
            let first = r.fronts[0].1;
            measured(faces, pitches, first).map(|&m| Track::of(r, faces[&first].1.region, m))
        })
        .collect();
    let phases = phases(&tracks, &declared.route);
    let mut placed: Vec<Placed> = Vec::new();
    for ((run, track), phase) in all_runs.iter().zip(&tracks).zip(phases) {
        let first = run.fronts[0].1;
        // the grid's pitch, else the rule file's width, else the fronts' lengths
        let width = pitch(first).or(declared.cell_width).or(widths[&faces[&first].1.region]);
        let span = run.span();
        let cells = cells_along(track.as_ref(), phase, width, span, declared.route.min_fronted);
        placed.extend(cells.into_iter().filter_map(|cell| place(faces, run, span, pitch(first), &both, cell)));
    }
    named(one_per_cell(placed, declared))
}

/// The pitch and racks' direction of each region where the cell pitch was measured.
type Pitches = BTreeMap<usize, (f64, [f64; 2])>;

/// The pitch and racks' direction of `cell`'s region, where measured.
fn measured<'a>(faces: &Faces, pitches: &'a Pitches, cell: usize) -> Option<&'a (f64, [f64; 2])> {
    faces[&cell].1.region.and_then(|r| pitches.get(&r))
}

/// Each storage face's storage-access fronts, side by side: its links to floor of the main
/// networks (`served` maps their faces to nodes), or across a sliver of floor no vehicle
/// reaches; where the racks' direction is measured, those along it.
fn storage_fronts(
    faces: &Faces,
    links: &[LinkRow],
    served: &BTreeMap<usize, usize>,
    pitches: &Pitches,
    declared: &Declared,
) -> BTreeMap<usize, Vec<Front>> {
    let mut fronts: BTreeMap<usize, Vec<Front>> = BTreeMap::new();
    let gives = |f: usize| has(faces, f, Role::StorageAccess) && served.contains_key(&f);
    // floor giving storage access that no vehicle reaches, and its edges on faces that do
    let mut slivers: BTreeMap<usize, Vec<(usize, Segment)>> = BTreeMap::new();
    for l in links {
        if let ([a, b], [p, q, ..]) = (l.faces, l.edge.as_slice()) {
            for (s, g) in [(a, b), (b, a)] {
                if has(faces, s, Role::StorageAccess) && !served.contains_key(&s) && gives(g) {
                    slivers.entry(s).or_default().push((g, [*p, *q]));
                }
            }
        }
    }
    for l in links.iter().filter(|l| l.connectivity == "storage_access") {
        let [a, b] = l.faces;
        let [p, q] = match l.edge.as_slice() {
            [p, q, ..] => [*p, *q],
            _ => continue,
        };
        let beyond = |s: usize| slivers.get(&s).and_then(|edges| across_sliver(edges, [p, q], declared.passage_min));
        let (cell, from_face, [p, q]) = if has(faces, a, Role::Storage) && gives(b) {
            (a, b, [p, q])
        } else if has(faces, b, Role::Storage) && gives(a) {
            (b, a, [p, q])
        } else if let Some((g, e)) = beyond(b).filter(|_| has(faces, a, Role::Storage)) {
            (a, g, e)
        } else if let Some((g, e)) = beyond(a).filter(|_| has(faces, b, Role::Storage)) {
            (b, g, e)
        } else {
            continue;
        };
        let length = distance(p, q);
        if length <= 0.0 {
            continue;
        }
        // where the racks' direction is known, cells open onto the aisles along them; a rack's
        // end faces the cross aisle, and the cells at the end open onto their aisles too
        let axis = measured(faces, pitches, cell).map(|&(_, a)| a);
        if axis.is_some_and(|a| ((q[0] - p[0]) * a[0] + (q[1] - p[1]) * a[1]).abs() < SAME_SIDE_COS * length) {
            continue;
        }
        let mid = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
        let c = faces[&cell].1.centroid;
        let mut normal = [(p[1] - q[1]) / length, (q[0] - p[0]) / length];
        if (mid[0] - c[0]) * normal[0] + (mid[1] - c[1]) * normal[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        let across = (local_number(&l.iri), from_face, [p, q]);
        let sides = fronts.entry(cell).or_default();
        match sides.iter_mut().find(|f| f.normal[0] * normal[0] + f.normal[1] * normal[1] > SAME_SIDE_COS) {
            Some(f) => f.links.push(across),
            None => sides.push(Front { normal, links: vec![across] }),
        }
    }
    fronts
}

/// Each storage face's main front (on the longest run where the region has a pitch, then
/// the longest) and, where the face is two cells deep, the one opposite; none for the end
/// of a rack's flue.
fn chosen_fronts<'a>(
    fronts: &'a BTreeMap<usize, Vec<Front>>,
    faces: &Faces,
    pitches: &Pitches,
    declared: &Declared,
) -> Vec<(usize, Vec<&'a Front>)> {
    // how long a run each front is on, where the region has a pitch
    let mut run_length: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    let with_pitch = fronts.iter().filter(|(c, _)| measured(faces, pitches, **c).is_some());
    let all: Vec<(usize, usize, &Front)> =
        with_pitch.flat_map(|(&c, sides)| sides.iter().enumerate().map(move |(side, f)| (side, c, f))).collect();
    let gap = declared.route.front_gap_m;
    for r in rows(runs(all, gap), declared.passage_min, gap) {
        let (_, _, t0, t1) = r.span();
        for &(side, c, _) in &r.fronts {
            run_length.insert((c, side), t1 - t0);
        }
    }
    let mut chosen: Vec<(usize, Vec<&Front>)> = Vec::new();
    for (&cell, sides) in fronts {
        let reach = |f: &Front| {
            let side = sides.iter().position(|g| std::ptr::eq(g, f)).expect("a front of its face");
            run_length.get(&(cell, side)).copied().unwrap_or(0.0)
        };
        let better = |f: &&Front, g: &&Front| {
            reach(f)
                .total_cmp(&reach(g))
                .then(f.length().total_cmp(&g.length()))
                .then(g.longest().0.cmp(&f.longest().0))
        };
        let Some(main) = sides.iter().max_by(better) else { continue };
        // a rack's flue, or a sliver running into the rack, opens onto the aisle at its end,
        // too narrow for a pallet and far from its middle; the cells along it have their own
        // fronts
        let behind = |p: [f64; 2]| along(main.longest().1, main.normal, p).abs();
        if main.length() < declared.opening_min && behind(faces[&cell].1.centroid) > declared.cell_depth_min {
            continue;
        }
        let opposite = sides
            .iter()
            .filter(|f| f.normal[0] * main.normal[0] + f.normal[1] * main.normal[1] < -SAME_SIDE_COS)
            .filter(|f| behind(f.longest().1) >= 2.0 * declared.cell_depth_min)
            .max_by(better);
        chosen.push((cell, std::iter::once(main).chain(opposite).collect()));
    }
    chosen
}

/// The width of the cells of each region, as the lengths of its faces' main fronts say
/// ([`cell_width`]).
fn region_widths(
    chosen: &[(usize, Vec<&Front>)],
    faces: &Faces,
    declared: &Declared,
) -> BTreeMap<Option<usize>, Option<f64>> {
    let mut per_region: BTreeMap<Option<usize>, Vec<f64>> = BTreeMap::new();
    for (cell, fs) in chosen {
        let (_, _, t0, t1) = fs[0].span();
        per_region.entry(faces[cell].1.region).or_default().push(t1 - t0);
    }
    per_region.into_iter().map(|(r, lengths)| (r, cell_width(&lengths, declared.cell_depth_min))).collect()
}

/// The cells along a run of span `(dir, origin, t0, t1)`: (where along it the station goes,
/// where its cell's middle is, how much of the cell the run fronts). Where the region has a
/// pitch (`track`) and the cells a place along it (`phase`), a station for each cell the run
/// fronts enough of, in the cell's middle or, where it fronts only part of it, at the run's
/// end; else k stations evenly along a run k cells of `width` long.
fn cells_along(
    track: Option<&Track>,
    phase: Option<f64>,
    width: Option<f64>,
    (dir, origin, t0, t1): ([f64; 2], [f64; 2], f64, f64),
    min_fronted: f64,
) -> Vec<(f64, f64, f64)> {
    let at = |t: f64| [origin[0] + t * dir[0], origin[1] + t * dir[1]];
    match (track, phase) {
        (Some(tr), Some(phase)) => {
            let (p, sign) = (tr.pitch, dir[0] * tr.axis[0] + dir[1] * tr.axis[1]);
            let start = along([0.0, 0.0], tr.axis, at(t0));
            let first_cell = ((tr.s0 - phase) / p).floor() as i64;
            let last_cell = ((tr.s1 - phase) / p).floor() as i64;
            (first_cell..=last_cell)
                .filter_map(|i| {
                    let b = phase + i as f64 * p;
                    let fronted = tr.s1.min(b + p) - tr.s0.max(b);
                    let centre = t0 + (b + p / 2.0 - start) * sign;
                    (fronted >= min_fronted * p).then(|| (centre.clamp(t0, t1), centre, fronted))
                })
                .collect()
        }
        _ => {
            let k = match width {
                Some(w) if t1 - t0 >= 1.5 * w => ((t1 - t0) / w).round() as usize,
                _ => 1,
            };
            let step = (t1 - t0) / k as f64;
            (0..k).map(|j| t0 + (j as f64 + 0.5) * step).map(|t| (t, t, step)).collect()
        }
    }
}

/// The station of a cell along `run` (of span `(dir, origin, t0, t1)`, in a region of cell
/// pitch `pitch`, if measured) at `(t, centre_t, fronted)` ([`cells_along`]): served across
/// the link nearest to it, its position as far behind the front as the face's centroid (half
/// as far in a face two cells deep, one of `both`).
fn place(
    faces: &Faces,
    run: &Run,
    (dir, origin, t0, t1): ([f64; 2], [f64; 2], f64, f64),
    pitch: Option<f64>,
    both: &BTreeSet<usize>,
    (t, centre_t, fronted): (f64, f64, f64),
) -> Option<Placed> {
    let at = |t: f64| [origin[0] + t * dir[0], origin[1] + t * dir[1]];
    // the point of an edge nearest to `t` along the run, and how far it is
    let reach = |e: &Segment| {
        let (a, b) = (along(origin, dir, e[0]), along(origin, dir, e[1]));
        let nearest = t.clamp(a.min(b), a.max(b));
        (nearest, (nearest - t).abs())
    };
    let candidates = run.fronts.iter().flat_map(|(_, c, f)| f.links.iter().map(move |l| (*c, *f, l)));
    let (cell, f, &(number, from_face, ref edge)) =
        candidates.min_by(|x, y| reach(&x.2 .2).1.total_cmp(&reach(&y.2 .2).1).then(x.2 .0.cmp(&y.2 .0)))?;
    // from the middle of the front to the centroid: to the middle of the cell behind it
    let (fdir, forigin, f0, f1) = f.span();
    let middle = [forigin[0] + (f0 + f1) / 2.0 * fdir[0], forigin[1] + (f0 + f1) / 2.0 * fdir[1]];
    let centroid = faces[&cell].1.centroid;
    let inward = if both.contains(&cell) { 0.5 } else { 1.0 };
    let offset = [(centroid[0] - middle[0]) * inward, (centroid[1] - middle[1]) * inward];
    // a row's fronts (where the region has a pitch) lie on lines a step apart: onto the line
    // through `on`
    let onto = |p: [f64; 2], on: [f64; 2]| match pitch {
        Some(_) => {
            let step = along(p, f.normal, on);
            [p[0] + step * f.normal[0], p[1] + step * f.normal[1]]
        }
        None => p,
    };
    let (c, m) = (onto(at(t), middle), onto(at(centre_t), middle));
    Some(Placed {
        serve: from_face,
        cell,
        mid: onto(at(reach(edge).0), edge[0]),
        position: [c[0] + offset[0], c[1] + offset[1]],
        centre: [m[0] + offset[0], m[1] + offset[1]],
        fronted,
        link: number,
        normal: f.normal,
        dir,
        run_length: t1 - t0,
        pitch,
    })
}

/// One station per cell: where the pitch says where cells are, two runs can front one cell:
/// a run cut short where it steps back behind a sliver of floor, and the run behind the
/// sliver; or a face at a rack's end, served only across the end. The run fronting more of
/// it, then the longer run, keeps it. Runs facing opposite ways front the two cells of a
/// double rack, back to back across its flue, however near each other their stations come.
fn one_per_cell(placed: Vec<Placed>, declared: &Declared) -> Vec<Placed> {
    let mut order: Vec<usize> = (0..placed.len()).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (&placed[i], &placed[j]);
        b.fronted.total_cmp(&a.fronted).then(b.run_length.total_cmp(&a.run_length)).then(i.cmp(&j))
    });
    let mut keep = vec![true; placed.len()];
    let mut kept: Vec<usize> = Vec::new();
    for i in order {
        if placed[i].pitch.is_some() {
            let same_cell = |&k: &usize| {
                let (a, b) = (&placed[i], &placed[k]);
                let d = [a.centre[0] - b.centre[0], a.centre[1] - b.centre[1]];
                let e = [a.position[0] - b.position[0], a.position[1] - b.position[1]];
                let (u, v) = (d[0] * b.dir[0] + d[1] * b.dir[1], e[1] * b.dir[0] - e[0] * b.dir[1]);
                let facing = a.normal[0] * b.normal[0] + a.normal[1] * b.normal[1];
                facing > -SAME_SIDE_COS
                    && b.pitch.is_some_and(|p| {
                        u.abs() < (p + declared.cell_depth_min) / 2.0 && v.abs() < declared.cell_depth_min
                    })
            };
            if kept.iter().any(same_cell) {
                keep[i] = false;
                continue;
            }
        }
        kept.push(i);
    }
    placed.into_iter().zip(keep).filter(|(_, k)| *k).map(|(p, _)| p).collect()
}

/// The stations with their ids: a face with one station is named by it, one with several
/// numbers them.
fn named(placed: Vec<Placed>) -> Vec<(usize, usize, StationAt)> {
    let mut count: BTreeMap<usize, usize> = BTreeMap::new();
    for p in &placed {
        *count.entry(p.cell).or_default() += 1;
    }
    let mut n: BTreeMap<usize, usize> = BTreeMap::new();
    placed
        .into_iter()
        .map(|p| {
            let (cell, link) = (p.cell, p.link);
            let (id, access) = if count[&cell] > 1 {
                let k = n.entry(cell).or_default();
                *k += 1;
                (format!("{cell}-{}", *k - 1), format!("{link}-{}", *k - 1))
            } else {
                (format!("{cell}"), format!("{link}"))
            };
            (p.serve, cell, StationAt { id, access, mid: p.mid, position: p.position })
        })
        .collect()
}

/// Stations of parallel rack openings closer than this (metres) serve one cell, from its
/// front and from behind: each lies `access_depth_m` into the cell, so those of a cell up to
/// 2 · access_depth_m + 0.5 m deep (1.5 m at the defaults) fall within it, while those of the
/// cells beside it or back to back with it lie farther.
const SAME_CELL_M: f64 = 0.5;

/// Rack models know where each cell opens onto its aisle: a station per opening with a
/// storage face on one side and, fronting it on the other, a face giving storage access in a
/// main network, however finely the decomposition cut the cell. A thin flue fronts no
/// opening; but where an empty cell behind a cell is seen through, floor fronts the cell's
/// back too: of a cell's openings, the one onto the larger storage-access face, its aisle,
/// serves it. A station lies `depth` metres into its cell. Returns (serving face, storage
/// face, where), in the openings' order.
pub(super) fn opening_stations(
    faces: &Faces,
    openings: Vec<Opening>,
    served: &BTreeMap<usize, usize>,
    depth: f64,
) -> Vec<(usize, usize, StationAt)> {
    let mut candidates = Vec::new();
    for o in openings {
        let serve = o.fronts.iter().copied().find(|&f| has(faces, f, Role::StorageAccess) && served.contains_key(&f));
        let cell = o.faces.iter().copied().find(|&f| has(faces, f, Role::Storage));
        let (Some(serve), Some(cell)) = (serve, cell) else { continue };
        let mid = [(o.ends[0][0] + o.ends[1][0]) / 2.0, (o.ends[0][1] + o.ends[1][1]) / 2.0];
        // the cell's side of the opening, a little way in
        let along = [o.ends[1][0] - o.ends[0][0], o.ends[1][1] - o.ends[0][1]];
        let len = along[0].hypot(along[1]).max(1e-9);
        let unit = [along[0] / len, along[1] / len];
        let mut normal = [-unit[1], unit[0]];
        let towards = faces[&cell].1.centroid;
        if (towards[0] - mid[0]) * normal[0] + (towards[1] - mid[1]) * normal[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        let position = [mid[0] + depth * normal[0], mid[1] + depth * normal[1]];
        candidates.push((serve, cell, StationAt { id: o.id.clone(), access: o.id, mid, position }, unit));
    }
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    order.sort_by(|&i, &j| faces[&candidates[j].0].1.area.total_cmp(&faces[&candidates[i].0].1.area).then(i.cmp(&j)));
    let mut keep = vec![false; candidates.len()];
    for i in order {
        let (_, _, s, unit) = &candidates[i];
        // stations a little way into a cell from its front and from behind it (its back
        // pillars, or those of the rack behind across the flue) lie closer than
        // [`SAME_CELL_M`]; those of the cells beside it or back to back with it do not
        let same_cell = |(k, _): (usize, &bool)| {
            let (_, _, t, u) = &candidates[k];
            (unit[0] * u[1] - unit[1] * u[0]).abs() < crate::landmarks::PARALLEL_SIN
                && distance(s.position, t.position) < SAME_CELL_M
        };
        keep[i] = !keep.iter().enumerate().filter(|(_, &k)| k).any(same_cell);
    }
    candidates.into_iter().zip(keep).filter(|(_, k)| *k).map(|((serve, cell, at, _), _)| (serve, cell, at)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RouteParams;

    #[test]
    fn cell_width_is_the_length_most_fronts_are_multiples_of() {
        // single cells, cells two to a face, and slivers at the rack ends
        let mut fronts = vec![2.7, 2.68, 2.71, 2.69, 2.7, 2.72, 5.4, 5.38, 5.41, 5.4, 0.3, 0.2];
        assert_eq!(cell_width(&fronts, 0.8), Some(2.72));
        // a hall of faces two cells long throughout: no smaller length to go by
        assert_eq!(cell_width(&[5.4; 10], 0.8), Some(5.4));
        // too few fronts, or lengths without a common width
        assert_eq!(cell_width(&fronts[..7], 0.8), None);
        fronts = vec![1.0, 1.7, 2.9, 3.6, 4.1, 4.9, 6.3, 7.4, 8.8, 9.5];
        assert_eq!(cell_width(&fronts, 0.8), None);
    }

    /// A front of one link along `[p, q]`, facing `normal`.
    fn front(p: [f64; 2], q: [f64; 2], normal: [f64; 2]) -> Front {
        Front { normal, links: vec![(0, 0, [p, q])] }
    }

    #[test]
    fn fronts_on_a_line_through_a_rounding_boundary_make_one_run() {
        // x = 3.955 rounds to 3.95 or 3.96 by the last bit; the fronts meet end to end
        let (a, b) = (3.955 - 1e-12, 3.955 + 1e-12);
        let fs = [front([a, 0.0], [a, 1.0], [1.0, 0.0]), front([b, 1.0], [b, 2.5], [1.0, 0.0])];
        let gap = RouteParams::default().front_gap_m;
        let joined = runs(fs.iter().enumerate().map(|(i, f)| (i, i, f)).collect(), gap);
        assert_eq!(joined.len(), 1);
        // the rack's other side faces the other way, and a front a step behind is another line
        let others = [fs[0].links[0].2, fs[1].links[0].2];
        let back = front(others[0][0], others[0][1], [-1.0, 0.0]);
        let behind = front([a - 0.4, 2.5], [a - 0.4, 3.0], [1.0, 0.0]);
        let items = vec![(0, 0, &fs[0]), (1, 1, &back), (2, 2, &behind)];
        assert_eq!(runs(items, gap).len(), 3);
    }

    #[test]
    fn cells_begin_where_most_whole_runs_say() {
        let track = |s0: f64, s1: f64, across: f64| {
            Some(Track { region: Some(0), pitch: 2.7, axis: [0.0, 1.0], s0, s1, across })
        };
        // two racks of five cells from 1.5 m, and a stretch cut short at both ends that is
        // two pitches long by chance (a boundary at 1.8 m) beside them
        let mut tracks =
            vec![track(1.5, 15.0, 0.0), track(1.5, 15.0, -6.0), track(1.8, 7.2, -3.0), track(4.0, 9.0, 3.0)];
        // beyond a cross aisle, a rack of five cells from -15.2 m, and a stretch beside it along
        // the racks whose nearest whole runs across lie beyond the cross aisle
        tracks.extend([track(-15.2, -1.7, 6.0), track(-6.0, -4.0, 0.0)]);
        let phases = phases(&tracks, &RouteParams::default());
        for (p, want) in phases.iter().zip([1.5, 1.5, 1.5, 1.5, 1.0, 1.0]) {
            assert!((p.unwrap() - want).abs() < 1e-9, "{phases:?}");
        }
        // without whole runs there is nothing to go by
        assert_eq!(super::phases(&[track(4.0, 9.0, 3.0), None], &RouteParams::default()), vec![None, None]);
    }

    #[test]
    fn a_sliver_before_a_cell_is_looked_across() {
        // a cell's edge at x = 9.2 behind a sliver 0.35 m wide, whose edge on the aisle, at
        // x = 9.55, runs along two cells
        let edges = [(7, [[9.55, -15.0], [9.55, -9.6]]), (8, [[9.2, -15.2], [9.55, -15.2]])];
        let (g, [p, q]) = across_sliver(&edges, [[9.2, -14.6], [9.2, -13.1]], 0.5).unwrap();
        assert_eq!(g, 7);
        assert!(distance(p, [9.55, -14.6]) < 1e-9 && distance(q, [9.55, -13.1]) < 1e-9, "{p:?} {q:?}");
        // a sliver too wide to be one, or an edge beyond the aisle's
        assert!(across_sliver(&edges, [[8.9, -14.6], [8.9, -13.1]], 0.5).is_none());
        assert!(across_sliver(&edges, [[9.2, -9.5], [9.2, -8.0]], 0.5).is_none());
    }
}
