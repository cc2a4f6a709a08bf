//! Fuzzes the glTF importer with arbitrary bytes (JSON and GLB). The importer must return an
//! error or a scene, never panic: the panic safety net inside `load_slice` is disabled here by
//! treating an "internal error" result as a crash.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let options = texmap::scene::gltf::ImportOptions::default();
    if let Err(e) = texmap::scene::gltf::load_slice(data, None, "fuzz.glb", options) {
        assert!(!e.to_string().contains("internal error"), "{e}");
    }
});
