//! Scores a semantic map against a synthetic map's ground truth: pallet-cell detection (a
//! cell counts when most of its area is labelled pallet cell), intersection over union of
//! drivable space (corridor ∪ junction), and the share of rooms labelled office.

use crate::geometry::{convex_spans, polygon_edges};
use crate::grid::MapFrame;
use crate::synth::{label, GroundTruth};
use serde::Serialize;

/// How a labelling compares with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct Score {
    pub pallet_cells: usize,
    pub pallet_cells_detected: usize,
    pub pallet_detection: f64,
    pub drivable_iou: f64,
    pub rooms: usize,
    pub rooms_as_office: usize,
    pub office_rate: f64,
}

/// Compares predicted label names per pixel (`predicted[i]` indexes `names`, 0 = none) with
/// the truth raster and polygons. `drivable` names the labels that count as drivable.
pub fn score(
    frame: &MapFrame,
    truth: &GroundTruth,
    truth_raster: &[u8],
    predicted: &[u8],
    names: &[&str],
    drivable: &[&str],
) -> Score {
    let name_of = |v: u8| if v == 0 { "" } else { names.get(v as usize - 1).copied().unwrap_or("") };
    let share = |poly: &[[f64; 2]], want: &str| -> f64 {
        let g: Vec<[f64; 2]> = poly.iter().map(|&p| frame.to_grid(p)).collect();
        let (mut n, mut hit) = (0usize, 0usize);
        for s in convex_spans(&polygon_edges(&g), frame.height, frame.width) {
            for c in s.cols.0..s.cols.1 {
                n += 1;
                if name_of(predicted[s.row * frame.width + c]) == want {
                    hit += 1;
                }
            }
        }
        if n == 0 {
            0.0
        } else {
            hit as f64 / n as f64
        }
    };
    let detected = truth.pallet_cells.iter().filter(|p| share(p, "pallet_cell") > 0.5).count();
    let offices = truth.rooms.iter().filter(|p| share(p, "office") > 0.5).count();
    let (mut inter, mut union) = (0usize, 0usize);
    for (t, p) in truth_raster.iter().zip(predicted) {
        let a = *t == label::CORRIDOR || *t == label::JUNCTION;
        let b = drivable.contains(&name_of(*p));
        inter += usize::from(a && b);
        union += usize::from(a || b);
    }
    let ratio = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    Score {
        pallet_cells: truth.pallet_cells.len(),
        pallet_cells_detected: detected,
        pallet_detection: ratio(detected, truth.pallet_cells.len()),
        drivable_iou: ratio(inter, union),
        rooms: truth.rooms.len(),
        rooms_as_office: offices,
        office_rate: ratio(offices, truth.rooms.len()),
    }
}
