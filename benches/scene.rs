//! Scene import and tangent generation per 100k triangles (CPU wall time, min / median of 7).
//!
//! `cargo bench --bench scene`
#![forbid(unsafe_code)]

use std::time::Instant;

use texmap::scene::gltf::{load_slice, ImportOptions};
use texmap::scene::procedural;
use texmap::scene::tangent::{generate, TangentMethod};

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, f64) {
    let mut v: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

/// A GLB holding `mesh` (positions, normals, UVs, u32 indices) and a normal-mapped material, so
/// the importer generates tangents.
fn glb(mesh: &texmap::scene::Mesh, with_normal_map: bool) -> Vec<u8> {
    let mut bin = Vec::new();
    for v in &mesh.vertices {
        bin.extend(v.position.iter().flat_map(|f| f.to_le_bytes()));
    }
    let nstart = bin.len();
    for v in &mesh.vertices {
        bin.extend(v.normal.iter().flat_map(|f| f.to_le_bytes()));
    }
    let tstart = bin.len();
    for v in &mesh.vertices {
        bin.extend(v.uv0.iter().flat_map(|f| f.to_le_bytes()));
    }
    let istart = bin.len();
    bin.extend(mesh.indices.iter().flat_map(|i| i.to_le_bytes()));
    let n = mesh.vertices.len();
    let (lo, hi) = mesh
        .vertices
        .iter()
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut l, mut h), v| {
            for k in 0..3 {
                l[k] = l[k].min(v.position[k]);
                h[k] = h[k].max(v.position[k]);
            }
            (l, h)
        });
    // A 1x1 flat normal map embedded in the binary chunk.
    let mut png = Vec::new();
    image::RgbaImage::from_raw(1, 1, vec![128, 128, 255, 255])
        .expect("1x1")
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("png");
    let pstart = bin.len();
    bin.extend(&png);
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let material = if with_normal_map {
        r#","materials":[{"normalTexture":{"index":0}}],"textures":[{"source":0}],"images":[{"bufferView":4,"mimeType":"image/png"}]"#
    } else {
        ""
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}},"indices":3{}}}]}}]{material},
"buffers":[{{"byteLength":{}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{nstart}}},{{"buffer":0,"byteOffset":{nstart},"byteLength":{}}},
{{"buffer":0,"byteOffset":{tstart},"byteLength":{}}},{{"buffer":0,"byteOffset":{istart},"byteLength":{}}},
{{"buffer":0,"byteOffset":{pstart},"byteLength":{}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":{lo:?},"max":{hi:?}}},
{{"bufferView":1,"componentType":5126,"count":{n},"type":"VEC3"}},{{"bufferView":2,"componentType":5126,"count":{n},"type":"VEC2"}},
{{"bufferView":3,"componentType":5125,"count":{},"type":"SCALAR"}}]}}"#,
        if with_normal_map { ",\"material\":0" } else { "" },
        bin.len(),
        tstart - nstart,
        istart - tstart,
        pstart - istart,
        png.len(),
        mesh.indices.len()
    );
    let mut j = json.into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + j.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

fn main() {
    let mesh = procedural::torus(1.0, 0.3, 317, 158);
    let tris = mesh.triangles();
    let per_100k = 100_000.0 / tris as f64;
    println!(
        "mesh: torus, {tris} triangles, {} vertices; times scaled to 100k triangles",
        mesh.vertices.len()
    );
    for method in [TangentMethod::Seed, TangentMethod::MikkTSpace] {
        let (min, med) = time(7, || {
            let mut m = mesh.clone();
            generate(&mut m, method)
        });
        println!(
            "tangents {method:?}: min {:.1} ms, median {:.1} ms",
            min * per_100k,
            med * per_100k
        );
    }
    for (label, normal_map) in [
        ("import (no tangents needed)", false),
        ("import + MikkTSpace tangents", true),
    ] {
        let bytes = glb(&mesh, normal_map);
        let (min, med) = time(7, || {
            load_slice(&bytes, None, "bench.glb", ImportOptions::default()).expect("import")
        });
        println!(
            "{label}: min {:.1} ms, median {:.1} ms",
            min * per_100k,
            med * per_100k
        );
    }
}
