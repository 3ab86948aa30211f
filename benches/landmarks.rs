//! Landmark-map benchmark (issues #6 and #18). Three maps:
//!
//! - **Fig. 6**: a synthetic warehouse of 250 m × 72 m with 77 lines of pillars (Paper A
//!   Fig. 6), 27 pillars each 2.6 m apart, uniform noise of ±5 cm and 3% of the pillars
//!   missing (over 2000 landmarks). The lines stand in pairs, a rack's front and back 1.1 m
//!   apart, with 5.4 m (an aisle and a flue) between pairs, so the rows across the corridors
//!   are not regular.
//! - **Back to back**: other dimensions, as another generator would draw them: 76 lines of 42
//!   pillars 2.7 m apart (3 000–3 200 landmarks), racks back to back (their pillars 0.3 m
//!   apart) with 3.5 m aisles, turned 12°, Gaussian noise of 3 cm, 3% missing.
//! - **Random**: 200 000 landmarks uniform over 1 km × 1 km (no line at all): bounded time
//!   and memory.
//! - **Draws**: 40 rack layouts drawn at random (fixed seed): 20–100 lines of 15–60 pillars,
//!   pitch 1.8–3.6 m, a rack's two lines 0.3–1.5 m apart, aisles 2.8–6 m, any direction,
//!   0–8% missing, Gaussian noise of 1–5 cm; the distribution of the share of lines found,
//!   of lines modelled twice and of the time.
//!
//! For each: the median time of `landmarks::model` over several runs, the models, the lines
//! found (one model holds nine in ten of the line's pillars and none of another line's),
//! lines with more than one model, and the median distance from each true pillar to the
//! nearest model point. Last, the process's peak memory.
//!
//! `cargo bench --bench landmarks` (`SEMMAP_BENCH_RUNS`, `SEMMAP_BENCH_VERBOSE`).

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use semmap::landmarks::{self, Landmark, LandmarkParams};
use std::time::Instant;

mod support;
use support::median;

type Rng64 = rand_xoshiro::Xoshiro256PlusPlus;

/// Landmarks, the true pillars and, per landmark, its line.
struct Map {
    lms: Vec<Landmark>,
    truth: Vec<[f64; 2]>,
    line_of: Vec<usize>,
    lines: usize,
}

/// `lines` lines of `per_line` pillars `pitch` apart along y, in pairs `pair` apart with `aisle`
/// between pairs, turned by `turn_deg`; noise by `noise`, `missing` of the pillars left out.
#[allow(clippy::too_many_arguments)]
fn racks(
    lines: usize,
    per_line: usize,
    pitch: f64,
    pair: f64,
    aisle: f64,
    turn_deg: f64,
    missing: f64,
    rng: &mut Rng64,
    noise: impl Fn(&mut Rng64) -> f64,
    sd: f64,
) -> Map {
    let (s, c) = turn_deg.to_radians().sin_cos();
    let mut map = Map { lms: Vec::new(), truth: Vec::new(), line_of: Vec::new(), lines };
    for line in 0..lines {
        let x = 1.0 + (pair + aisle) * (line / 2) as f64 + pair * (line % 2) as f64;
        for j in 0..per_line {
            let (px, py) = (x, 1.0 + pitch * j as f64);
            let p = [px * c - py * s, px * s + py * c];
            map.truth.push(p);
            if rng.gen_bool(missing) {
                continue;
            }
            map.line_of.push(line);
            let (nx, ny) = (noise(rng), noise(rng));
            map.lms.push(Landmark { x: p[0] + nx, y: p[1] + ny, cov_xx: sd * sd, cov_xy: 0.0, cov_yy: sd * sd });
        }
    }
    map
}

/// What modelling a map gave: the models, the lines found and modelled twice, the median time.
struct Outcome {
    models: Vec<landmarks::RackModel>,
    found: usize,
    twice: usize,
    seconds: f64,
}

fn measure(map: &Map, runs: usize) -> Outcome {
    let mut times = Vec::new();
    let mut models = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        models = landmarks::model(&map.lms, &LandmarkParams::default());
        times.push(t.elapsed().as_secs_f64());
    }
    let pillars_of = |line: usize| map.line_of.iter().filter(|&&l| l == line).count();
    let holds = |m: &landmarks::RackModel, line: usize| m.landmarks.iter().filter(|&&i| map.line_of[i] == line).count();
    let found = (0..map.lines)
        .filter(|&line| {
            models.iter().any(|m| {
                m.landmarks.iter().all(|&i| map.line_of[i] == line) && holds(m, line) * 10 >= pillars_of(line) * 9
            })
        })
        .count();
    // a line is modelled twice when two models each hold a third of its pillars
    let twice = (0..map.lines)
        .filter(|&line| models.iter().filter(|m| holds(m, line) * 3 >= pillars_of(line)).count() > 1)
        .count();
    Outcome { models, found, twice, seconds: median(&mut times) }
}

fn report(name: &str, map: &Map, runs: usize) {
    let Outcome { models, found, twice, seconds } = measure(map, runs);
    let pillars_of = |line: usize| map.line_of.iter().filter(|&&l| l == line).count();
    let holds = |m: &landmarks::RackModel, line: usize| m.landmarks.iter().filter(|&&i| map.line_of[i] == line).count();
    // SEMMAP_BENCH_VERBOSE: every line not modelled whole by one model of its own, with the
    // models holding its pillars (model, its pillars of the line, all its pillars) and the
    // pillars no model holds
    if std::env::var_os("SEMMAP_BENCH_VERBOSE").is_some() {
        let modelled: std::collections::BTreeSet<usize> =
            models.iter().flat_map(|m| m.landmarks.iter().copied()).collect();
        for line in 0..map.lines {
            let held: Vec<(usize, usize, usize)> = models
                .iter()
                .enumerate()
                .filter(|(_, m)| holds(m, line) > 0)
                .map(|(k, m)| (k, holds(m, line), m.landmarks.len()))
                .collect();
            if held.len() != 1 || held[0].1 != pillars_of(line) || held[0].2 != held[0].1 {
                let lost: Vec<(f64, f64)> = (0..map.lms.len())
                    .filter(|&i| map.line_of[i] == line && !modelled.contains(&i))
                    .map(|i| (map.lms[i].x, map.lms[i].y))
                    .collect();
                println!("  line {line} ({} pillars): models {held:?}, not modelled {lost:.2?}", pillars_of(line));
            }
        }
    }
    println!(
        "{name}: {} landmarks, {} lines; {} models, {found} lines found, {twice} modelled twice",
        map.lms.len(),
        map.lines,
        models.len()
    );
    println!("  model: median {seconds:.3} s over {runs} runs");
    if map.lines > 0 {
        let points: Vec<[f64; 2]> = models.iter().flat_map(|m| m.points()).collect();
        let mut dist: Vec<f64> = map
            .truth
            .iter()
            .map(|p| points.iter().map(|q| (p[0] - q[0]).hypot(p[1] - q[1])).fold(f64::INFINITY, f64::min))
            .collect();
        println!("  distance from true pillars to the nearest model point: median {:.3} m", median(&mut dist));
    }
}

/// Rack layouts of other dimensions than ours, drawn at random: the spread of the outcomes.
fn draws(rng: &mut Rng64) {
    let (mut share, mut twice, mut seconds, mut sizes) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..40 {
        let lines = 2 * rng.gen_range(10..=50);
        let sd = rng.gen_range(0.01..0.05);
        let gauss = Normal::new(0.0, sd).expect("a normal distribution");
        let (per_line, pitch, pair, aisle) =
            (rng.gen_range(15..=60), rng.gen_range(1.8..3.6), rng.gen_range(0.3..1.5), rng.gen_range(2.8..6.0));
        let (turn, missing) = (rng.gen_range(0.0..180.0), rng.gen_range(0.0..0.08));
        let map = racks(lines, per_line, pitch, pair, aisle, turn, missing, rng, |r| gauss.sample(r), sd);
        let o = measure(&map, 1);
        if o.found * 10 < lines * 9 || o.twice > 0 {
            println!(
                "  a weak draw: {lines} lines of {per_line}, pitch {pitch:.2} m, pair {pair:.2} m, aisle {aisle:.2} m, \
                 {turn:.1}°, {:.0}% missing, noise {:.3} m: {} found, {} twice, {} models",
                missing * 100.0,
                sd,
                o.found,
                o.twice,
                o.models.len()
            );
        }
        share.push(o.found as f64 / lines as f64);
        twice.push(o.twice as f64);
        seconds.push(o.seconds);
        sizes.push(map.lms.len() as f64);
    }
    let spread = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[0], v[v.len() / 10], median(v), v[v.len() - 1])
    };
    let (lo, _, _, hi) = spread(&mut sizes);
    println!("Draws: 40 layouts of {lo}–{hi} landmarks (min / 10th percentile / median / max)");
    let (a, b, c, d) = spread(&mut share);
    println!("  share of lines found: {a:.3} / {b:.3} / {c:.3} / {d:.3}");
    let (a, b, c, d) = spread(&mut twice);
    println!("  lines modelled twice: {a} / {b} / {c} / {d}");
    let (a, b, c, d) = spread(&mut seconds);
    println!("  model time: {a:.3} / {b:.3} / {c:.3} / {d:.3} s");
}

fn main() {
    let (runs, _, _) = support::settings(3);
    let mut rng = Rng64::seed_from_u64(6);
    let fig6 = racks(77, 27, 2.6, 1.1, 5.4, 0.0, 0.03, &mut rng, |r| r.gen_range(-0.05..=0.05), 0.05);
    report("Fig. 6", &fig6, runs);
    let gauss = Normal::new(0.0, 0.03).expect("a normal distribution");
    let back = racks(76, 42, 2.7, 0.3, 3.5, 12.0, 0.03, &mut rng, |r| gauss.sample(r), 0.03);
    report("Back to back", &back, runs);
    let random = Map {
        lms: (0..200_000)
            .map(|_| Landmark {
                x: rng.gen_range(0.0..1000.0),
                y: rng.gen_range(0.0..1000.0),
                cov_xx: 0.0025,
                cov_xy: 0.0,
                cov_yy: 0.0025,
            })
            .collect(),
        truth: Vec::new(),
        line_of: Vec::new(),
        lines: 0,
    };
    report("Random", &random, runs.min(3));
    draws(&mut rng);
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    if let Some(hwm) = status.lines().find(|l| l.starts_with("VmHWM")) {
        println!("peak memory: {}", hwm.trim_start_matches("VmHWM:").trim());
    }
}
