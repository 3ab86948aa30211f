//! Landmark-map benchmark (issue #6): a synthetic warehouse of 250 m × 72 m with 77 lines of
//! pillars (Paper A Fig. 6), 26 pillars each 2.7 m apart, uniform noise of ±5 cm and 5% of the
//! pillars missing. Prints the median time of `landmarks::model` over several runs, the models
//! found and the median distance from each true pillar to the nearest model point.
//!
//! `cargo bench --bench landmarks` (`SEMMAP_BENCH_RUNS`).

use rand::{Rng, SeedableRng};
use semmap::landmarks::{self, Landmark, LandmarkParams};
use std::time::Instant;

mod support;
use support::median;

fn main() {
    let (runs, _, _) = support::settings(3);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(6);
    let (mut lms, mut truth) = (Vec::new(), Vec::new());
    for line in 0..77 {
        let x = 1.0 + 3.25 * line as f64;
        for j in 0..26 {
            let p = [x, 1.0 + 2.7 * j as f64];
            truth.push(p);
            if rng.gen_bool(0.05) {
                continue;
            }
            let noise = |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| rng.gen_range(-0.05..=0.05);
            lms.push(Landmark {
                x: p[0] + noise(&mut rng),
                y: p[1] + noise(&mut rng),
                cov_xx: 0.0025,
                cov_xy: 0.0,
                cov_yy: 0.0025,
            });
        }
    }
    let mut times = Vec::new();
    let mut models = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        models = landmarks::model(&lms, &LandmarkParams::default());
        times.push(t.elapsed().as_secs_f64());
    }
    let points: Vec<[f64; 2]> = models.iter().flat_map(|m| m.points()).collect();
    let mut dist: Vec<f64> = truth
        .iter()
        .map(|p| points.iter().map(|q| (p[0] - q[0]).hypot(p[1] - q[1])).fold(f64::INFINITY, f64::min))
        .collect();
    println!(
        "{} landmarks, {} intersections; {} models (77 lines)",
        lms.len(),
        lms.len() * (lms.len() - 1) / 2,
        models.len()
    );
    println!("model: median {:.3} s over {runs} runs", median(&mut times));
    println!("distance from true pillars to the nearest model point: median {:.3} m", median(&mut dist));
}
