//! Runs of storage fronts: fronts on one line end to end, joined into rows across slivers of
//! floor, and where a region's cells begin along them.

use super::{along, extent, Front, SAME_SIDE_COS};
use crate::disjoint::Disjoint;
use crate::params::RouteParams;
use std::collections::BTreeMap;

/// A stretch of a rack's front: fronts of storage faces on one line, facing one way, end to
/// end, each with its face and its place in the order stations are made in.
pub(super) struct Run<'a> {
    pub(super) fronts: Vec<RunFront<'a>>,
}

/// A front in a run: (its place in the order stations are made in, its face, the front).
pub(super) type RunFront<'a> = (usize, usize, &'a Front);

/// A front with its span along its line.
type Spanned<'a> = (f64, f64, RunFront<'a>);

/// A run of a region with a cell pitch, along the region's racks.
pub(super) struct Track {
    pub(super) region: Option<usize>,
    pub(super) pitch: f64,
    pub(super) axis: [f64; 2],
    /// The span of its edges along `axis` (from the map's origin).
    pub(super) s0: f64,
    pub(super) s1: f64,
    /// How far it lies across `axis`.
    pub(super) across: f64,
}

impl Track {
    pub(super) fn of(run: &Run, region: Option<usize>, (pitch, axis): (f64, [f64; 2])) -> Self {
        let (s0, s1) = extent([0.0, 0.0], axis, run.ends());
        let across = along([0.0, 0.0], [-axis[1], axis[0]], run.fronts[0].2.longest().1);
        Track { region, pitch, axis, s0, s1, across }
    }

    /// Whether it is a whole number of pitches long (within `tolerance`, a share of the
    /// pitch), two at least: a stretch of a rack from one boundary of cells (or the rack's
    /// end) to another.
    fn whole(&self, tolerance: f64) -> bool {
        let n = (self.s1 - self.s0) / self.pitch;
        n.round() >= 2.0 && (n - n.round()).abs() <= tolerance
    }
}

/// Where the cells along each run begin (along its region's racks, modulo the pitch), where
/// the region has a pitch. A run of whole pitches begins at a boundary of cells, or seems to:
/// one cut short at both ends can come out whole by chance. So each whole run of the region
/// beside the run along the racks (overlapping it; any whole run where none does) votes for
/// where its cells begin, by its length, less the farther it lies (across the racks and
/// along them, over `phase_reach_m`); votes within `whole_pitch` of each other agree, and
/// a run takes the place most votes agree on. None where the region has no whole run.
pub(super) fn phases(tracks: &[Option<Track>], p: &RouteParams) -> Vec<Option<f64>> {
    let whole: Vec<(&Track, f64)> = tracks
        .iter()
        .flatten()
        .filter(|t| t.whole(p.whole_pitch))
        .map(|q| {
            let n = ((q.s1 - q.s0) / q.pitch).round();
            (q, ((q.s0 + q.s1 - n * q.pitch) / 2.0).rem_euclid(q.pitch))
        })
        .collect();
    tracks
        .iter()
        .map(|t| {
            let t = t.as_ref()?;
            let gap = |q: &Track| q.s0.max(t.s0) - q.s1.min(t.s1);
            let vote = |&(q, phase): &(&Track, f64)| {
                let far = (q.across - t.across).abs() + gap(q).max(0.0);
                (phase, (q.s1 - q.s0) * (-far / p.phase_reach_m).exp())
            };
            let here = whole.iter().filter(|(q, _)| q.region == t.region);
            // racks beyond a cross aisle are other racks, their cells begun elsewhere: the runs
            // beside this one along the racks say, where there are any
            let beside: Vec<(f64, f64)> = here.clone().filter(|(q, _)| gap(q) < 0.0).map(vote).collect();
            most_agreed(
                if beside.is_empty() { here.map(vote).collect() } else { beside },
                t.pitch,
                p.whole_pitch * t.pitch,
            )
        })
        .collect()
}

/// Of `votes` (where along the pitch, weight), the place with the most weight within
/// `tolerance` (metres) of it around the pitch (the first of equals, in the order given).
fn most_agreed(votes: Vec<(f64, f64)>, pitch: f64, tolerance: f64) -> Option<f64> {
    // the votes by place, once a pitch before and once after as well, and their running sum
    let mut around: Vec<(f64, f64)> =
        votes.iter().flat_map(|&(a, w)| [(a - pitch, w), (a, w), (a + pitch, w)]).collect();
    around.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut sum = vec![0.0];
    for (_, w) in &around {
        sum.push(sum.last().copied().unwrap_or(0.0) + w);
    }
    let support = |a: f64| {
        let lo = around.partition_point(|(b, _)| *b < a - tolerance);
        let hi = around.partition_point(|(b, _)| *b <= a + tolerance);
        sum[hi] - sum[lo]
    };
    let best = votes.iter().map(|&(a, _)| (a, support(a))).reduce(|x, y| if y.1 > x.1 { y } else { x });
    best.map(|(a, _)| a)
}

impl Run<'_> {
    /// The end points of its fronts' edges.
    pub(super) fn ends(&self) -> impl Iterator<Item = &[f64; 2]> {
        self.fronts.iter().flat_map(|(_, _, f)| f.ends())
    }

    /// Its direction, a point on its line, and the span of its edges along it from that point.
    pub(super) fn span(&self) -> ([f64; 2], [f64; 2], f64, f64) {
        let (dir, origin, _, _) = self.fronts[0].2.span();
        let (t0, t1) = extent(origin, dir, self.ends());
        (dir, origin, t0, t1)
    }
}

/// Fronts whose lines' normals are closer than this (cosine) and whose distances from the
/// origin differ by less than [`SAME_LINE_M`] lie on one line.
const SAME_LINE_COS: f64 = 1.0 - 1e-6;

/// See [`SAME_LINE_COS`] (metres).
const SAME_LINE_M: f64 = 0.005;

/// Joins fronts (order, face, front) into runs: those facing one way on one line (within
/// [`SAME_LINE_COS`] and [`SAME_LINE_M`]) whose spans meet within `gap` metres; runs in the
/// order of their first front.
pub(super) fn runs<'a>(fronts: Vec<RunFront<'a>>, gap: f64) -> Vec<Run<'a>> {
    // by line (its normal, its distance from the origin): each front's span along it, from
    // the line's foot. Lines are matched within a tolerance, not by rounding, which parts
    // the fronts of a line lying on a rounding boundary.
    let mut lines: Vec<([f64; 2], f64, Vec<Spanned<'a>>)> = Vec::new();
    let mut by_rho: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    let mm = |rho: f64| (rho * 1e3).round() as i64;
    for item in fronts {
        let f = item.2;
        let (dir, origin, t0, t1) = f.span();
        let rho = origin[0] * f.normal[0] + origin[1] * f.normal[1];
        let reach = (SAME_LINE_M * 1e3).ceil() as i64;
        let same = by_rho.range(mm(rho) - reach..=mm(rho) + reach).flat_map(|(_, ls)| ls.iter().copied()).find(|&i| {
            let (n, r, _) = &lines[i];
            n[0] * f.normal[0] + n[1] * f.normal[1] > SAME_LINE_COS && (r - rho).abs() < SAME_LINE_M
        });
        let i = same.unwrap_or_else(|| {
            lines.push((f.normal, rho, Vec::new()));
            by_rho.entry(mm(rho)).or_default().push(lines.len() - 1);
            lines.len() - 1
        });
        // positions along the line from its foot, the same for every front on it
        let (normal, rho) = (lines[i].0, lines[i].1);
        let foot = [rho * normal[0], rho * normal[1]];
        let shift = along(foot, dir, origin);
        lines[i].2.push((t0 + shift, t1 + shift, item));
    }
    let mut out: Vec<Run<'a>> = Vec::new();
    for (_, _, mut on_line) in lines {
        on_line.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2 .0.cmp(&b.2 .0)));
        let mut end = f64::NEG_INFINITY;
        for (t0, t1, item) in on_line {
            if t0 <= end + gap {
                out.last_mut().expect("a run on this line").fronts.push(item);
                end = end.max(t1);
            } else {
                out.push(Run { fronts: vec![item] });
                end = t1;
            }
        }
    }
    for r in &mut out {
        r.fronts.sort_by_key(|(order, _, _)| *order);
    }
    out.sort_by_key(|r| r.fronts[0].0);
    out
}

/// Joins runs into rows: those facing one way whose lines lie within `passage_min` (the
/// narrowest way a vehicle passes) of
/// each other and whose spans meet within `gap` metres. A rack's front steps back and forth
/// where pallets stand back from it, behind a sliver of floor; the cells along it are one row
/// all the same. Rows in the order of their first front.
pub(super) fn rows(runs: Vec<Run<'_>>, passage_min: f64, gap: f64) -> Vec<Run<'_>> {
    // each run's normal, line (distance from the origin) and span along it from its foot
    let lines: Vec<([f64; 2], f64, f64, f64)> = runs
        .iter()
        .map(|r| {
            let (dir, origin, t0, t1) = r.span();
            let n = r.fronts[0].2.normal;
            let shift = along([0.0, 0.0], dir, origin);
            (n, origin[0] * n[0] + origin[1] * n[1], t0 + shift, t1 + shift)
        })
        .collect();
    let mut by_line: Vec<usize> = (0..runs.len()).collect();
    by_line.sort_by(|&i, &j| lines[i].1.total_cmp(&lines[j].1).then(i.cmp(&j)));
    let mut sets = Disjoint::new(runs.len());
    for (k, &i) in by_line.iter().enumerate() {
        let (n, rho, s0, s1) = lines[i];
        for &j in by_line[k + 1..].iter().take_while(|&&j| lines[j].1 - rho <= passage_min) {
            let (m, _, u0, u1) = lines[j];
            if n[0] * m[0] + n[1] * m[1] > SAME_SIDE_COS && s0.max(u0) - s1.min(u1) <= gap {
                sets.join(i, j);
            }
        }
    }
    let mut joined: BTreeMap<usize, Vec<RunFront<'_>>> = BTreeMap::new();
    for (i, r) in runs.into_iter().enumerate() {
        joined.entry(sets.root(i)).or_default().extend(r.fronts);
    }
    let mut out: Vec<Run<'_>> = joined.into_values().map(|fronts| Run { fronts }).collect();
    for r in &mut out {
        r.fronts.sort_by_key(|(order, _, _)| *order);
    }
    out.sort_by_key(|r| r.fronts[0].0);
    out
}
