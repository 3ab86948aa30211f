//! Every malformed map, YAML or parameter file gets a one-line message naming the file, exit
//! status 2, no panic and no output directory.

use std::path::Path;
use std::process::{Command, Output};

fn semmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_semmap")).args(args).output().expect("semmap runs")
}

/// Runs decompose on `map` and checks the failure; returns stderr.
fn fails(map: &Path, extra: &[&str], expect: &[&str]) -> String {
    let out_dir = map.parent().unwrap().join("out");
    let mut args = vec!["decompose", map.to_str().unwrap(), "--out", out_dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = semmap(&args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{}: {err}", map.display());
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in {err:?}");
    }
    assert!(!out_dir.exists(), "no partial output");
    let leftovers: Vec<_> = std::fs::read_dir(map.parent().unwrap())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty());
    err
}

fn write_png(path: &Path, w: u32, h: u32) {
    let img = image::GrayImage::from_fn(w, h, |x, _| image::Luma([if x == 2 { 0 } else { 254 }]));
    img.save(path).unwrap();
}

fn yaml(dir: &Path, body: &str) -> std::path::PathBuf {
    let p = dir.join("map.yaml");
    std::fs::write(&p, body).unwrap();
    p
}

#[test]
fn bad_maps_exit_2_naming_the_file() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_png(&d.join("ok.png"), 20, 10);
    fails(&d.join("missing.yaml"), &[], &["missing.yaml", "cannot read"]);
    fails(&yaml(d, "image: ok.png\nresolution: [0.05\n"), &[], &["map.yaml:"]);
    fails(&yaml(d, "image: ok.png\nresolution: 0.05\nmode: fuzzy\n"), &[], &["map.yaml", "fuzzy"]);
    fails(&yaml(d, "image: ok.png\nresolution: 0\n"), &[], &["map.yaml", "resolution must be positive"]);
    fails(&yaml(d, "image: ok.png\nresolution: -0.05\n"), &[], &["resolution must be positive"]);
    fails(&yaml(d, "resolution: 0.05\n"), &[], &["map.yaml", "image"]);
    fails(&yaml(d, "image: ok.png\nresolution: 0.05\norigin: [1]\n"), &[], &["origin"]);
    fails(&yaml(d, "image: ok.png\nresolution: 0.05\nfree_thresh: 0.9\noccupied_thresh: 0.5\n"), &[], &["thresholds"]);
    fails(&yaml(d, "image: nothere.pgm\nresolution: 0.05\n"), &[], &["nothere.pgm"]);
    std::fs::write(d.join("garbage.pgm"), b"P5\n10 10\n255\nshort").unwrap();
    fails(&yaml(d, "image: garbage.pgm\nresolution: 0.05\n"), &[], &["garbage.pgm", "does not decode"]);
    std::fs::write(d.join("text.png"), b"this is not an image").unwrap();
    fails(&yaml(d, "image: text.png\nresolution: 0.05\n"), &[], &["text.png"]);
    std::fs::write(d.join("empty.pgm"), b"P5\n0 0\n255\n").unwrap();
    fails(&yaml(d, "image: empty.pgm\nresolution: 0.05\n"), &[], &["empty.pgm"]);
    image::GrayImage::from_pixel(8, 8, image::Luma([254])).save(d.join("free.png")).unwrap();
    fails(&yaml(d, "image: free.png\nresolution: 0.05\n"), &[], &["free.png", "no occupied cell"]);
    fails(&d.join("ok.png"), &[], &["--resolution"]);
    fails(&d.join("ok.png"), &["--resolution", "-1"], &["resolution must be positive"]);
}

#[test]
fn bad_parameter_file_names_line_and_column() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_png(&d.join("ok.png"), 20, 10);
    let m = yaml(d, "image: ok.png\nresolution: 0.05\n");
    std::fs::write(d.join("p.toml"), "[orientations]\nbins = 360\ncont = 2\n").unwrap();
    let pt = d.join("p.toml");
    fails(&m, &["--params", pt.to_str().unwrap()], &["p.toml:3:1", "cont"]);
    std::fs::write(&pt, "[lines\n").unwrap();
    fails(&m, &["--params", pt.to_str().unwrap()], &["p.toml:1:"]);
    fails(&m, &["--params", d.join("none.toml").to_str().unwrap()], &["none.toml"]);
    fails(&m, &["--orientations", "0"], &["--orientations"]);
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(semmap(&["decompose"]).status.code(), Some(2));
    assert_eq!(semmap(&["frobnicate"]).status.code(), Some(2));
    let t = tempfile::tempdir().unwrap();
    let out = semmap(&["synth", "warehouse", "--out", t.path().join("x").to_str().unwrap(), "--resolution", "0"]);
    assert_eq!(out.status.code(), Some(2));
}
