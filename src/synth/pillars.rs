//! Bearings to pillars seen from the surveying robot (Paper A §3): the robot drives its paths
//! with a known pose, and a camera sees every pillar within range, at a bearing with Gaussian
//! noise. Consecutive sightings of one pillar along one path are one track, as a pillar
//! detector tracking it from image to image would give; a pillar seen again from another
//! path starts a new track.

use super::SynthMap;
use crate::landmarks::Observation;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// How the pillars are observed.
#[derive(Debug, Clone, PartialEq)]
pub struct PillarSurvey {
    /// Metres between poses along a path.
    pub step_m: f64,
    /// How far the camera sees a pillar, metres.
    pub range_m: f64,
    /// Standard deviation of a bearing, degrees.
    pub bearing_sd_deg: f64,
}

impl Default for PillarSurvey {
    fn default() -> Self {
        Self { step_m: 0.5, range_m: 8.0, bearing_sd_deg: 0.5 }
    }
}

/// The observations of a map's pillars along its paths, in the order they are made.
pub fn observe_pillars(map: &SynthMap, p: &PillarSurvey, seed: u64) -> Vec<Observation> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5049_4c4c_4152);
    let noise = Normal::new(0.0, p.bearing_sd_deg.to_radians()).expect("a bearing's deviation is finite");
    let mut out = Vec::new();
    let n = map.pillars.len() as u64;
    for (k, path) in map.paths.iter().enumerate() {
        for seg in path.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let theta = (b[1] - a[1]).atan2(b[0] - a[0]);
            let steps = (len / p.step_m).floor() as usize;
            for s in 0..=steps {
                let f = if len > 0.0 { s as f64 * p.step_m / len } else { 0.0 };
                let (x, y) = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
                for (i, q) in map.pillars.iter().enumerate() {
                    let (dx, dy) = (q[0] - x, q[1] - y);
                    if dx.hypot(dy) > p.range_m || dx.hypot(dy) < 0.3 {
                        continue;
                    }
                    let bearing = dy.atan2(dx) - theta + noise.sample(&mut rng);
                    out.push(Observation { x, y, theta, bearing, track: k as u64 * n + i as u64 });
                }
            }
        }
    }
    out
}
