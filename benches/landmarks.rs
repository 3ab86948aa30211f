//! Landmark-map benchmark (issue #6): a synthetic warehouse of 250 m × 72 m with 77 lines of
//! pillars (Paper A Fig. 6), 27 pillars each 2.6 m apart, uniform noise of ±5 cm and 3% of the
//! pillars missing (over 2000 landmarks). The lines stand in pairs, a rack's front and back 1.1 m apart, with 5.4 m
//! (an aisle and a flue) between pairs, so the rows across the corridors are not regular. Prints the median time of `landmarks::model` over several runs, the models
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
    let (mut lms, mut truth, mut line_of) = (Vec::new(), Vec::new(), Vec::new());
    for line in 0..77 {
        let x = 1.0 + 6.5 * (line / 2) as f64 + 1.1 * (line % 2) as f64;
        for j in 0..27 {
            let p = [x, 1.0 + 2.6 * j as f64];
            truth.push((p, line));
            if rng.gen_bool(0.03) {
                continue;
            }
            let noise = |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| rng.gen_range(-0.05..=0.05);
            line_of.push(line);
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
    // a line is found when one model holds nine in ten of its pillars and none of another's
    let found = (0..77)
        .filter(|&line| {
            let all = line_of.iter().filter(|&&l| l == line).count();
            models.iter().any(|m| m.landmarks.iter().all(|&i| line_of[i] == line) && m.landmarks.len() * 10 >= all * 9)
        })
        .count();
    let mut dist: Vec<f64> = truth
        .iter()
        .map(|(p, _)| points.iter().map(|q| (p[0] - q[0]).hypot(p[1] - q[1])).fold(f64::INFINITY, f64::min))
        .collect();
    println!(
        "{} landmarks, {} intersections; {} models, {found} of the 77 lines found",
        lms.len(),
        lms.len() * (lms.len() - 1) / 2,
        models.len()
    );
    println!("model: median {:.3} s over {runs} runs", median(&mut times));
    println!("distance from true pillars to the nearest model point: median {:.3} m", median(&mut dist));
}
