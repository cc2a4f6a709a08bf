//! `cargo fuzz run graph_compile`: random frames through the render-graph compiler, every hazard
//! checked against the emitted barriers by a reference model (coverage-guided; nightly). The
//! case is `fuzz/graph.rs`, which the stable smoke test runs too.
#![no_main]

// The seeds and the fault injection serve the smoke test, not this target.
#[allow(dead_code)]
#[path = "../graph.rs"]
mod graph;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    graph::graph_case(data);
});
