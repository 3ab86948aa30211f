//! Region segmentation (Paper C II-D) of a map: writes the Gabor-texture clusters as a
//! picture and prints the regions the guillotine cuts fit to them.
//!
//! `cargo run --release --example regions -- MAP.yaml OUT.png`

use semmap::structure::{partition, texture, RegionParams};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (Some(map), Some(out)) = (args.next(), args.next()) else {
        anyhow::bail!("usage: regions MAP.yaml OUT.png");
    };
    let grid = semmap::load_map(std::path::Path::new(&map), None)?;
    let p = RegionParams::default();
    let t0 = std::time::Instant::now();
    let t = texture(&grid, &p);
    let bounds = semmap::decomposition::clip_bounds(&grid, true, 2);
    let part = partition(&t, grid.height(), bounds, &p, grid.frame().resolution);
    println!("texture {} x {} cells, {:.2} s", t.width, t.height, t0.elapsed().as_secs_f64());
    for r in part.leaves() {
        println!("region {r:?}");
    }
    let palette = [[228u8, 26, 28], [55, 126, 184], [77, 175, 74], [152, 78, 163], [255, 127, 0], [166, 86, 40]];
    let img = image::RgbImage::from_fn(t.width as u32, t.height as u32, |x, y| {
        let l = t.labels[y as usize * t.width + x as usize];
        image::Rgb(l.map_or([255, 255, 255], |l| palette[l as usize % palette.len()]))
    });
    img.save(&out)?;
    Ok(())
}
