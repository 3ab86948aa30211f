//! Map input with nav2 map_io semantics: image kinds, modes, thresholds, negate, alpha,
//! origin and the pixel ↔ metre frame.

use semmap::grid::{load_map, LoadOptions, FREE, OCCUPIED, UNKNOWN};
use std::path::Path;

/// A 4×2 image whose top row is (254, 205, 127, 0) and bottom row (0, 0, 0, 254).
fn greys() -> Vec<u8> {
    vec![254, 205, 127, 0, 0, 0, 0, 254]
}

fn expected() -> Vec<u8> {
    vec![FREE, UNKNOWN, UNKNOWN, OCCUPIED, OCCUPIED, OCCUPIED, OCCUPIED, FREE]
}

fn yaml(dir: &Path, image: &str, extra: &str) -> std::path::PathBuf {
    let p = dir.join(format!("{image}.yaml"));
    // every field nav2 requires, unless `extra` gives it
    let defaults = ["negate: 0", "occupied_thresh: 0.65", "free_thresh: 0.196"];
    let given: Vec<&str> = extra.lines().filter_map(|l| l.split(':').next()).collect();
    let rest: String =
        defaults.iter().filter(|d| !given.contains(&d.split(':').next().unwrap())).map(|d| format!("{d}\n")).collect();
    std::fs::write(&p, format!("image: {image}\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\n{rest}{extra}")).unwrap();
    p
}

#[test]
fn every_image_kind_loads_the_same() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let g = greys();
    image::GrayImage::from_raw(4, 2, g.clone()).unwrap().save(d.join("grey.png")).unwrap();
    image::GrayImage::from_raw(4, 2, g.clone()).unwrap().save(d.join("grey.pgm")).unwrap();
    let rgb: Vec<u8> = g.iter().flat_map(|&v| [v, v, v]).collect();
    image::RgbImage::from_raw(4, 2, rgb).unwrap().save(d.join("rgb.png")).unwrap();
    let rgba: Vec<u8> = g.iter().flat_map(|&v| [v, v, v, 255]).collect();
    image::RgbaImage::from_raw(4, 2, rgba).unwrap().save(d.join("rgba.png")).unwrap();
    let la: Vec<u8> = g.iter().flat_map(|&v| [v, 255]).collect();
    image::GrayAlphaImage::from_raw(4, 2, la).unwrap().save(d.join("la.png")).unwrap();
    let g16: Vec<u16> = g.iter().map(|&v| u16::from(v) * 257).collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(4, 2, g16).unwrap().save(d.join("g16.png")).unwrap();
    for name in ["grey.png", "grey.pgm", "rgb.png", "rgba.png", "la.png", "g16.png"] {
        let grid = load_map(&yaml(d, name, ""), None).unwrap();
        assert_eq!(grid.cells(), expected().as_slice(), "{name}");
        assert_eq!((grid.width(), grid.height()), (4, 2));
    }
}

#[test]
fn alpha_below_255_is_unknown_and_colour_is_averaged() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // opaque red (mean 85 → p = 0.667 → occupied), translucent white, opaque white
    let px = [[255, 0, 0, 255], [255, 255, 255, 254], [255, 255, 255, 255], [0, 0, 0, 0]];
    let raw: Vec<u8> = px.iter().flatten().copied().collect();
    image::RgbaImage::from_raw(4, 1, raw).unwrap().save(d.join("c.png")).unwrap();
    let grid = load_map(&yaml(d, "c.png", ""), None).unwrap();
    assert_eq!(grid.cells(), &[OCCUPIED, UNKNOWN, FREE, UNKNOWN]);
}

#[test]
fn modes_negate_and_legacy_thresholds() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    image::GrayImage::from_raw(4, 2, greys()).unwrap().save(d.join("g.png")).unwrap();
    let neg = load_map(&yaml(d, "g.png", "negate: 1\n"), None).unwrap();
    assert_eq!(neg.cells(), &[OCCUPIED, OCCUPIED, UNKNOWN, FREE, FREE, FREE, FREE, OCCUPIED]);
    image::GrayImage::from_raw(4, 1, vec![0, 42, 100, 205]).unwrap().save(d.join("raw.png")).unwrap();
    let raw = load_map(&yaml(d, "raw.png", "mode: raw\n"), None).unwrap();
    assert_eq!(raw.cells(), &[0, 42, 100, UNKNOWN]);
    let scale = load_map(&yaml(d, "g.png", "mode: scale\n"), None).unwrap();
    assert!(scale.cells()[2] > 0 && scale.cells()[2] < 100, "127 keeps a graded occupancy: {}", scale.cells()[2]);
    // map_saver's old free_thresh 0.25 would turn 205 free; it stays unknown
    let legacy = load_map(&yaml(d, "g.png", "mode: trinary\nfree_thresh: 0.25\n"), None).unwrap();
    assert_eq!(legacy.cells(), expected().as_slice());
}

#[test]
fn frame_converts_pixels_and_metres_in_one_place() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    image::GrayImage::from_raw(4, 2, greys()).unwrap().save(d.join("g.png")).unwrap();
    let grid = load_map(&yaml(d, "g.png", ""), None).unwrap();
    let f = grid.frame();
    assert_eq!(f.origin, [-1.0, 2.0, 0.0]);
    // DESIGN §3: pixel (r, c) of an H-row image has centre x = ox + (c + 0.5)·res,
    // y = oy + (H − 1 − r + 0.5)·res
    for (r, c) in [(0, 0), (1, 3), (0, 2)] {
        let w = f.to_world(f.cell_center(r, c));
        assert!((w[0] - (-1.0 + (c as f64 + 0.5) * 0.1)).abs() < 1e-12);
        assert!((w[1] - (2.0 + (2.0 - 1.0 - r as f64 + 0.5) * 0.1)).abs() < 1e-12);
        assert_eq!(f.cell_at(f.to_grid(w)), Some((r, c)));
    }
    assert_eq!(f.cell_at([-0.1, 0.5]), None);
    // a bare image takes its resolution from the options, origin 0
    let bare = load_map(&d.join("g.png"), Some(&LoadOptions { resolution: 0.5, ..LoadOptions::default() })).unwrap();
    assert_eq!(bare.frame().resolution, 0.5);
    assert_eq!(bare.frame().origin, [0.0; 3]);
    assert_eq!(bare.cells(), expected().as_slice());
}

#[test]
fn yaw_rotates_the_frame() {
    let f = semmap::MapFrame { resolution: 1.0, origin: [0.0, 0.0, std::f64::consts::FRAC_PI_2], width: 2, height: 2 };
    let w = f.to_world([1.0, 0.0]);
    assert!(w[0].abs() < 1e-12 && (w[1] - 1.0).abs() < 1e-12);
    let back = f.to_grid(w);
    assert!((back[0] - 1.0).abs() < 1e-12 && back[1].abs() < 1e-12);
    assert!((f.orientation_to_world(0.0) + std::f64::consts::FRAC_PI_2).abs() < 1e-12, "folded into [-90, 90)");
}
