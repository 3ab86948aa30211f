//! Helpers shared by the integration tests.
#![allow(dead_code)]

use semmap::synth::{self, Survey, SynthMap, WarehouseParams};
use semmap::{decompose_map, Decomposition, Params, Structure};

pub fn warehouse(seed: u64, rotation: f64, survey: Survey) -> SynthMap {
    synth::warehouse(&WarehouseParams { rotation_deg: rotation, survey, ..WarehouseParams::default() }, seed)
}

pub fn foot_warehouse(seed: u64, rotation: f64) -> SynthMap {
    let p =
        WarehouseParams { rotation_deg: rotation, scanner: synth::ScannerHeight::Foot, ..WarehouseParams::default() };
    synth::warehouse(&p, seed)
}

pub fn run(map: &SynthMap) -> (Structure, Decomposition) {
    let (s, d, _) = decompose_map(&map.grid, &Params::default(), &mut |_| {});
    (s, d)
}

/// Smallest angular difference between two undirected orientations, degrees.
pub fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// Point-in-convex-polygon (either orientation).
pub fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = poly.len();
    let mut sign = 0.0;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let c = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        if c != 0.0 {
            if sign == 0.0 {
                sign = c.signum();
            } else if c.signum() != sign {
                return false;
            }
        }
    }
    true
}

/// Path of the shared data folder's maps, when present.
pub fn shared_maps() -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/maps");
    p.is_dir().then_some(p)
}
