//! `cargo fuzz run gltf_import [fuzz/corpus/gltf_import]`: the glTF importer on arbitrary bytes
//! (coverage-guided; nightly). The case and its checks are `fuzz/common.rs`, which the stable
//! smoke test runs too; seed a corpus with
//! `FUZZ_WRITE_SEEDS=fuzz/corpus/gltf_import cargo test --release --test fuzz_smoke`.
#![no_main]

// The seeds and the fault injection serve the smoke test, not this target.
#[allow(dead_code)]
#[path = "../common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::import_case(data));
