//! Stable-toolchain smoke runs of the fuzz cases the coverage-guided `cargo fuzz` targets run:
//! the importer (`fuzz/common.rs`: seeds mutated at random by bit flips, byte runs, splices and
//! numbers replaced by extreme values) and the render-graph compiler (`fuzz/graph.rs`: random
//! frames, every hazard checked against the emitted barriers by a reference model), each for
//! `FUZZ_SECONDS` (default 5; CI runs 60). A failing input is written to `out/fuzz/` with the
//! seed that reproduces the run. CPU only.
#![forbid(unsafe_code)]

#[path = "../fuzz/common.rs"]
mod common;
#[path = "../fuzz/graph.rs"]
mod graph;

use std::time::{Duration, Instant};

/// xorshift64*: small, seedable, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const EXTREMES: [&str; 12] = [
    "0",
    "-1",
    "1",
    "2",
    "65535",
    "4294967295",
    "2147483648",
    "-2147483649",
    "1e38",
    "-1e38",
    "1e999",
    "0.5",
];

/// One mutation of `data`.
fn mutate(rng: &mut Rng, data: &mut Vec<u8>, seeds: &[Vec<u8>]) {
    let len = data.len().max(1);
    match rng.below(6) {
        0 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(len).min(data.len().saturating_sub(1));
                if let Some(b) = data.get_mut(i) {
                    *b ^= 1 << rng.below(8);
                }
            }
        }
        1 => {
            let i = rng.below(len);
            let n = rng.below(16);
            let v = rng.next() as u8;
            for k in i..(i + n).min(data.len()) {
                data[k] = v;
            }
        }
        2 => {
            let i = rng.below(len).min(data.len());
            let j = (i + rng.below(64)).min(data.len());
            data.drain(i..j);
        }
        3 => {
            // Splice a run of another seed in.
            let other = &seeds[rng.below(seeds.len())];
            if !other.is_empty() {
                let a = rng.below(other.len());
                let b = (a + rng.below(256)).min(other.len());
                let at = rng.below(len).min(data.len());
                let run: Vec<u8> = other[a..b].to_vec();
                data.splice(at..at, run);
            }
        }
        _ => {
            // Replace a JSON number with an extreme value.
            let starts: Vec<usize> = (1..data.len())
                .filter(|&i| {
                    (data[i].is_ascii_digit() || data[i] == b'-') && matches!(data[i - 1], b':' | b',' | b'[')
                })
                .collect();
            if !starts.is_empty() {
                let s = starts[rng.below(starts.len())];
                let mut e = s + 1;
                while e < data.len() && (data[e].is_ascii_digit() || b".eE+-".contains(&data[e])) {
                    e += 1;
                }
                let v = EXTREMES[rng.below(EXTREMES.len())].as_bytes().to_vec();
                data.splice(s..e, v);
            }
        }
    }
}

/// `FUZZ_SECONDS` (default 5) and `FUZZ_SEED` (default: from the clock; odd, as xorshift needs).
fn settings() -> (u64, u64) {
    let secs = std::env::var("FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let seed = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(1)
        })
        | 1;
    (secs, seed)
}

/// Writes the failing input to `out/fuzz/<name>` and fails with the panic's message and the seed.
fn fail(name: &str, data: &[u8], seed: u64, case: u64, e: Box<dyn std::any::Any + Send>) -> ! {
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("out/fuzz");
    let _ = std::fs::create_dir_all(&out);
    let path = out.join(name);
    let _ = std::fs::write(&path, data);
    let msg = e
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default();
    panic!(
        "case {case} (FUZZ_SEED={seed}) failed: {msg}; input written to {}",
        path.display()
    );
}

#[test]
fn importer_fuzz_smoke() {
    let (secs, seed) = settings();
    let dir = std::env::temp_dir().join(format!("texmap-fuzz-seeds-{}", std::process::id()));
    let seeds = common::seeds(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(seeds.len() >= 2, "the seeds were made ({} of them)", seeds.len());
    // The seeds themselves import.
    for s in &seeds {
        common::import_case(s);
    }
    if let Ok(d) = std::env::var("FUZZ_WRITE_SEEDS") {
        std::fs::create_dir_all(&d).unwrap();
        for (i, s) in seeds.iter().enumerate() {
            std::fs::write(std::path::Path::new(&d).join(format!("seed-{i}.gltf")), s).unwrap();
        }
    }
    let mut rng = Rng(seed);
    let end = Instant::now() + Duration::from_secs(secs);
    let mut cases = 0u64;
    while Instant::now() < end {
        let mut data = seeds[rng.below(seeds.len())].clone();
        for _ in 0..1 + rng.below(4) {
            mutate(&mut rng, &mut data, &seeds);
        }
        let r = std::panic::catch_unwind(|| common::import_case(&data));
        if let Err(e) = r {
            fail(&format!("crash-{seed}-{cases}.gltf"), &data, seed, cases, e);
        }
        cases += 1;
    }
    eprintln!("importer fuzz smoke: {cases} cases in {secs} s (FUZZ_SEED={seed}), none failed");
    assert!(cases > 0);
}

#[test]
fn graph_compiler_fuzz_smoke() {
    let (secs, seed) = settings();
    // The model is not vacuous: a plan missing a needed barrier fails it.
    eprintln!(
        "graph compiler fuzz smoke: fault injection (the panic message that follows is caught as intended)"
    );
    graph::fault_injection_is_caught();
    let mut rng = Rng(seed);
    let end = Instant::now() + Duration::from_secs(secs);
    let (mut cases, mut compiled, mut barriers, mut merged) = (0u64, 0u64, 0u64, 0u64);
    while Instant::now() < end {
        let data: Vec<u8> = (0..8 + rng.below(120)).map(|_| rng.next() as u8).collect();
        match std::panic::catch_unwind(|| graph::graph_case(&data)) {
            Ok(Some((b, m))) => {
                compiled += 1;
                barriers += b as u64;
                merged += m as u64;
            }
            Ok(None) => {}
            Err(e) => fail(&format!("graph-{seed}-{cases}.bin"), &data, seed, cases, e),
        }
        cases += 1;
    }
    eprintln!(
        "graph compiler fuzz smoke: {cases} frames in {secs} s ({compiled} compiled, {barriers} barriers checked, {merged} passes merged into a rendering; FUZZ_SEED={seed}), none failed"
    );
    assert!(secs < 2 || merged > 0, "no frame exercised pass merging");
    // Most random frames are valid ones: the check is not run on errors alone.
    assert!(compiled * 2 > cases, "{compiled} of {cases} frames compiled");
}
