//! The pitch of a region's pallet cells along its racks, measured on the occupancy grid after
//! the rules have said which faces are storage (issue #7).
//!
//! At pallet-foot height the lines of the decomposition fall wherever the rows of feet put
//! them, not on the uprights between cells, so a cell is several faces whose fronts say
//! nothing of where one cell ends. The grid does: along a rack the uprights stand at every
//! cell boundary, stocked or not, and a stocked cell repeats the feet of the one beside it.
//! The occupancy of the storage faces, read along lines parallel to the region's dominant
//! orientation that reads the most storage (the racks' direction), correlates with itself at
//! the cell pitch and at twice it. The rule file says which pitches to look for
//! ([`PitchRange`]): lags shorter than a cell, at which the feet of one pallet and the
//! pallets of one cell repeat, are left out.
//!
//! The result is a pair of facts, `region/K sm:cellPitch P` (metres) and `sm:cellPitchAxis
//! A` (that orientation, map-frame degrees), in their own named graph, so that the route
//! graph reads them by SPARQL like every other fact it uses.

use crate::decomposition::Decomposition;
use crate::document::DecompositionDoc;
use crate::facts::{double, select, StoreError};
use crate::grid::{is_free, is_occupied, OccupancyGrid};
use crate::params::PitchParams;
use crate::vocab::{sm, PREFIXES};
use oxigraph::model::{GraphName, NamedNode, Quad};
use oxigraph::store::Store;

/// The cell pitches looked for (metres), from the rule file's parameters `cell_pitch_min` and
/// `cell_pitch_max`: a description of the warehouse, not of the method. A rule file without
/// them measures no pitch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchRange {
    pub min_m: f64,
    pub max_m: f64,
}

impl PitchRange {
    pub fn of(program: &crate::rules::Program) -> Option<Self> {
        let (min_m, max_m) = (*program.params.get("cell_pitch_min")?, *program.params.get("cell_pitch_max")?);
        (min_m > 0.0 && max_m > min_m).then_some(PitchRange { min_m, max_m })
    }
}

/// The pooled autocorrelation of `stretches` (each a run of samples one pixel apart) at
/// the lags `wanted` says (up to `hi` pixels): Pearson's r of each stretch against itself
/// shifted, each stretch centred on its own mean and counted at the lags it spans one and a
/// half times. `None` at lags not wanted, where no stretch is that long, or none varies.
fn autocorrelation<S: AsRef<[f64]>>(stretches: &[S], hi: usize, wanted: impl Fn(usize) -> bool) -> Vec<Option<f64>> {
    let mut num = vec![0.0; hi + 1];
    let mut den = vec![0.0; hi + 1];
    for s in stretches {
        let s = s.as_ref();
        let n = s.len();
        let mean = s.iter().sum::<f64>() / n as f64;
        let var = s.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
        if var <= 0.0 {
            continue;
        }
        let c: Vec<f64> = s.iter().map(|v| v - mean).collect();
        for lag in (0..=hi.min(2 * n / 3)).filter(|&l| wanted(l)) {
            num[lag] += c[..n - lag].iter().zip(&c[lag..]).map(|(a, b)| a * b).sum::<f64>();
            den[lag] += (n - lag) as f64 * var;
        }
    }
    num.iter().zip(&den).map(|(n, d)| (*d > 0.0).then(|| n / d)).collect()
}

/// The period (pixels, refined between pixels by a parabola through the peak and its two
/// neighbours) among lags `lo..=hi` of the pooled autocorrelation of `stretches`, and a
/// score: of the local maxima whose double is one too (within a pixel, at least
/// `p.min_double_correlation`), the one with the highest mean of the two, or the shortest
/// of which it is a multiple that scores almost as well (`p.fundamental_share`); the score
/// is that highest mean, either way. A pattern
/// repeating at p correlates at 2p as well; the double of a chance peak does not, and two
/// pallets of one cell repeat within it but not at twice their distance. A pattern repeating
/// at p correlates at 2p, 3p and 4p too, and may more than at p itself: where its uprights
/// are a pixel or two thin, at a multiple whose lag falls on whole pixels; and a long lag is
/// read only on stretches long enough for it, the long runs of stocked cells, which repeat
/// more regularly than short ones. So a multiple and the periods it is a multiple of are
/// compared on the same stretches, those long enough for the multiple's double.
fn period<S: AsRef<[f64]>>(stretches: &[S], lo: usize, hi: usize, p: &PitchParams) -> Option<(f64, f64)> {
    let lo = lo.max(1);
    // a period's lag and its double, each with a pixel either side
    let wanted = |l: usize| (lo - 1..=hi + 1).contains(&l) || (2 * lo - 1..=2 * hi + 1).contains(&l);
    let ac = autocorrelation(stretches, 2 * hi + 1, wanted);
    let at = |i: usize| ac.get(i).copied().flatten();
    let local_max = |i: usize| Some(at(i)? >= at(i - 1)? && at(i)? >= at(i + 1)?);
    let mut candidates: Vec<(usize, f64)> = Vec::new();
    for i in lo..=hi {
        if local_max(i) != Some(true) {
            continue;
        }
        let double = (2 * i - 1..=2 * i + 1).filter(|&j| local_max(j) == Some(true)).filter_map(at).reduce(f64::max);
        let Some(double) = double.filter(|&d| d >= p.min_double_correlation) else { continue };
        candidates.push((i, (at(i).unwrap_or(0.0) + double) / 2.0));
    }
    let best = candidates.iter().copied().reduce(|b, c| if c.1 > b.1 { c } else { b })?;
    // the peaks refined between pixels, within a pixel of a whole multiple: at short lags a
    // pixel for each of k is a share of the lag that other repeats (the rows of a survey's
    // poses, a rack's depth) fall within
    let refined =
        |i: usize| i as f64 + vertex(at(i - 1).unwrap_or(0.0), at(i).unwrap_or(0.0), at(i + 1).unwrap_or(0.0));
    let divides = |j: usize| {
        let k = (best.0 as f64 / j as f64).round();
        k >= 2.0 && (refined(best.0) - k * refined(j)).abs() <= 1.0
    };
    let compared: Vec<usize> = candidates.iter().map(|c| c.0).filter(|&j| j == best.0 || divides(j)).collect();
    let long: Vec<&[f64]> = stretches.iter().map(AsRef::as_ref).filter(|s| 2 * s.len() / 3 > 2 * best.0).collect();
    let near = |l: usize, i: usize| l + 1 >= i && l <= i + 1;
    let fair = autocorrelation(&long, 2 * best.0 + 1, |l| compared.iter().any(|&j| near(l, j) || near(l, 2 * j)));
    let peak = |i: usize| (i - 1..=i + 1).filter_map(|k| fair.get(k).copied().flatten()).reduce(f64::max);
    let fair_score = |j: usize| Some((peak(j)? + peak(2 * j)?) / 2.0);
    // the best lag's score says how periodic the storage is, whichever of its periods is the
    // pitch
    let (i, _) = candidates.iter().copied().find(|&(j, pooled)| {
        j == best.0
            || divides(j) && {
                // on the same stretches where any is long enough and correlates, else as pooled
                let same = fair_score(j).zip(fair_score(best.0)).filter(|&(_, b)| b > 0.0);
                let (a, b) = same.unwrap_or((pooled, best.1));
                a >= p.fundamental_share * b
            }
    })?;
    Some((refined(i), best.1))
}

/// A run of storage samples one pixel apart along a line: how occupied each is
/// ([`occupied_at`]), and whether the scanner saw it free.
#[derive(Default)]
struct Stretch {
    occupied: Vec<f64>,
    free: Vec<bool>,
}

impl AsRef<[f64]> for Stretch {
    fn as_ref(&self) -> &[f64] {
        &self.occupied
    }
}

impl Stretch {
    fn len(&self) -> usize {
        self.occupied.len()
    }

    /// Whether it shows uprights `lag` pixels apart: a place (within a pixel either way)
    /// occupied in at least `share` of its periods and of its empty ones (mostly seen free:
    /// an empty cell, seen through), and the only thing occupied in as many of the empty
    /// ones, of which there is at least one. Uprights stand at every cell boundary, stocked
    /// or not; the pallets of one cell are stocked together, so they repeat at a share of
    /// the pitch, but an empty cell shows none of them; and at a multiple of the pitch the
    /// uprights between are in every empty period too.
    fn has_uprights(&self, lag: f64, share: f64) -> bool {
        let (n, bins) = (self.len(), lag.ceil() as usize);
        let count = (n as f64 / lag).floor() as usize;
        let s = &self.occupied;
        let (mut held, mut seen, mut occupied) =
            (vec![false; count * bins], vec![0usize; count], vec![Vec::new(); count]);
        for t in 0..(count as f64 * lag) as usize {
            let (j, b) = (((t as f64 / lag) as usize).min(count - 1), ((t as f64 % lag) as usize).min(bins - 1));
            // occupied within a pixel either way: a lag between whole pixels drifts along a stretch
            held[j * bins + b] |= s[t.saturating_sub(1)..(t + 2).min(n)].iter().any(|&x| x >= 0.5);
            seen[j] += usize::from(self.free[t]);
            if s[t] >= 0.5 {
                occupied[j].push(b);
            }
        }
        let empty: Vec<usize> = (0..count).filter(|&j| 2.0 * seen[j] as f64 >= lag).collect();
        let enough = |k: usize, of: usize| of > 0 && k as f64 >= share * of as f64;
        let apart = |a: usize, b: usize| a.abs_diff(b).min(bins - a.abs_diff(b));
        (0..bins).any(|b| {
            let held_in = |js: &mut dyn Iterator<Item = usize>| js.filter(|&j| held[j * bins + b]).count();
            let alone = |j: &&usize| held[**j * bins + b] && occupied[**j].iter().all(|&o| apart(o, b) <= 2);
            enough(held_in(&mut (0..count)), count)
                && enough(held_in(&mut empty.iter().copied()), empty.len())
                && enough(empty.iter().filter(alone).count(), empty.len())
        })
    }
}

/// The share of the samples of `stretches` at least `periods` of `lag` (pixels) long that lie
/// on stretches showing uprights at `lag` ([`Stretch::has_uprights`]).
fn lone_upright_share(stretches: &[Stretch], lag: f64, periods: usize, share: f64) -> f64 {
    let (mut upright, mut read) = (0usize, 0usize);
    for s in stretches.iter().filter(|s| s.len() as f64 >= periods as f64 * lag) {
        read += s.len();
        if s.has_uprights(lag, share) {
            upright += s.len();
        }
    }
    if read > 0 {
        upright as f64 / read as f64
    } else {
        0.0
    }
}

/// The pitch the cells repeat at: `lag` (pixels, the autocorrelation's fundamental) or the
/// whole multiple or share of it (within `lo..=hi`) that the uprights say. The pallets of one
/// cell repeat within it, stocked or empty together, and correlate at their spacing as well as
/// the cells do at theirs; a run of cells stocked alike repeats at a few cells' length; only
/// the uprights, which every cell has and which stand alone in an empty one, tell them apart
/// ([`lone_upright_share`]). Where some stand alone at `lag`, it is the pitch; else the share of it
/// where the most do, else the multiple where the most do, if some do. (The pallets' sides,
/// seen through the gaps between them, may stand alone at a share of the pitch too: a
/// share is taken only where the uprights do not show at `lag`.)
fn upright_pitch(stretches: &[Stretch], lag: f64, lo: f64, hi: f64, p: &PitchParams) -> f64 {
    let alone_at = |l: f64| lone_upright_share(stretches, l, p.upright_periods, p.upright_persistence);
    // the first of those where the most stand alone, if enough do
    let most = |ls: &mut dyn Iterator<Item = f64>| {
        ls.map(|l| (l, alone_at(l))).reduce(|a, b| if b.1 > a.1 { b } else { a }).filter(|&(_, u)| u >= p.upright_share)
    };
    if alone_at(lag) >= p.upright_share {
        return lag;
    }
    // each read at the autocorrelation's peak near it: a multiple carries its period's error k
    // times over, and uprights read a few pixels off over a stretch's periods are not held
    let at_peak = |l: f64| peak_near(stretches, l);
    most(&mut (2..).map(|k| lag / k as f64).take_while(|&l| l >= lo).map(at_peak))
        .or_else(|| most(&mut (2..).map(|k| k as f64 * lag).take_while(|&m| m <= hi).map(at_peak)))
        .map_or(lag, |(l, _)| l)
}

/// How far from the middle of three samples one pixel apart the parabola through them peaks
/// (pixels, at most half a pixel; none where it does not bend down).
fn vertex(before: f64, peak: f64, after: f64) -> f64 {
    let curvature = before - 2.0 * peak + after;
    if curvature < 0.0 {
        (0.5 * (before - after) / curvature).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// The peak of the pooled autocorrelation of `stretches` nearest `lag` (within a pixel),
/// refined between pixels: a multiple of a period carries its error k times over.
fn peak_near<S: AsRef<[f64]>>(stretches: &[S], lag: f64) -> f64 {
    let (from, to) = ((lag - 2.5).floor().max(1.0) as usize, (lag + 2.5).ceil() as usize);
    let ac = autocorrelation(stretches, to, |l| (from..=to).contains(&l));
    let at = |i: usize| ac.get(i).copied().flatten();
    let peak = (from + 1..to)
        .filter(|&i| (i as f64 - lag).abs() <= 1.0)
        .filter_map(|i| Some((i, at(i)?)))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    match peak.and_then(|(i, r)| Some((i, at(i - 1)?, r, at(i + 1)?))) {
        Some((i, before, peak, after)) if before <= peak && after <= peak => i as f64 + vertex(before, peak, after),
        _ => lag,
    }
}

/// How occupied the grid is at grid-frame point `p`: 1 on an occupied pixel, 0 elsewhere,
/// interpolated bilinearly between pixel centres. Nearest-pixel samples along a line at an
/// angle to the pixel grid repeat their rounding every few pixels, and at a rotated hall's
/// angle those repeats correlate more than the cells do.
fn occupied_at(grid: &OccupancyGrid, p: [f64; 2]) -> f64 {
    let (x, y) = (p[0] - 0.5, p[1] - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |dx: f64, dy: f64| {
        grid.frame()
            .cell_at([x0 + dx + 0.5, y0 + dy + 0.5])
            .map_or(0.0, |(r, c)| f64::from(u8::from(is_occupied(grid.get(r, c)))))
    };
    let bottom = at(0.0, 0.0) * (1.0 - fx) + at(1.0, 0.0) * fx;
    let top = at(0.0, 1.0) * (1.0 - fx) + at(1.0, 1.0) * fx;
    bottom * (1.0 - fy) + top * fy
}

/// Reads the storage pixels of `mask` along lines at grid-frame angle `angle`,
/// `stripe_px` apart across and one pixel apart along: the stretches of consecutive
/// storage samples ([`occupied_at`]) at least `min_len` long.
fn stretches(grid: &OccupancyGrid, mask: &[bool], angle: f64, min_len: usize, stripe_px: f64) -> Vec<Stretch> {
    let w = grid.width();
    let (s, c) = angle.sin_cos();
    // the mask's extent in the rotated frame (u along, v across)
    let (mut u0, mut u1, mut v0, mut v1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let p = grid.frame().cell_center(i / w, i % w);
        let (u, v) = (c * p[0] + s * p[1], -s * p[0] + c * p[1]);
        (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
    }
    let mut out = Vec::new();
    if u0 > u1 {
        return out;
    }
    let steps = (u1 - u0).ceil() as usize + 1;
    let mut v = v0;
    while v <= v1 {
        let mut run = Stretch::default();
        for k in 0..=steps {
            let u = u0 + k as f64;
            let p = [c * u - s * v, s * u + c * v];
            match grid.frame().cell_at(p).filter(|&(r, col)| mask[r * w + col]) {
                Some((r, col)) => {
                    run.occupied.push(occupied_at(grid, p));
                    run.free.push(is_free(grid.get(r, col)));
                }
                None if run.len() >= min_len => out.push(std::mem::take(&mut run)),
                None => run = Stretch::default(),
            }
        }
        if run.len() >= min_len {
            out.push(run);
        }
        v += stripe_px;
    }
    out
}

/// A region's cell pitch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellPitch {
    pub region: usize,
    /// Metres.
    pub pitch: f64,
    /// The dominant orientation of the region it repeats along (map frame, degrees): the
    /// racks' direction.
    pub axis_deg: f64,
}

/// The cell pitch in `range` of each region whose storage faces show one, in region order.
/// `storage` holds the storage faces' numbers.
pub fn cell_pitches(
    grid: &OccupancyGrid,
    d: &Decomposition,
    doc: &DecompositionDoc,
    storage: &[usize],
    range: PitchRange,
    p: &PitchParams,
) -> Vec<CellPitch> {
    let res = grid.frame().resolution;
    let (lo, hi) = (((range.min_m / res).floor() as usize).max(2), (range.max_m / res).ceil() as usize);
    let min_len = (p.min_stretch_pitches * range.min_m / res).ceil() as usize;
    let raster = d.face_raster();
    let regions: Vec<Vec<f64>> = if doc.regions.is_empty() {
        vec![doc.orientations_deg.clone()]
    } else {
        doc.regions.iter().map(|r| r.orientations_deg.clone()).collect()
    };
    let faces = d.subdivision.faces.len();
    let mut is_storage = vec![false; faces];
    for &f in storage.iter().filter(|&&f| f < faces) {
        is_storage[f] = true;
    }
    let mut out = Vec::new();
    for (k, angles) in regions.iter().enumerate() {
        let mask: Vec<bool> = raster
            .iter()
            .map(|&f| {
                let f = f as usize;
                f < faces && is_storage[f] && d.face_region.get(f).is_none_or(|&r| r == k)
            })
            .collect();
        // the racks run along the orientation that reads the most storage in long stretches
        // (across a rack, storage is a rack's depth long between two aisles)
        let read = angles
            .iter()
            .map(|&deg| {
                // map-frame orientations, read in the grid frame
                let angle = deg.to_radians() - grid.frame().origin[2];
                (stretches(grid, &mask, angle, min_len, p.stripe_px), deg)
            })
            .max_by_key(|(read, _)| read.iter().map(Stretch::len).sum::<usize>());
        let Some((read, deg)) = read else { continue };
        if (read.iter().map(Stretch::len).sum::<usize>() as f64) * res < p.min_read_m {
            continue;
        }
        let best = period(&read, lo, hi, p);
        if let Some((lag, _)) = best.filter(|&(_, r)| r >= p.min_correlation) {
            let lag = upright_pitch(&read, lag, lo as f64, hi as f64, p);
            out.push(CellPitch { region: k, pitch: lag * res, axis_deg: deg });
        }
    }
    out
}

/// The named graph the cell pitches of a map labelled by `program` go in.
pub fn graph(program: &crate::rules::Program) -> String {
    format!("{}cell-pitch", program.namespace)
}

/// Measures the regions' cell pitches (in the range `program` gives, if any) of a labelled map
/// in `store` and adds them to it as `region/K sm:cellPitch P ; sm:cellPitchAxis A` in the
/// graph [`graph`] names, after the map's [`DECLARED`](crate::vocab::DECLARED) measures the
/// rule file states (the compiler has refused those out of range); returns the quads added,
/// in that order.
pub fn insert_cell_pitches(
    store: &Store,
    grid: &OccupancyGrid,
    d: &Decomposition,
    doc: &DecompositionDoc,
    base: &str,
    program: &crate::rules::Program,
    p: &PitchParams,
) -> Result<Vec<Quad>, StoreError> {
    let g = GraphName::NamedNode(NamedNode::new(graph(program)).map_err(|e| StoreError::Shape(e.to_string()))?);
    let declared: Vec<Quad> = crate::vocab::DECLARED
        .iter()
        .filter_map(|&(param, property)| {
            let v = *program.params.get(param)?;
            Some(Quad::new(NamedNode::new_unchecked(base), sm(property), double(v), g.clone()))
        })
        .collect();
    for q in &declared {
        store.insert(q)?;
    }
    let Some(range) = PitchRange::of(program) else { return Ok(declared) };
    let storage = select(
        store,
        &format!(
            "{PREFIXES}SELECT DISTINCT ?f WHERE {{ GRAPH ?g {{ ?f sm:hasLabel ?l }} GRAPH ?t {{ ?l sm:hasFunctionality ?x . ?x sm:hasRole sm:StorageRole }} }}"
        ),
        |r| Ok(r.id("f").unwrap_or(usize::MAX)),
    )?;
    let quads: Vec<Quad> = cell_pitches(grid, d, doc, &storage, range, p)
        .into_iter()
        .flat_map(|c| {
            let region = NamedNode::new_unchecked(format!("{base}region/{}", c.region));
            [
                Quad::new(region.clone(), sm("cellPitch"), double(c.pitch), g.clone()),
                Quad::new(region, sm("cellPitchAxis"), double(c.axis_deg), g.clone()),
            ]
        })
        .collect();
    for q in &quads {
        store.insert(q)?;
    }
    Ok(declared.into_iter().chain(quads).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_is_the_lag_a_pattern_repeats_at() {
        // uprights every 54 px with feet at 6 and 17 px past each, in stretches of 5 cells;
        // the feet repeat at 11 px, below the lags looked for
        let stretch: Vec<f64> = (0..270).map(|i| if [0, 6, 17, 29].contains(&(i % 54)) { 1.0 } else { 0.0 }).collect();
        let (lag, r) = period(&[stretch.clone(), stretch[3..].to_vec()], 30, 120, &PitchParams::default()).unwrap();
        assert!((lag - 54.0).abs() < 0.5, "{lag}");
        assert!(r > 0.5);
        // uprights 1 px thin every 36.2 px: at twice that they fall on whole pixels and
        // correlate more than at the pitch itself, which is still the one found
        let thin: Vec<f64> =
            (0..1086).map(|i| if (i as f64 / 36.2).fract() < 1.0 / 36.2 { 1.0 } else { 0.0 }).collect();
        let (lag, _) = period(&[thin], 30, 120, &PitchParams::default()).unwrap();
        assert!((lag - 36.2).abs() < 0.6, "{lag}");
        // no variation: nothing to measure
        assert!(period(&[vec![1.0; 200]], 30, 120, &PitchParams::default()).is_none());
    }

    #[test]
    fn the_uprights_tell_a_cell_from_its_pallets_and_from_a_run_of_cells() {
        // cells 40 px wide, an upright 2 px thin at each boundary, two pallets a cell stocked
        // together or not at all; the scanner sees the rest free
        let stocked = [true, true, false, true, false, true, true, false, true, true, true, false];
        let mut stretch = Stretch::default();
        for &full in &stocked {
            for i in 0..40 {
                let pallet = full && ((6..17).contains(&i) || (23..34).contains(&i));
                stretch.occupied.push(if i < 2 || pallet { 1.0 } else { 0.0 });
                stretch.free.push(!(i < 2 || pallet));
            }
        }
        let p = PitchParams::default();
        // the pallets' spacing, the pitch, and a run of two cells all come to the pitch
        for lag in [20.0, 40.0, 80.0] {
            let pitch = upright_pitch(std::slice::from_ref(&stretch), lag, 16.0, 120.0, &p);
            assert!((pitch - 40.0).abs() < 0.1, "{lag}: {pitch}");
        }
        // without uprights nothing tells them apart: the autocorrelation's period stands
        for x in stretch.occupied.iter_mut().step_by(40) {
            *x = 0.0;
        }
        for x in stretch.occupied.iter_mut().skip(1).step_by(40) {
            *x = 0.0;
        }
        assert_eq!(upright_pitch(&[stretch], 20.0, 16.0, 120.0, &p), 20.0);
    }
}
