//! Scenes in metres and their rendering into rasters.

use super::lidar::{survey_lidar, LidarParams};
use super::{label, Polygon, OPEN, OUTSIDE, SOLID};
use crate::geometry::{convex_spans, polygon_edges};
use crate::grid::{MapFrame, OccupancyGrid, FREE, OCCUPIED, UNKNOWN};

/// How the map is surveyed.
#[derive(Debug, Clone, PartialEq)]
pub enum Survey {
    /// Every cell of the building known exactly.
    Ideal,
    /// A simulated lidar driving the scene's path.
    Lidar(LidarParams),
}

/// Everything a synthetic map is made of, in map metres. Polygons are convex.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// Floor space inside the building.
    pub interiors: Vec<Polygon>,
    /// What the scanner sees at its height.
    pub solids: Vec<Polygon>,
    /// Openings cut through solids (doors, connectors), painted last.
    pub clear: Vec<Polygon>,
    /// Ground-truth labels, painted in order.
    pub labels: Vec<(u8, Polygon)>,
    /// Polylines the surveying robot drives.
    pub paths: Vec<Vec<[f64; 2]>>,
}

/// 2-D rotation of `p` about `c` by `a` radians, then translation by `t`.
pub(crate) fn place(p: [f64; 2], c: [f64; 2], a: f64, t: [f64; 2]) -> [f64; 2] {
    let (s, co) = a.sin_cos();
    let (x, y) = (p[0] - c[0], p[1] - c[1]);
    [t[0] + co * x - s * y, t[1] + s * x + co * y]
}

/// An axis-aligned rectangle, counter-clockwise.
pub(crate) fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

impl Scene {
    /// Applies a rigid placement (rotation `a` about local point `c`, then to map point `t`).
    pub(crate) fn placed(mut self, c: [f64; 2], a: f64, t: [f64; 2]) -> Self {
        let f = |poly: &mut Polygon| poly.iter_mut().for_each(|p| *p = place(*p, c, a, t));
        self.interiors.iter_mut().for_each(f);
        self.solids.iter_mut().for_each(f);
        self.clear.iter_mut().for_each(f);
        self.labels.iter_mut().for_each(|(_, p)| f(p));
        self.paths.iter_mut().for_each(f);
        self
    }

    pub(crate) fn extend(&mut self, other: Scene) {
        self.interiors.extend(other.interiors);
        self.solids.extend(other.solids);
        self.clear.extend(other.clear);
        self.labels.extend(other.labels);
        self.paths.extend(other.paths);
    }

    /// The frame covering the scene with `margin` metres around it at `resolution`.
    pub(crate) fn frame(&self, resolution: f64, margin: f64) -> MapFrame {
        let pts = self.interiors.iter().chain(&self.solids).flatten();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pts {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let origin = [lo[0] - margin, lo[1] - margin];
        let width = ((hi[0] - lo[0] + 2.0 * margin) / resolution).ceil() as usize;
        let height = ((hi[1] - lo[1] + 2.0 * margin) / resolution).ceil() as usize;
        MapFrame { resolution, origin: [round_mm(origin[0]), round_mm(origin[1]), 0.0], width, height }
    }

    /// Renders the world raster and the label raster (row-major).
    pub(crate) fn rasters(&self, frame: &MapFrame) -> (Vec<u8>, Vec<u8>) {
        let (w, h) = (frame.width, frame.height);
        let mut world = vec![OUTSIDE; w * h];
        let mut labels = vec![label::NONE; w * h];
        let paint = |raster: &mut Vec<u8>, poly: &Polygon, v: u8| {
            let g: Polygon = poly.iter().map(|&p| frame.to_grid(p)).collect();
            for s in convex_spans(&polygon_edges(&g), h, w) {
                raster[s.row * w + s.cols.0..s.row * w + s.cols.1].fill(v);
            }
        };
        for p in &self.interiors {
            paint(&mut world, p, OPEN);
        }
        for p in &self.solids {
            paint(&mut world, p, SOLID);
        }
        for p in &self.clear {
            paint(&mut world, p, OPEN);
        }
        for (v, p) in &self.labels {
            paint(&mut labels, p, *v);
        }
        (world, labels)
    }

    /// Renders and surveys the scene into an occupancy grid and its label raster.
    pub fn survey(&self, resolution: f64, survey: &Survey, seed: u64) -> (OccupancyGrid, Vec<u8>) {
        let frame = self.frame(resolution, 1.5);
        let (world, labels) = self.rasters(&frame);
        let cells = match survey {
            Survey::Ideal => world
                .iter()
                .map(|&v| match v {
                    SOLID => OCCUPIED,
                    OPEN => FREE,
                    _ => UNKNOWN,
                })
                .collect(),
            Survey::Lidar(p) => {
                let paths: Vec<Vec<[f64; 2]>> =
                    self.paths.iter().map(|pl| pl.iter().map(|&q| frame.to_grid(q)).collect()).collect();
                survey_lidar(&world, &frame, &paths, p, seed)
            }
        };
        (OccupancyGrid::new(frame, cells), labels)
    }
}

fn round_mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}
