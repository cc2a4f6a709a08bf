//! The importer's fuzz case and seeds, shared by the `cargo fuzz` target (`fuzz_targets/gltf_import.rs`,
//! coverage-guided, nightly) and the stable smoke run in the tests (`tests/fuzz_smoke.rs`).

use std::path::Path;

use texmap::scene::gltf::{load_slice, ImportOptions};
use texmap::scene::Scene;

/// Imports `data` as a glTF or GLB file without a folder (only `data:` URIs resolve) and checks
/// what came back: an error must be a clear one (not the importer's internal-error safety net,
/// which means a panic was caught), and a scene must be safe to upload (every index in range).
pub fn import_case(data: &[u8]) {
    match load_slice(data, None, "fuzz.gltf", ImportOptions::default()) {
        Ok(scene) => check_scene(&scene),
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains("internal error"), "the importer panicked inside: {m}");
            assert!(m.contains("fuzz.gltf"), "an import error names the file: {m}");
        }
    }
}

/// What the renderer relies on in an imported scene.
pub fn check_scene(s: &Scene) {
    for (i, o) in s.objects.iter().enumerate() {
        assert!(
            o.mesh < s.meshes.len(),
            "object {i}: mesh {} of {}",
            o.mesh,
            s.meshes.len()
        );
        assert!(
            o.material < s.materials.len(),
            "object {i}: material {} of {}",
            o.material,
            s.materials.len()
        );
        assert!(
            o.transform.to_cols_array().iter().all(|c| c.is_finite()),
            "object {i}: transform not finite"
        );
    }
    for (i, m) in s.meshes.iter().enumerate() {
        assert_eq!(m.indices.len() % 3, 0, "mesh {i}: indices not whole triangles");
        let n = m.vertices.len() as u64;
        assert!(
            m.indices.iter().all(|&k| (k as u64) < n),
            "mesh {i}: an index is out of range of its {n} vertices"
        );
    }
    for (i, m) in s.materials.iter().enumerate() {
        for t in m.textures().into_iter().flatten() {
            assert!(
                t.image < s.images.len(),
                "material {i}: image {} of {}",
                t.image,
                s.images.len()
            );
            assert!(
                t.sampler < s.samplers.len(),
                "material {i}: sampler {} of {}",
                t.sampler,
                s.samplers.len()
            );
        }
    }
    for (i, img) in s.images.iter().enumerate() {
        let want = img.width as u64 * img.height as u64 * 4;
        let ok8 = img.rgba8.len() as u64 == want;
        let ok16 = img.rgba16.as_ref().is_some_and(|p| p.len() as u64 == want);
        assert!(ok8 || ok16, "image {i}: pixel data does not match its size");
    }
}

fn b64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            out.push(if k <= c.len() {
                T[(n >> (18 - 6 * k) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    out
}

/// A small document using most of what the importer reads: a node hierarchy with TRS and a
/// matrix, a camera, the three KHR_lights_punctual kinds, materials with factors, alpha modes,
/// KHR_materials_specular and a sampler; one triangle with u16 indices in a data URI.
pub fn minimal_seed() -> Vec<u8> {
    let mut bin: Vec<u8> = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    bin.extend([0u16, 1, 2].iter().flat_map(|i| i.to_le_bytes()));
    bin.extend([0u8, 0]);
    let uri = format!("data:application/octet-stream;base64,{}", b64(&bin));
    format!(
        r#"{{"asset":{{"version":"2.0","minVersion":"2.0"}},"extensionsUsed":["KHR_lights_punctual","KHR_materials_specular"],
"extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"directional","color":[1,0.9,0.8],"intensity":2}},
{{"type":"point","intensity":10,"range":5}},{{"type":"spot","intensity":20,"spot":{{"innerConeAngle":0.2,"outerConeAngle":0.6}}}}]}}}},
"scene":0,"scenes":[{{"nodes":[0,3]}}],
"nodes":[{{"children":[1,2],"translation":[0,1,0],"rotation":[0,0,0,1],"scale":[1,2,1]}},
{{"mesh":0,"matrix":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}},{{"extensions":{{"KHR_lights_punctual":{{"light":0}}}},"rotation":[0.3826834,0,0,0.9238795]}},
{{"camera":0,"translation":[0,0,5],"children":[4,5]}},{{"extensions":{{"KHR_lights_punctual":{{"light":1}}}}}},{{"extensions":{{"KHR_lights_punctual":{{"light":2}}}}}}],
"cameras":[{{"type":"perspective","perspective":{{"yfov":0.8,"znear":0.1,"zfar":100,"aspectRatio":1.5}}}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":0,"mode":4}},{{"attributes":{{"POSITION":0}},"material":1}}]}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.2,0.2,1],"metallicFactor":0.1,"roughnessFactor":0.7}},"emissiveFactor":[0,0,0.1],"doubleSided":true,
"extensions":{{"KHR_materials_specular":{{"specularFactor":0.5,"specularColorFactor":[1,1,1]}}}}}},
{{"alphaMode":"MASK","alphaCutoff":0.4,"pbrMetallicRoughness":{{"baseColorFactor":[1,1,1,0.5]}}}}],
"samplers":[{{"magFilter":9729,"minFilter":9987,"wrapS":10497,"wrapT":33071}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},{{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
"buffers":[{{"byteLength":{},"uri":"{uri}"}}]}}"#,
        bin.len()
    )
    .into_bytes()
}

/// Seeds: [`minimal_seed`] and the engine's own small scenes exported as glTF with their buffers
/// inlined as data URIs (written through `dir`, a scratch folder).
pub fn seeds(dir: &Path) -> Vec<Vec<u8>> {
    use texmap::scene::procedural;
    let mut out = vec![minimal_seed()];
    type Make = fn() -> Scene;
    let scenes: [(&str, Make); 3] = [
        ("plane-cubes", procedural::peer_plane_and_cubes),
        ("point", procedural::peer_point_light),
        ("mirror", procedural::peer_mirror_sphere),
    ];
    let _ = std::fs::create_dir_all(dir);
    for (name, make) in scenes {
        let path = dir.join(format!("{name}.gltf"));
        if texmap::scene::export::write_gltf(&make(), &path).is_err() {
            continue;
        }
        let (Ok(json), Ok(bin)) = (
            std::fs::read_to_string(&path),
            std::fs::read(dir.join(format!("{name}.bin"))),
        ) else {
            continue;
        };
        let uri = format!("data:application/octet-stream;base64,{}", b64(&bin));
        out.push(
            json.replace(&format!("\"{name}.bin\""), &format!("\"{uri}\""))
                .into_bytes(),
        );
    }
    out
}
