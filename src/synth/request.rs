//! What to synthesise, said once for `semmap synth` and for a suite's `synth` table: each
//! option left out takes the kind's value (or the drawn layout's), and the request is checked
//! before anything is drawn.

use super::{
    office, polygon_building, warehouse, LidarParams, OfficeParams, PolygonParams, ScannerHeight, Survey, SynthMap,
    WarehouseParams,
};
use serde::Deserialize;

/// What kind of map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Warehouse,
    Office,
    Polygon,
}

impl Kind {
    /// The name a request gives it (`warehouse`).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Warehouse => "warehouse",
            Kind::Office => "office",
            Kind::Polygon => "polygon",
        }
    }
}

/// Which warehouse layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// A layout drawn from the seed: cell and aisle sizes, rack kinds, pallets, uprights,
    /// scanner height, rotation, noise, exploration (the warehouse family of issue #19).
    Family,
    /// The fixed layout of 2.7 m cells and 3.2 m aisles the goldens are made of.
    Classic,
}

/// How the map is surveyed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Sensor {
    /// A simulated 2-D lidar driving the corridors (free / occupied / unknown like SLAM).
    Lidar,
    /// Every cell known exactly.
    Ideal,
}

/// A map to synthesise. Sizes in metres, angles in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub kind: Kind,
    pub seed: u64,
    /// Warehouses only.
    pub preset: Preset,
    /// Of a hall or building (classic warehouse 60 × 45, office 40 × 24); a polygon's width
    /// is its diameter.
    pub width: Option<f64>,
    pub length: Option<f64>,
    /// Metres per pixel.
    pub resolution: f64,
    /// Of the (first) hall: 0 but for a drawn warehouse.
    pub rotation: Option<f64>,
    /// Warehouses: a second hall at this rotation.
    pub second_hall: Option<f64>,
    /// Warehouses: what the scanner sees.
    pub scanner: Option<ScannerHeight>,
    /// A lidar but for a drawn warehouse, which draws its own.
    pub sensor: Option<Sensor>,
    /// Lidar: metres between scans along the path, and the range noise's standard deviation.
    pub scan_step: Option<f64>,
    pub range_noise: Option<f64>,
    /// Warehouses: pallet cells per rack block.
    pub cells_per_block: Option<usize>,
    /// Polygons: number of sides.
    pub sides: usize,
}

/// A request that cannot be drawn; the message names the option.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RequestError(pub String);

/// The most pixels a synthetic map may have.
const MAX_PIXELS: f64 = 4e8;

impl Request {
    /// A map of `kind` from `seed` with every option its default: the classic layout for a
    /// warehouse, 0.05 m per pixel, five sides.
    pub fn new(kind: Kind, seed: u64) -> Self {
        Request {
            kind,
            seed,
            preset: Preset::Classic,
            width: None,
            length: None,
            resolution: 0.05,
            rotation: None,
            second_hall: None,
            scanner: None,
            sensor: None,
            scan_step: None,
            range_noise: None,
            cells_per_block: None,
            sides: 5,
        }
    }

    /// Checks the request and draws the map.
    pub fn draw(&self) -> Result<SynthMap, RequestError> {
        let check = |ok: bool, what: &str| if ok { Ok(()) } else { Err(RequestError(what.to_string())) };
        let res = self.resolution;
        check(res > 0.0 && res.is_finite(), "the resolution must be positive")?;
        for v in [self.width, self.length].into_iter().flatten() {
            check(v > 2.0 && v <= 400.0, "the width and length must be between 2 and 400 metres")?;
        }
        let pixels = |area: f64| {
            check(
                area / (res * res) <= MAX_PIXELS,
                "the map would exceed 400 million pixels: use a coarser resolution or a smaller size",
            )
        };
        let lidar = Survey::Lidar(LidarParams::default());
        let rotation = self.rotation.unwrap_or(0.0);
        Ok(match self.kind {
            Kind::Warehouse => {
                let d = match self.preset {
                    Preset::Family => WarehouseParams::family(self.seed),
                    Preset::Classic => WarehouseParams::default(),
                };
                let p = WarehouseParams {
                    width_m: self.width.unwrap_or(d.width_m),
                    length_m: self.length.unwrap_or(d.length_m),
                    resolution: res,
                    rotation_deg: self.rotation.unwrap_or(d.rotation_deg),
                    second_hall_deg: self.second_hall.or(d.second_hall_deg),
                    scanner: self.scanner.unwrap_or(d.scanner),
                    cells_per_block: self.cells_per_block.unwrap_or(d.cells_per_block).max(1),
                    survey: self.survey(d.survey.clone())?,
                    ..d
                };
                let halls = if p.second_hall_deg.is_some() { 2.0 } else { 1.0 };
                pixels(halls * (p.width_m + 3.0) * (p.length_m + 3.0) * 2.0)?;
                warehouse(&p, self.seed)
            }
            Kind::Office => {
                let d = OfficeParams::default();
                let p = OfficeParams {
                    width_m: self.width.unwrap_or(d.width_m),
                    length_m: self.length.unwrap_or(d.length_m),
                    resolution: res,
                    rotation_deg: rotation,
                    survey: self.survey(lidar)?,
                    ..d
                };
                pixels((p.width_m + 3.0) * (p.length_m + 3.0))?;
                office(&p, self.seed)
            }
            Kind::Polygon => {
                check((3..=64).contains(&self.sides), "a polygon has between 3 and 64 sides")?;
                let d = PolygonParams::default();
                let p = PolygonParams {
                    sides: self.sides,
                    radius_m: self.width.map_or(d.radius_m, |w| w / 2.0),
                    resolution: res,
                    rotation_deg: rotation,
                    survey: self.survey(lidar)?,
                    ..d
                };
                pixels((2.0 * p.radius_m + 3.0).powi(2))?;
                polygon_building(&p, self.seed)
            }
        })
    }

    /// The survey: the sensor asked for, else `drawn`, a lidar's step and noise as given.
    fn survey(&self, drawn: Survey) -> Result<Survey, RequestError> {
        if !(self.scan_step.unwrap_or(1.0) > 0.0 && self.range_noise.unwrap_or(0.0) >= 0.0) {
            return Err(RequestError("the scan step must be positive and the range noise not negative".into()));
        }
        let lidar = |base: LidarParams| {
            Survey::Lidar(LidarParams {
                step_m: self.scan_step.unwrap_or(base.step_m),
                range_noise_m: self.range_noise.unwrap_or(base.range_noise_m),
                ..base
            })
        };
        let tuned = self.scan_step.is_some() || self.range_noise.is_some();
        Ok(match (self.sensor, drawn) {
            (Some(Sensor::Ideal), _) => Survey::Ideal,
            (_, Survey::Lidar(base)) => lidar(base),
            (Some(Sensor::Lidar), Survey::Ideal) => lidar(LidarParams::default()),
            (None, Survey::Ideal) if tuned => lidar(LidarParams::default()),
            (None, Survey::Ideal) => Survey::Ideal,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_requests_are_refused_before_anything_is_drawn() {
        let bad = |f: fn(&mut Request)| {
            let mut r = Request::new(Kind::Warehouse, 1);
            f(&mut r);
            r.draw().unwrap_err().0
        };
        assert!(bad(|r| r.resolution = 0.0).contains("resolution"));
        assert!(bad(|r| r.width = Some(500.0)).contains("between 2 and 400"));
        assert!(bad(|r| r.resolution = 0.001).contains("400 million pixels"));
        assert!(bad(|r| r.scan_step = Some(-1.0)).contains("scan step"));
        assert!(bad(|r| {
            r.kind = Kind::Polygon;
            r.sides = 2
        })
        .contains("between 3 and 64 sides"));
    }
}
