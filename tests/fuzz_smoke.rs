//! The fuzz targets, briefly, on the stable toolchain and in every CI run: each replays its
//! seeds (`fuzz/seeds/TARGET`, where the inputs of crashes found by libFuzzer are kept) and
//! then a fixed number of deterministic mutations of them, so a failure here reproduces by
//! running the test again. The long, coverage-guided run is `fuzz/run 600` (libFuzzer on
//! nightly); `SEMMAP_FUZZ_MUTATIONS` sets how many mutations this one tries.

#[path = "../fuzz/targets.rs"]
mod targets;

use rand::{Rng as _, RngCore, SeedableRng};
use std::path::Path;

/// A fixed-seed generator: the same mutations on every machine.
type Rng = rand_xoshiro::Xoshiro256PlusPlus;

/// A number below `n` (0 when `n` is 0).
fn below(rng: &mut Rng, n: usize) -> usize {
    rng.gen_range(0..n.max(1))
}

/// Bytes that open or close structure, or start a multi-byte character.
const INTERESTING: &[u8] = b"\0\xff\x80\xe2\xef{}()[]\"'\\\n\r\t-+.,:;=#!/|&^*?%019eE";
const MAX_LEN: usize = 65_536;

/// One to four stacked edits of `input`, bytes from `other` spliced in for some.
fn mutate(rng: &mut Rng, input: &[u8], other: &[u8]) -> Vec<u8> {
    let mut b = input.to_vec();
    for _ in 0..1 + below(rng, 4) {
        let at = below(rng, b.len() + 1);
        match below(rng, 7) {
            0 if !b.is_empty() => {
                let i = at.min(b.len() - 1);
                b[i] ^= 1 << below(rng, 8);
            }
            1 if !b.is_empty() => {
                let i = at.min(b.len() - 1);
                b[i] = INTERESTING[below(rng, INTERESTING.len())];
            }
            2 => {
                let end = (at + 1 + below(rng, 16)).min(b.len());
                b.drain(at.min(end)..end);
            }
            3 => {
                // a stretch repeated in place: deeper nesting, longer lists
                let end = (at + 1 + below(rng, 64)).min(b.len());
                let chunk = b[at.min(end)..end].repeat(1 + below(rng, 8));
                b.splice(end..end, chunk);
            }
            4 => {
                let bytes: Vec<u8> = (0..1 + below(rng, 8)).map(|_| rng.next_u64() as u8).collect();
                b.splice(at..at, bytes);
            }
            5 if !other.is_empty() => {
                let from = below(rng, other.len());
                b.truncate(at);
                b.extend_from_slice(&other[from..]);
            }
            _ if !other.is_empty() => {
                let from = below(rng, other.len());
                let end = (from + 1 + below(rng, 256)).min(other.len());
                b.splice(at..at, other[from..end].iter().copied());
            }
            _ => {}
        }
        b.truncate(MAX_LEN);
    }
    b
}

/// The seeds of a target: the regular files of its seed folder, in name order.
fn seeds(name: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds").join(name);
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a seed folder entry").path())
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).expect("a seed")).collect()
}

/// Runs `name`'s seeds and mutations; an input that panics is saved under target/ and named.
fn fuzz(name: &str) {
    let target = targets::TARGETS.iter().find(|(n, _)| *n == name).expect("a known target").1;
    let seeds = seeds(name);
    assert!(!seeds.is_empty(), "no seeds for {name}");
    let mutations = std::env::var("SEMMAP_FUZZ_MUTATIONS").ok().and_then(|v| v.parse().ok()).unwrap_or(20_000);
    let mut rng = Rng::seed_from_u64(0x9E37_79B9_7F4A_7C15 ^ name.len() as u64);
    let inputs = seeds.iter().cloned().chain((0..mutations).map(|_| {
        let (a, b) = (below(&mut rng, seeds.len()), below(&mut rng, seeds.len()));
        mutate(&mut rng, &seeds[a], &seeds[b])
    }));
    for (i, input) in inputs.enumerate() {
        if std::panic::catch_unwind(|| target(&input)).is_err() {
            let saved = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-{name}-{i}"));
            std::fs::write(&saved, &input).expect("the failing input saved");
            panic!("fuzz target {name} panicked on input {i}, saved as {}", saved.display());
        }
    }
    let _ = std::fs::remove_dir_all(targets::scratch());
}

#[test]
fn rules() {
    fuzz("rules");
}

#[test]
fn map() {
    fuzz("map");
}

#[test]
fn landmarks() {
    fuzz("landmarks");
}

#[test]
fn suite() {
    fuzz("suite");
}

#[test]
fn decomposition() {
    fuzz("decomposition");
}

#[test]
fn query() {
    fuzz("query");
}

#[test]
fn every_target_has_a_test_and_seeds() {
    let names: Vec<_> = targets::TARGETS.iter().map(|t| t.0).collect();
    assert_eq!(names, ["rules", "map", "landmarks", "suite", "decomposition", "query"]);
    let bins = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/fuzz_targets")).unwrap();
    let mut bins: Vec<_> = bins.map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    bins.sort();
    let mut expected: Vec<_> = names.iter().map(|n| format!("{n}.rs")).collect();
    expected.sort();
    assert_eq!(bins, expected, "a libFuzzer target without its smoke test, or the reverse");
}
