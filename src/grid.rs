//! Occupancy grids: the cells of a robot's map and the one place where pixels become metres.
//!
//! Cells hold nav2's occupancy values: `0..=100` (per cent occupied) or [`UNKNOWN`]. Row 0 is
//! the top of the image, as in the PGM/PNG file.
//!
//! Geometry downstream works in the **grid frame**: pixel units, x to the right, y up, (0, 0)
//! at the lower-left corner of the image, so pixel (row r, col c) of an H-row map has its
//! centre at (c + 0.5, H − r − 0.5). [`MapFrame`] turns grid-frame points into map-frame metres
//! (the frame of the YAML's `origin`) and back; nothing else does that conversion.

mod load;
mod loads;
mod save;

pub use load::{is_map_yaml, load_image, load_map, read_map, LoadOptions, MapMode, MapYaml};
pub(crate) use loads::components;
pub use loads::{close_loads, LoadClosing, LoadParams};
pub use save::{map_yaml, pgm};

use thiserror::Error;

/// Cell value of an unexplored cell (nav2's −1).
pub const UNKNOWN: u8 = 255;
/// Cell value of a free cell.
pub const FREE: u8 = 0;
/// Cell value of an occupied cell.
pub const OCCUPIED: u8 = 100;

/// Errors while reading a map. Each names the file it is about.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GridError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Yaml { path: String, message: String },
    #[error("{path}: image does not decode: {message}")]
    Image { path: String, message: String },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

/// Pose of the map in the world: resolution (m/px) and origin (x, y, yaw) of the lower-left
/// pixel's corner, as in a ROS map YAML.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapFrame {
    pub resolution: f64,
    pub origin: [f64; 3],
    pub width: usize,
    pub height: usize,
}

impl MapFrame {
    /// Grid-frame point (pixels, y up) to map-frame metres.
    ///
    /// ```
    /// use semmap::MapFrame;
    /// let f = MapFrame { resolution: 0.05, origin: [-1.0, 2.0, 0.0], width: 10, height: 4 };
    /// // centre of pixel (row 3, col 0), the lower-left pixel
    /// let p = f.to_world([0.5, 0.5]);
    /// assert!((p[0] + 0.975).abs() < 1e-12 && (p[1] - 2.025).abs() < 1e-12);
    /// ```
    pub fn to_world(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.origin[2].sin_cos();
        let (x, y) = (p[0] * self.resolution, p[1] * self.resolution);
        [self.origin[0] + c * x - s * y, self.origin[1] + s * x + c * y]
    }

    /// Map-frame metres to a grid-frame point (pixels, y up).
    pub fn to_grid(&self, w: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.origin[2].sin_cos();
        let (dx, dy) = (w[0] - self.origin[0], w[1] - self.origin[1]);
        [(c * dx + s * dy) / self.resolution, (-s * dx + c * dy) / self.resolution]
    }

    /// Centre of pixel (row, col) in the grid frame.
    pub fn cell_center(&self, row: usize, col: usize) -> [f64; 2] {
        [col as f64 + 0.5, (self.height - 1 - row) as f64 + 0.5]
    }

    /// The pixel (row, col) containing a grid-frame point, if it lies on the map.
    pub fn cell_at(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        if !(p[0] >= 0.0 && p[1] >= 0.0) {
            return None;
        }
        let (c, yi) = (p[0].floor() as usize, p[1].floor() as usize);
        (c < self.width && yi < self.height).then(|| (self.height - 1 - yi, c))
    }

    /// A grid-frame orientation (radians) as a map-frame orientation folded into [−π/2, π/2).
    pub fn orientation_to_world(&self, theta: f64) -> f64 {
        fold_half_turn(theta + self.origin[2])
    }

    /// Metres per pixel squared.
    pub fn cell_area(&self) -> f64 {
        self.resolution * self.resolution
    }
}

/// Folds an undirected orientation (radians) into [−π/2, π/2).
pub fn fold_half_turn(theta: f64) -> f64 {
    use std::f64::consts::PI;
    let t = (theta + PI / 2.0).rem_euclid(PI) - PI / 2.0;
    if t >= PI / 2.0 {
        t - PI
    } else {
        t
    }
}

/// A 2-D occupancy grid map with its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    frame: MapFrame,
    cells: Vec<u8>,
}

impl OccupancyGrid {
    /// A grid from row-major cells (row 0 at the top). Panics if the sizes disagree, which is
    /// a programming error, never a property of input data.
    pub fn new(frame: MapFrame, cells: Vec<u8>) -> Self {
        assert_eq!(frame.width * frame.height, cells.len(), "grid size mismatch");
        Self { frame, cells }
    }

    pub fn frame(&self) -> &MapFrame {
        &self.frame
    }
    pub fn width(&self) -> usize {
        self.frame.width
    }
    pub fn height(&self) -> usize {
        self.frame.height
    }
    pub fn cells(&self) -> &[u8] {
        &self.cells
    }
    pub fn get(&self, row: usize, col: usize) -> u8 {
        self.cells[row * self.frame.width + col]
    }
}

/// Whether a cell value is occupied: known and at least 50 % occupied.
pub fn is_occupied(v: u8) -> bool {
    v != UNKNOWN && v >= 50
}

/// Whether a cell value is free: known and less than 50 % occupied.
pub fn is_free(v: u8) -> bool {
    v != UNKNOWN && v < 50
}

/// A cell value as occupancy in [0, 1]; unknown counts as `unknown_as`.
pub fn occupancy_value(v: u8, unknown_as: f64) -> f64 {
    if v == UNKNOWN {
        unknown_as
    } else {
        f64::from(v.min(100)) / 100.0
    }
}

/// The unexplored space outside the building: unknown pixels 4-connected through unknown
/// pixels to the map's border. Unknown space the scanner saw around — the inside of a rack
/// behind the pallets it saw — is not exterior; the strip beyond a hall's wall is, though
/// the wall makes it look like goods (occupied where seen, unknown behind).
pub fn exterior_mask(grid: &OccupancyGrid) -> Vec<bool> {
    let (w, h) = (grid.width(), grid.height());
    let cells = grid.cells();
    let mut mask = vec![false; w * h];
    if w == 0 || h == 0 {
        return mask;
    }
    let open = |mask: &[bool], i: usize| !mask[i] && cells[i] == UNKNOWN;
    // a scanline fill: each seed fills its whole run along the row, then seeds the runs it
    // touches in the rows above and below, so the stack holds runs rather than pixels
    let mut stack: Vec<usize> = (0..w).flat_map(|c| [c, (h - 1) * w + c]).collect();
    stack.extend((0..h).flat_map(|r| [r * w, r * w + w - 1]));
    while let Some(i) = stack.pop() {
        if !open(&mask, i) {
            continue;
        }
        let row = i - i % w;
        let (mut lo, mut hi) = (i, i);
        while lo > row && open(&mask, lo - 1) {
            lo -= 1;
        }
        while hi + 1 < row + w && open(&mask, hi + 1) {
            hi += 1;
        }
        mask[lo..=hi].fill(true);
        for next in [row.checked_sub(w), Some(row + w).filter(|&r| r < w * h)].into_iter().flatten() {
            let mut inside = false;
            for c in lo - row..=hi - row {
                let j = next + c;
                let o = open(&mask, j);
                if o && !inside {
                    stack.push(j);
                }
                inside = o;
            }
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The exterior by the definition: a pixel-by-pixel flood from the border.
    fn flood(grid: &OccupancyGrid) -> Vec<bool> {
        let (w, h) = (grid.width(), grid.height());
        let mut mask = vec![false; w * h];
        let mut stack: Vec<(usize, usize)> = (0..w).flat_map(|c| [(0, c), (h - 1, c)]).collect();
        stack.extend((0..h).flat_map(|r| [(r, 0), (r, w - 1)]));
        while let Some((r, c)) = stack.pop() {
            if mask[r * w + c] || grid.get(r, c) != UNKNOWN {
                continue;
            }
            mask[r * w + c] = true;
            stack.extend(
                [(r.wrapping_sub(1), c), (r + 1, c), (r, c.wrapping_sub(1)), (r, c + 1)]
                    .into_iter()
                    .filter(|&(a, b)| a < h && b < w),
            );
        }
        mask
    }

    #[test]
    fn the_scanline_exterior_is_the_flood_from_the_border() {
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(3);
        for (w, h, unknown) in [(1, 1, 0.5), (1, 9, 0.7), (9, 1, 0.7), (40, 30, 0.55), (64, 64, 0.6), (37, 53, 0.8)] {
            let frame = MapFrame { resolution: 0.05, origin: [0.0; 3], width: w, height: h };
            let cells = (0..w * h).map(|_| if rng.gen_bool(unknown) { UNKNOWN } else { FREE }).collect();
            let grid = OccupancyGrid::new(frame, cells);
            assert_eq!(exterior_mask(&grid), flood(&grid), "{w} x {h}");
        }
    }
}
