//! Chains the stages; it owns no algorithm. Each stage's time is recorded.

use crate::decomposition::{decompose, Decomposition};
use crate::grid::OccupancyGrid;
use crate::params::Params;
use crate::places::{annotate, categorise, CategoryError, FaceCategories, PlaceCategories};
use crate::structure::{
    detect_lines, dominant_orientations, edge_field, orientation_field, select_lines, Line, Orientations,
};
use serde::Serialize;
use std::time::Instant;

/// Wall-clock seconds per stage, in the order the stages ran.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timings(pub Vec<(String, f64)>);

impl Timings {
    fn time<T>(&mut self, name: &str, observer: &mut dyn FnMut(&str), f: impl FnOnce() -> T) -> T {
        observer(name);
        let t = Instant::now();
        let out = f();
        self.0.push((name.to_string(), t.elapsed().as_secs_f64()));
        out
    }
}

/// What the structure stage found: orientations, every line candidate, the selected lines.
#[derive(Debug, Clone)]
pub struct Structure {
    pub orientations: Orientations,
    pub candidates: Vec<Line>,
    pub lines: Vec<Line>,
}

/// Orientations, lines and the decomposition of a grid. `observer` is told the name of each
/// stage as it starts (for progress display).
pub fn decompose_map(
    grid: &OccupancyGrid,
    p: &Params,
    observer: &mut dyn FnMut(&str),
) -> (Structure, Decomposition, Timings) {
    let mut t = Timings::default();
    let orientations = t.time("orientations", observer, || {
        dominant_orientations(&orientation_field(grid, &p.gradient), &p.orientations)
    });
    let field = t.time("gradients", observer, || edge_field(grid, &p.gradient));
    let candidates = t
        .time("radiograms", observer, || detect_lines(&field, &orientations.angles, grid.frame().resolution, &p.lines));
    drop(field);
    let lines = select_lines(&candidates, &p.lines);
    let dec = t.time("decomposition", observer, || decompose(grid, &lines, &p.decomposition));
    (Structure { orientations, candidates, lines }, dec, t)
}

/// Place categories of a map and their votes in the decomposition's faces.
#[derive(Debug, Clone)]
pub struct Categorised {
    pub categories: PlaceCategories,
    pub faces: FaceCategories,
}

/// Raycast features, k-means categories (k from `k`, else the parameters) and the faces'
/// votes; the stages' times are added to `t`.
pub fn categorise_map(
    grid: &OccupancyGrid,
    dec: &Decomposition,
    p: &Params,
    k: Option<usize>,
    observer: &mut dyn FnMut(&str),
    t: &mut Timings,
) -> Result<Categorised, CategoryError> {
    let categories =
        t.time("place categories", observer, || categorise(grid, &p.places, k.unwrap_or(p.places.categories)))?;
    let faces = t.time("subdivision annotation", observer, || annotate(dec, &categories));
    Ok(Categorised { categories, faces })
}
