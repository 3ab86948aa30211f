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

/// A map YAML with every field nav2 requires, `fields` first (serde takes the first of a
/// repeated key as an error, so the cases below override by leaving a field out instead).
fn nav2(fields: &str, leave_out: &[&str]) -> String {
    let all = [
        ("image", "image: ok.png"),
        ("resolution", "resolution: 0.05"),
        ("origin", "origin: [0.0, 0.0, 0.0]"),
        ("negate", "negate: 0"),
        ("occupied_thresh", "occupied_thresh: 0.65"),
        ("free_thresh", "free_thresh: 0.196"),
    ];
    let given: Vec<&str> = fields.lines().filter_map(|l| l.split(':').next()).collect();
    let mut out = String::from(fields);
    for (k, line) in all {
        if !given.contains(&k) && !leave_out.contains(&k) {
            out += line;
            out.push('\n');
        }
    }
    out
}

#[test]
fn bad_maps_exit_2_naming_the_file() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_png(&d.join("ok.png"), 20, 10);
    fails(&d.join("missing.yaml"), &[], &["missing.yaml", "cannot read"]);
    fails(&yaml(d, &nav2("resolution: [0.05\n", &[])), &[], &["map.yaml:"]);
    fails(&yaml(d, &nav2("mode: fuzzy\n", &[])), &[], &["map.yaml", "fuzzy"]);
    fails(&yaml(d, &nav2("resolution: 0\n", &[])), &[], &["map.yaml", "resolution must be positive"]);
    fails(&yaml(d, &nav2("resolution: -0.05\n", &[])), &[], &["resolution must be positive"]);
    fails(&yaml(d, &nav2("resolution: 1e-300\n", &[])), &[], &["map.yaml", "resolution", "outside"]);
    fails(&yaml(d, &nav2("resolution: 1e300\n", &[])), &[], &["map.yaml", "resolution", "outside"]);
    fails(&yaml(d, &nav2("", &["image"])), &[], &["map.yaml", "image"]);
    fails(&yaml(d, &nav2("origin: [1]\n", &[])), &[], &["origin"]);
    fails(&yaml(d, &nav2("origin: [1, 2]\n", &[])), &[], &["origin", "three values"]);
    fails(&yaml(d, &nav2("", &["origin"])), &[], &["map.yaml", "origin"]);
    fails(&yaml(d, &nav2("", &["negate"])), &[], &["map.yaml", "negate"]);
    fails(&yaml(d, &nav2("negate: 2\n", &[])), &[], &["map.yaml", "negate", "0 or 1"]);
    fails(&yaml(d, &nav2("negate: -1\n", &[])), &[], &["map.yaml", "negate", "0 or 1"]);
    fails(&yaml(d, &nav2("negate: \"yes\"\n", &[])), &[], &["map.yaml", "negate", "0 or 1"]);
    fails(&yaml(d, &nav2("", &["free_thresh"])), &[], &["map.yaml", "free_thresh"]);
    fails(&yaml(d, &nav2("free_thresh: 0.9\noccupied_thresh: 0.5\n", &[])), &[], &["thresholds"]);
    fails(&yaml(d, &nav2("image: nothere.pgm\n", &[])), &[], &["nothere.pgm"]);
    std::fs::write(d.join("garbage.pgm"), b"P5\n10 10\n255\nshort").unwrap();
    fails(&yaml(d, &nav2("image: garbage.pgm\n", &[])), &[], &["garbage.pgm", "does not decode"]);
    std::fs::write(d.join("text.png"), b"this is not an image").unwrap();
    fails(&yaml(d, &nav2("image: text.png\n", &[])), &[], &["text.png"]);
    std::fs::write(d.join("empty.pgm"), b"P5\n0 0\n255\n").unwrap();
    fails(&yaml(d, &nav2("image: empty.pgm\n", &[])), &[], &["empty.pgm"]);
    // a header claiming 200 000 x 200 000 pixels is refused before a pixel is allocated
    std::fs::write(d.join("huge.pgm"), b"P5\n200000 200000\n255\n\0\0\0\0").unwrap();
    fails(&yaml(d, &nav2("image: huge.pgm\n", &[])), &[], &["huge.pgm", "pixels"]);
    image::GrayImage::from_pixel(8, 8, image::Luma([254])).save(d.join("free.png")).unwrap();
    fails(&yaml(d, &nav2("image: free.png\n", &[])), &[], &["free.png", "no occupied cell"]);
    // a device or a FIFO named as the image neither blocks nor reads forever
    fails(&yaml(d, &nav2("image: /dev/urandom\n", &[])), &[], &["/dev/urandom", "not a regular file"]);
    let fifo = d.join("fifo.pgm");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    fails(&yaml(d, &nav2("image: fifo.pgm\n", &[])), &[], &["fifo.pgm", "not a regular file"]);
    fails(&d.join("ok.png"), &[], &["--resolution"]);
    fails(&d.join("ok.png"), &["--resolution", "-1"], &["resolution must be positive"]);
    // a byte-order mark before the YAML is no reason to miss its fields
    let bom = d.join("bom.yaml");
    std::fs::write(&bom, [&b"\xef\xbb\xbf"[..], nav2("", &[]).as_bytes()].concat()).unwrap();
    let out = semmap(&["decompose", bom.to_str().unwrap(), "--out", d.join("bom-out").to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `--out` naming a file, or a folder of the user's, is refused before any work: exit 2, the
/// file and the folder as they were. A folder semmap wrote is replaced whole, and what a killed
/// run left behind is cleared.
#[test]
fn output_folders_of_the_users_are_never_touched() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_png(&d.join("ok.png"), 20, 10);
    let map = yaml(d, &nav2("", &[]));
    let run = |out: &Path| semmap(&["decompose", map.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let file = d.join("notes.txt");
    std::fs::write(&file, "mine").unwrap();
    let out = run(&file);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("notes.txt") && err.contains("not a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    let mine = d.join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "x").unwrap();
    let out = run(&mine);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("did not write"), "{err}");
    assert!(mine.join("thesis.tex").exists() && !mine.join("decomposition.json").exists());
    // semmap's own folder is replaced, and a partial folder of a dead process is removed
    let ours = d.join("ours");
    assert!(run(&ours).status.success());
    std::fs::create_dir(d.join(".ours.partial-999999999")).unwrap();
    assert!(run(&ours).status.success());
    assert!(ours.join("decomposition.json").exists());
    let left: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn bad_parameter_file_names_line_and_column() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_png(&d.join("ok.png"), 20, 10);
    let m = yaml(d, &nav2("", &[]));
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

/// A landmark map too large for the closed-form Hough transform's pairs is refused at once,
/// not after minutes and gigabytes.
#[test]
fn a_landmark_map_too_large_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let csv = t.path().join("many.csv");
    let mut text = String::from("x,y,cov_xx,cov_xy,cov_yy\n");
    for i in 0..=semmap::landmarks::MAX_LANDMARKS {
        text += &format!("{},{},0.01,0,0.01\n", i % 100, i / 100);
    }
    std::fs::write(&csv, text).unwrap();
    let out_dir = t.path().join("out");
    let started = std::time::Instant::now();
    let out = semmap(&["landmarks", csv.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let count = format!("{} landmarks", semmap::landmarks::MAX_LANDMARKS + 1);
    assert!(err.contains("many.csv") && err.contains(&count), "{err}");
    assert!(started.elapsed() < std::time::Duration::from_secs(5));
    assert!(!out_dir.exists());
}
