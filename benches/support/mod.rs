//! What the bench binaries share: their settings from the environment and the median.

/// Runs (`SEMMAP_BENCH_RUNS`, default `default_runs`) and the warehouse's size in metres
/// (`SEMMAP_BENCH_SIZE=WxL`, default 190 × 270).
pub fn settings(default_runs: usize) -> (usize, f64, f64) {
    let runs = std::env::var("SEMMAP_BENCH_RUNS").ok().and_then(|v| v.parse().ok()).unwrap_or(default_runs);
    let (w, l) = std::env::var("SEMMAP_BENCH_SIZE")
        .ok()
        .and_then(|v| v.split_once('x').and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?))))
        .unwrap_or((190.0, 270.0));
    (runs.max(1), w, l)
}

pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
