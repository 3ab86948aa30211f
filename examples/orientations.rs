//! Prints the weighted histogram of oriented gradients of a map, its Gaussian-mixture model
//! and the dominant orientations found in it, as TSV (degrees, histogram, model).
//!
//! `cargo run --release --example orientations -- MAP.yaml > hog.tsv`

use semmap::structure::{dominant_orientations, orientation_field};
use semmap::{load_map, Params};

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).ok_or_else(|| anyhow::anyhow!("usage: orientations MAP.yaml"))?;
    let grid = load_map(std::path::Path::new(&path), None)?;
    let p = Params::default();
    let field = orientation_field(&grid, &p.gradient);
    let o = dominant_orientations(&field, &p.orientations);
    let bins = o.histogram.len();
    println!("deg\thistogram\tmodel");
    for b in 0..bins {
        let deg = -90.0 + (b as f64 + 0.5) * 180.0 / bins as f64;
        println!("{deg:.2}\t{:.1}\t{:.1}", o.histogram[b], o.smoothed[b]);
    }
    for (a, s) in o.angles.iter().zip(&o.strengths) {
        eprintln!("orientation {:.3} deg, strength {s:.3}", grid.frame().orientation_to_world(*a).to_degrees());
    }
    Ok(())
}
