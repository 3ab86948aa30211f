//! The structure of a map: dominant orientations and the lines along them (Paper B II-A, II-B).
//!
//! [`edge_field`] computes oriented gradients once; [`dominant_orientations`] finds the
//! directions in which the map's elements line up; [`detect_lines`] projects the edge points
//! along each direction (radiography) and finds a line at every peak of the radiogram.

mod cwt;
mod gmm;
mod gradient;
mod orientations;
mod radiogram;
mod regions;

pub use cwt::{find_peaks_cwt, CwtPeak, CwtPeakParams};
pub use gradient::{edge_field, orientation_field, EdgeField, EdgePoint, GradientParams};
pub(crate) use orientations::line_angle;
pub use orientations::{dominant_orientations, OrientationParams, Orientations};
pub use radiogram::{detect_lines, radiogram, select_lines, Level, LevelFilter, LineParams};
pub use regions::{partition, texture, Partition, RegionParams, Texture};

use serde::Serialize;

/// An infinite line of the map's structure, in the grid frame (pixels, y up).
///
/// Direction d = (cos θ, sin θ), normal n = (−sin θ, cos θ); the line is {p : n·p = ρ}.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Line {
    /// Direction angle θ in radians, in [−π/2, π/2).
    pub theta: f64,
    /// Signed offset ρ along the normal, in pixels.
    pub rho: f64,
    /// Peak magnitude of the radiogram: the length of aligned boundary, in metres.
    pub importance: f64,
    /// Width (scale, in pixels) of the Ricker wavelet that matched the peak best.
    pub width: f64,
    /// Index of the dominant orientation this line belongs to.
    pub orientation: usize,
}

impl Line {
    pub fn direction(&self) -> [f64; 2] {
        [self.theta.cos(), self.theta.sin()]
    }
    pub fn normal(&self) -> [f64; 2] {
        [-self.theta.sin(), self.theta.cos()]
    }
    /// Signed distance of a grid-frame point from the line, in pixels.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let n = self.normal();
        n[0] * p[0] + n[1] * p[1] - self.rho
    }
}

/// What the structure stage found: orientations, every line candidate, the selected lines.
#[derive(Debug, Clone)]
pub struct Structure {
    /// The orientations of the whole map.
    pub orientations: Orientations,
    pub candidates: Vec<Line>,
    pub lines: Vec<Line>,
    /// The regions (Paper C II-D), each with its own orientations; one covering the map when
    /// segmentation finds a single texture or is off.
    pub regions: Vec<RegionStructure>,
}

impl Structure {
    /// The orientations of the map, then of every region (radians, grid frame; repeats kept).
    pub fn all_angles(&self) -> Vec<f64> {
        let regions = self.regions.iter().flat_map(|r| r.orientations.angles.iter().copied());
        self.orientations.angles.iter().copied().chain(regions).collect()
    }
}

/// One region: its rectangle (grid frame) and dominant orientations.
#[derive(Debug, Clone)]
pub struct RegionStructure {
    pub rect: [f64; 4],
    pub orientations: Orientations,
}
