//! Times the raycast features of Paper C (Table I) on a map and prints their means.
//!
//! `cargo run --release --example features -- MAP.yaml`

use semmap::places::{features, sample_origins, RaycastParams, FEATURE_NAMES};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).ok_or_else(|| anyhow::anyhow!("usage: features MAP.yaml"))?;
    let grid = semmap::load_map(std::path::Path::new(&path), None)?;
    let p = RaycastParams::default();
    let stride = (p.stride_m / grid.frame().resolution).round() as usize;
    let origins = sample_origins(&grid, stride);
    let t = Instant::now();
    let f = features(&grid, &origins, &p);
    let t_f = t.elapsed().as_secs_f64();
    println!(
        "{} x {} px: {} origins at {} m, {} beams: {t_f:.2} s",
        grid.width(),
        grid.height(),
        origins.len(),
        p.stride_m,
        p.beams
    );
    for (k, name) in FEATURE_NAMES.iter().enumerate() {
        let mean = f.iter().map(|x| x[k]).sum::<f64>() / f.len().max(1) as f64;
        println!("  {name:<22} mean {mean:.3}");
    }
    Ok(())
}
