//! `semmap run` end to end on the real office maps of `../shared/data/rooms` (issue #20: at
//! most 1 s and 300 MB per map). Runs the built binary on each map several times and prints,
//! per map, the median and minimum wall time, the peak resident memory of the process and the
//! median `rooms` and `place categories` stages of its `timings.json`; then the distribution
//! of the medians over the maps.
//!
//! `cargo bench --bench rooms` (`SEMMAP_BENCH_RUNS`, default 3; `SEMMAP_ROOMS_DIR` for
//! another folder of maps at 0.05 m/px). Skips, saying so, when the folder is absent.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

mod support;
use support::median;

/// Wall seconds and peak resident memory (MB) of one run of the binary.
// the child is reaped by wait4, which std's Child::wait cannot replace: it alone reports the
// child's peak resident set
#[allow(clippy::zombie_processes)]
fn run_once(args: &[&std::ffi::OsStr]) -> (f64, f64) {
    let t = Instant::now();
    let child = Command::new(env!("CARGO_BIN_EXE_semmap"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("semmap starts");
    let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    let seconds = t.elapsed().as_secs_f64();
    assert!(pid > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "semmap run failed: {args:?}");
    (seconds, usage.ru_maxrss as f64 / 1024.0)
}

fn stage(out: &Path, name: &str) -> f64 {
    let text = std::fs::read_to_string(out.join("timings.json")).expect("timings.json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("timings.json is JSON");
    json[name].as_f64().unwrap_or_else(|| panic!("{}: no stage {name}", out.display()))
}

fn main() {
    let (runs, _, _) = support::settings(3);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::var_os("SEMMAP_ROOMS_DIR").map_or_else(|| root.join("../shared/data/rooms"), PathBuf::from);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        println!("{}: no such folder, nothing to measure", dir.display());
        return;
    };
    let mut maps: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "png") && !p.to_string_lossy().ends_with("_gt_segmentation.png"))
        .collect();
    maps.sort();
    let rules = root.join("rules/office.rules");
    let scratch = tempfile::tempdir().expect("a scratch folder");
    println!("| map | median s | min s | peak MB | rooms s | place categories s |");
    println!("|---|---|---|---|---|---|");
    let mut medians = Vec::new();
    for map in &maps {
        let name = map.file_stem().expect("a file name").to_string_lossy().into_owned();
        let (mut walls, mut peak, mut rooms, mut categories) = (Vec::new(), 0.0f64, Vec::new(), Vec::new());
        for k in 0..runs {
            let out = scratch.path().join(format!("{name}-{k}"));
            let args = [
                "run".as_ref(),
                map.as_os_str(),
                "--resolution".as_ref(),
                "0.05".as_ref(),
                "--rules".as_ref(),
                rules.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ];
            let (seconds, mb) = run_once(&args);
            walls.push(seconds);
            peak = peak.max(mb);
            rooms.push(stage(&out, "rooms"));
            categories.push(stage(&out, "place categories"));
        }
        let fastest = walls.iter().copied().fold(f64::INFINITY, f64::min);
        let m = median(&mut walls);
        println!(
            "| {name} | {m:.2} | {fastest:.2} | {peak:.0} | {:.3} | {:.3} |",
            median(&mut rooms),
            median(&mut categories)
        );
        medians.push(m);
    }
    if medians.is_empty() {
        return;
    }
    medians.sort_by(f64::total_cmp);
    let at = |q: f64| medians[((q * medians.len() as f64).ceil() as usize).saturating_sub(1)];
    println!(
        "{} maps, {runs} runs each: median wall min {:.2} s, p10 {:.2} s, median {:.2} s, max {:.2} s; {} at most 1 s",
        medians.len(),
        medians[0],
        at(0.1),
        median(&mut medians.clone()),
        medians[medians.len() - 1],
        medians.iter().filter(|&&s| s <= 1.0).count()
    );
}
