//! Prints the weighted histogram of oriented gradients of a map, its Gaussian-mixture model
//! and the dominant orientations found in it, as TSV (degrees, histogram, model); with
//! `--radiogram K`, the radiogram of orientation K and its CWT peaks instead.
//!
//! `cargo run --release --example orientations -- MAP.yaml [--radiogram K] > out.tsv`

use semmap::structure::{dominant_orientations, edge_field, find_peaks_cwt, orientation_field, radiogram};
use semmap::{load_map, Params};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().ok_or_else(|| anyhow::anyhow!("usage: orientations MAP.yaml [--radiogram K]"))?;
    let grid = load_map(std::path::Path::new(path), None)?;
    let p = Params::default();
    let o = dominant_orientations(&orientation_field(&grid, &p.gradient), &p.orientations);
    for (a, s) in o.angles.iter().zip(&o.strengths) {
        eprintln!("orientation {:.3} deg, strength {s:.3}", grid.frame().orientation_to_world(*a).to_degrees());
    }
    if let Some(k) = args.iter().position(|a| a == "--radiogram").and_then(|i| args.get(i + 1)) {
        let k: usize = k.parse()?;
        let theta = *o.angles.get(k).ok_or_else(|| anyhow::anyhow!("no orientation {k}"))?;
        let field = edge_field(&grid, &p.gradient);
        let (sig, rho0) = radiogram(&field, theta, p.lines.alignment_tolerance_deg.to_radians());
        let peaks = find_peaks_cwt(&sig, &p.lines.cwt, false);
        println!("rho_px\tradiogram\tpeak_width");
        for (i, v) in sig.iter().enumerate() {
            let w = peaks.iter().find(|pk| pk.index == i).map_or(String::new(), |pk| format!("{}", pk.width));
            println!("{:.1}\t{v:.1}\t{w}", rho0 + i as f64);
        }
        return Ok(());
    }
    let bins = o.histogram.len();
    println!("deg\thistogram\tmodel");
    for b in 0..bins {
        let deg = -90.0 + (b as f64 + 0.5) * 180.0 / bins as f64;
        println!("{deg:.2}\t{:.1}\t{:.1}", o.histogram[b], o.smoothed[b]);
    }
    Ok(())
}
