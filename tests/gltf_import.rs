//! The glTF importer on a corpus of broken (and a few valid edge-case) files built in code.
//! Every case must come back as a clear error naming the file and the element, or load with a
//! documented fallback recorded in `Scene::warnings`; none may panic or hit the importer's
//! internal-error safety net. CPU only.
#![forbid(unsafe_code)]

mod common;

use std::path::Path;

use glam::Vec3;
use texmap::scene::gltf::{load, load_slice, ImportOptions};
use texmap::Error;

fn b64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Positions then u16 indices (padded to 4 bytes).
fn buffer(positions: &[[f32; 3]], indices: &[u16]) -> Vec<u8> {
    let mut b: Vec<u8> = positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    b.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    while b.len() % 4 != 0 {
        b.push(0);
    }
    b
}

const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// A valid one-triangle document; tests replace its `@TOKENS@`.
fn doc(positions: &[[f32; 3]], indices: &[u16]) -> String {
    let data = buffer(positions, indices);
    let plen = positions.len() * 12;
    let ilen = indices.len() * 2;
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in positions {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    format!(
        r#"{{"asset":{{"version":"2.0"}},@EXT@"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0@CHILDREN@}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0@ATTR@}},"indices":1@MODE@@MATERIAL@}}@PRIM@]}}],
@MATERIALS@
"buffers":[{{"byteLength":@BLEN@,"uri":"@URI@"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{plen}}},{{"buffer":0,"byteOffset":{plen},"byteLength":{ilen}}}@VIEWS@],
"accessors":[{{"bufferView":0,"componentType":5126,"count":@PCOUNT@,"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]@SPARSE@}},
{{"bufferView":1,"componentType":5123,"count":{},"type":"SCALAR"}}@ACCESSORS@]}}"#,
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], indices.len()
    )
    .replace("@BLEN@", &data.len().to_string())
    .replace("@URI@", &format!("data:application/octet-stream;base64,{}", b64(&data)))
    .replace("@PCOUNT@", &positions.len().to_string())
}

fn finish(s: String) -> String {
    [
        "@EXT@",
        "@CHILDREN@",
        "@ATTR@",
        "@MODE@",
        "@MATERIAL@",
        "@PRIM@",
        "@MATERIALS@",
        "@VIEWS@",
        "@SPARSE@",
        "@ACCESSORS@",
    ]
    .iter()
    .fold(s, |s, t| s.replace(t, ""))
}

fn import(name: &str, bytes: &[u8], base: Option<&Path>) -> Result<texmap::scene::Scene, String> {
    match load_slice(bytes, base, name, ImportOptions::default()) {
        Ok(s) => Ok(s),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                matches!(e, Error::Scene { .. }),
                "{name}: not a scene error: {msg}"
            );
            assert!(
                msg.starts_with(name),
                "{name}: error does not name the file: {msg}"
            );
            assert!(
                !msg.contains("internal error"),
                "{name}: reached the panic safety net: {msg}"
            );
            Err(msg)
        }
    }
}

fn expect_err(name: &str, bytes: &[u8], base: Option<&Path>, needles: &[&str]) {
    match import(name, bytes, base) {
        Ok(_) => panic!("{name}: loaded, expected an error mentioning {needles:?}"),
        Err(msg) => {
            eprintln!("{msg}");
            for n in needles {
                assert!(msg.contains(n), "{name}: `{msg}` does not mention `{n}`");
            }
        }
    }
}

fn expect_warning(name: &str, bytes: &[u8], needle: &str) -> texmap::scene::Scene {
    let scene = import(name, bytes, None).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(
        scene.warnings.iter().any(|w| w.contains(needle)),
        "{name}: no warning with `{needle}`: {:?}",
        scene.warnings
    );
    scene
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while b.len() % 4 != 0 {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(b);
    out
}

#[test]
fn valid_baseline_loads() {
    let s = import("baseline.gltf", finish(doc(&TRI, &[0, 1, 2])).as_bytes(), None).unwrap();
    assert_eq!(s.triangles(), 1);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // No normals in the file: flat normals, as the specification says.
    for v in &s.meshes[0].vertices {
        assert_eq!(Vec3::from(v.normal), Vec3::Z);
    }
    // No camera, no light: a framing camera and a default light.
    assert_eq!(s.lights.len(), 1);
}

#[test]
fn broken_files_are_clear_errors() {
    let base = doc(&TRI, &[0, 1, 2]);
    let ok = finish(base.clone());
    let tmp = std::env::temp_dir().join(format!("texmap-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();

    expect_err("empty.gltf", b"", None, &[]);
    expect_err("truncated.gltf", &ok.as_bytes()[..ok.len() / 2], None, &[]);
    expect_err("array.gltf", b"[1, 2, 3]", None, &[]);
    expect_err("not-json.gltf", b"\x00\x01binary junk", None, &[]);
    let mut bad_glb = glb(&ok, &[]);
    bad_glb[4] = 1; // version 1
    expect_err("version1.glb", &bad_glb, None, &[]);
    let good_glb = glb(&ok, &[]);
    expect_err("truncated.glb", &good_glb[..good_glb.len() / 2], None, &[]);
    expect_err(
        "missing-buffer.gltf",
        finish(base.replace(
            &base[base.find("data:").unwrap()..base.find("\"}],\n\"bufferViews").unwrap()],
            "missing.bin",
        ))
        .as_bytes(),
        Some(&tmp),
        &["buffer 0", "missing.bin"],
    );
    expect_err(
        "short-buffer.gltf",
        finish(base.replace(
            &format!("\"byteLength\":{},\"uri\"", buffer(&TRI, &[0, 1, 2]).len()),
            "\"byteLength\":4800,\"uri\"",
        ))
        .as_bytes(),
        None,
        &["buffer 0"],
    );
    expect_err(
        "view-outside.gltf",
        finish(base.replace(
            "\"byteOffset\":36,\"byteLength\":6",
            "\"byteOffset\":36,\"byteLength\":600",
        ))
        .as_bytes(),
        None,
        &[],
    );
    expect_err(
        "accessor-overrun.gltf",
        finish(base.replace("\"count\":3,\"type\":\"VEC3\"", "\"count\":30,\"type\":\"VEC3\"")).as_bytes(),
        None,
        &["mesh 0 primitive 0", "overruns"],
    );
    expect_err(
        "index-range.gltf",
        finish(doc(&TRI, &[0, 1, 812])).as_bytes(),
        None,
        &["mesh 0 primitive 0: index 812 out of range (vertex count 3)"],
    );
    expect_err(
        "lines-only.gltf",
        finish(base.replace("@MODE@", ",\"mode\":1")).as_bytes(),
        None,
        &["no triangles"],
    );
    expect_err(
        "nan-position.gltf",
        finish(doc(
            &[[0.0; 3], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[0, 1, 2],
        ))
        .as_bytes(),
        None,
        &["position 1 is not finite"],
    );
    expect_err(
        "required-extension.gltf",
        finish(base.replace(
            "@EXT@",
            "\"extensionsUsed\":[\"EXT_made_up\"],\"extensionsRequired\":[\"EXT_made_up\"],",
        ))
        .as_bytes(),
        None,
        &["requires extension `EXT_made_up`", "does not know"],
    );
    // One gltf-json knows but the engine does not implement: the engine's message, not the
    // parser's "invalid glTF".
    expect_err(
        "required-transmission.gltf",
        finish(base.replace(
            "@EXT@",
            "\"extensionsUsed\":[\"KHR_materials_transmission\"],\"extensionsRequired\":[\"KHR_materials_transmission\"],",
        ))
        .as_bytes(),
        None,
        &[
            "requires extension `KHR_materials_transmission`",
            "does not implement",
            "drawn opaque",
        ],
    );
    let textured = |uri: &str| {
        finish(base.replace("@MATERIAL@", ",\"material\":0").replace(
            "@MATERIALS@",
            &format!(
                "\"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0}}}}}}],\
                     \"textures\":[{{\"source\":0}}],\"images\":[{{\"uri\":\"{uri}\"}}],"
            ),
        ))
    };
    expect_err(
        "missing-image.gltf",
        textured("nope.png").as_bytes(),
        Some(&tmp),
        &["image 0", "nope.png"],
    );
    expect_err(
        "corrupt-image.gltf",
        textured("data:image/png;base64,AAAAAAAAAAAAAAAA").as_bytes(),
        None,
        &["image 0"],
    );
    // With placeholders on, both load: a checker in each image's place, named in a warning.
    let placeholder = ImportOptions {
        placeholder_textures: true,
        ..ImportOptions::default()
    };
    for (name, doc, base_dir) in [
        ("missing-image.gltf", textured("nope.png"), Some(tmp.as_path())),
        (
            "corrupt-image.gltf",
            textured("data:image/png;base64,AAAAAAAAAAAAAAAA"),
            None,
        ),
    ] {
        let s = load_slice(doc.as_bytes(), base_dir, name, placeholder).unwrap();
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("image 0") && w.contains("checker placeholder")),
            "{name}: {:?}",
            s.warnings
        );
        let img = &s.images[0];
        assert_eq!((img.width, img.height), (64, 64));
        assert_eq!(&img.rgba8[..4], &[255, 0, 255, 255]);
        assert_eq!(&img.rgba8[8 * 4..8 * 4 + 4], &[0, 0, 0, 255]);
    }
    expect_err(
        "no-position.gltf",
        finish(base.replace("\"POSITION\":0", "\"NORMAL\":0")).as_bytes(),
        None,
        &[],
    );
    // NORMAL with two elements against three positions (a view over the first 24 bytes).
    expect_err(
        "count-mismatch.gltf",
        finish(
            base.replace("@ATTR@", ",\"NORMAL\":2")
                .replace("@VIEWS@", ",{\"buffer\":0,\"byteOffset\":0,\"byteLength\":24}")
                .replace(
                    "@ACCESSORS@",
                    ",{\"bufferView\":2,\"componentType\":5126,\"count\":2,\"type\":\"VEC3\"}",
                ),
        )
        .as_bytes(),
        None,
        &["NORMAL has 2 elements, POSITION has 3"],
    );
    // Sparse accessors: read (index 0 of the index buffer replaces position 0 with position 0);
    // more sparse values than elements, or indices that do not increase strictly (the
    // positions' bytes read as u16 indices: 0, 0), are errors.
    let sparse = |count: u32, indices_view: u32| {
        finish(base.replace(
            "@SPARSE@",
            &format!(",\"sparse\":{{\"count\":{count},\"indices\":{{\"bufferView\":{indices_view},\"componentType\":5123}},\"values\":{{\"bufferView\":0}}}}"),
        ))
    };
    let s = import("sparse.gltf", sparse(1, 1).as_bytes(), None).unwrap();
    assert_eq!(s.triangles(), 1);
    expect_err(
        "sparse-count.gltf",
        sparse(4, 1).as_bytes(),
        None,
        &["4 sparse values for 3 elements"],
    );
    expect_err(
        "sparse-order.gltf",
        sparse(2, 0).as_bytes(),
        None,
        &["must increase strictly"],
    );
    expect_err(
        "bad-base64.gltf",
        finish(base.replace(
            &base[base.find("base64,").unwrap() + 7..base.find("\"}],\n\"bufferViews").unwrap()],
            "@@@@",
        ))
        .as_bytes(),
        None,
        &["base64"],
    );
    expect_err(
        "accessor-index.gltf",
        finish(base.replace("\"POSITION\":0", "\"POSITION\":9")).as_bytes(),
        None,
        &[],
    );
    expect_err(
        "node-cycle.gltf",
        finish(base.replace("@CHILDREN@", ",\"children\":[0]")).as_bytes(),
        None,
        &[],
    );
    expect_err(
        "remote-uri.gltf",
        finish(base.replace(
            &base[base.find("data:").unwrap()..base.find("\"}],\n\"bufferViews").unwrap()],
            "http://example.invalid/a.bin",
        ))
        .as_bytes(),
        Some(&tmp),
        &["buffer 0", "not supported"],
    );
    // A file on disk that does not exist.
    let e = load(&tmp.join("absent.glb"), ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("absent.glb") && e.contains("cannot read"), "{e}");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn documented_fallbacks_load_with_warnings() {
    let base = doc(&TRI, &[0, 1, 2]);
    // A points primitive beside the triangle: skipped.
    let points = base.replace("@PRIM@", ",{\"attributes\":{\"POSITION\":0},\"mode\":0}");
    let s = expect_warning("points.gltf", finish(points).as_bytes(), "skipped");
    assert_eq!(s.triangles(), 1);
    // A zero-area triangle beside a good one: dropped.
    let s = expect_warning(
        "degenerate.gltf",
        finish(doc(
            &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]],
            &[0, 1, 2, 0, 1, 3],
        ))
        .as_bytes(),
        "zero-area",
    );
    assert_eq!(s.triangles(), 1);
    // An orthographic camera: replaced by a framing perspective one.
    let ortho = base.replace("@CHILDREN@", ",\"camera\":0").replace(
        "@MATERIALS@",
        "\"cameras\":[{\"type\":\"orthographic\",\"orthographic\":{\"xmag\":1,\"ymag\":1,\"znear\":0.1,\"zfar\":10}}],",
    );
    expect_warning("ortho.gltf", finish(ortho).as_bytes(), "orthographic");
    // A card modelled as two faces back to back (the second triangle's vertices in the other
    // order, rotated), under a double-sided material: named, both drawn. The same faces
    // single-sided, and two triangles of the same winding double-sided, are not.
    let card = |indices: &[u16], double_sided: bool| {
        finish(
            doc(&TRI, indices)
                .replace("@MATERIAL@", ",\"material\":0")
                .replace(
                    "@MATERIALS@",
                    &format!("\"materials\":[{{\"doubleSided\":{double_sided}}}],"),
                ),
        )
    };
    let s = expect_warning(
        "card.gltf",
        card(&[0, 1, 2, 1, 0, 2], true).as_bytes(),
        "1 back-to-back",
    );
    assert_eq!(s.triangles(), 2);
    for (name, indices, double_sided) in [
        ("one-sided-card.gltf", &[0u16, 1, 2, 1, 0, 2], false),
        ("same-winding.gltf", &[0, 1, 2, 1, 2, 0], true),
    ] {
        let s = import(name, card(indices, double_sided).as_bytes(), None).unwrap();
        assert!(
            !s.warnings.iter().any(|w| w.contains("back-to-back")),
            "{name}: {:?}",
            s.warnings
        );
    }
}

#[test]
fn materials_textures_and_transforms_are_read() {
    // A 1x1 PNG, generated: the importer decodes it.
    let mut png = Vec::new();
    image::RgbaImage::from_raw(1, 1, vec![10, 20, 30, 40])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let json = doc(&TRI, &[0, 1, 2])
        .replace("@EXT@", "\"extensionsUsed\":[\"KHR_texture_transform\",\"KHR_materials_specular\"],")
        .replace("@MATERIAL@", ",\"material\":0")
        .replace(
            "@MATERIALS@",
            &format!(
                "\"materials\":[{{\"alphaMode\":\"MASK\",\"alphaCutoff\":0.3,\"doubleSided\":true,\
                 \"emissiveFactor\":[1,0.5,0],\
                 \"extensions\":{{\"KHR_materials_specular\":{{\"specularFactor\":0.5,\"specularColorFactor\":[1,0,0]}}}},\
                 \"normalTexture\":{{\"index\":0,\"scale\":0.7,\"texCoord\":1}},\
                 \"pbrMetallicRoughness\":{{\"baseColorFactor\":[0.5,0.5,0.5,1],\"metallicFactor\":1,\"roughnessFactor\":0,\
                 \"baseColorTexture\":{{\"index\":0,\"extensions\":{{\"KHR_texture_transform\":\
                 {{\"offset\":[0.5,0.25],\"rotation\":1.5,\"scale\":[2,3],\"texCoord\":1}}}}}}}}}}],\
                 \"samplers\":[{{\"magFilter\":9728,\"wrapS\":33071,\"wrapT\":33648}}],\
                 \"textures\":[{{\"source\":0,\"sampler\":0}}],\
                 \"images\":[{{\"uri\":\"data:image/png;base64,{}\"}}],",
                b64(&png)
            ),
        );
    let s = import("material.gltf", finish(json).as_bytes(), None).unwrap();
    let m = &s.materials[0];
    assert_eq!(m.alpha_mode, texmap::scene::AlphaMode::Mask);
    assert_eq!((m.alpha_cutoff, m.double_sided), (0.3, true));
    assert_eq!(m.emissive, Vec3::new(1.0, 0.5, 0.0));
    assert_eq!((m.specular_factor, m.specular_color), (0.5, Vec3::X));
    assert!(m.is_mirror(), "metallic 1, roughness 0");
    let n = m.normal_texture.unwrap();
    assert_eq!((m.normal_scale, n.tex_coord), (0.7, 1));
    let t = m.base_color_texture.unwrap();
    assert_eq!(t.tex_coord, 1, "texCoord from KHR_texture_transform overrides");
    assert_eq!(
        (t.transform.offset, t.transform.rotation, t.transform.scale),
        ([0.5, 0.25], 1.5, [2.0, 3.0])
    );
    let sampler = s.samplers[t.sampler];
    assert!(!sampler.mag_linear);
    assert_eq!(
        sampler.wrap,
        [texmap::scene::Wrap::Clamp, texmap::scene::Wrap::MirroredRepeat]
    );
    assert_eq!(
        (s.images[0].width, &s.images[0].rgba8[..]),
        (1, &[10u8, 20, 30, 40][..])
    );
}

#[test]
fn strips_fans_glb_and_non_indexed_primitives() {
    let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let strip = doc(&quad, &[0, 1, 2, 3]).replace("@MODE@", ",\"mode\":5");
    let s = import("strip.gltf", finish(strip).as_bytes(), None).unwrap();
    assert_eq!(s.triangles(), 2);
    let fan = doc(&quad, &[0, 1, 3, 2]).replace("@MODE@", ",\"mode\":6");
    assert_eq!(
        import("fan.gltf", finish(fan).as_bytes(), None)
            .unwrap()
            .triangles(),
        2
    );
    // Non-indexed: drop the indices.
    let plain = finish(doc(&TRI, &[0, 1, 2]).replace(",\"indices\":1", ""));
    assert_eq!(
        import("plain.gltf", plain.as_bytes(), None).unwrap().triangles(),
        1
    );
    // The same document as GLB with an embedded binary chunk.
    let data = buffer(&TRI, &[0, 1, 2]);
    let j = finish(doc(&TRI, &[0, 1, 2]));
    let start = j.find(",\"uri\"").unwrap();
    let end = j.find("\"}],\n\"bufferViews").unwrap() + 1;
    let j = format!("{}{}", &j[..start], &j[end..]);
    let s = import("embedded.glb", &glb(&j, &data), None).unwrap();
    assert_eq!(s.triangles(), 1);
}

#[test]
fn surface_maps_metallic_roughness_and_specular_textures_are_read() {
    // Texture 0: an 8-bit RGBA PNG; texture 1: a 16-bit grayscale PNG (a height field).
    let mut png8 = Vec::new();
    image::RgbaImage::from_raw(1, 1, vec![10, 20, 30, 40])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png8), image::ImageFormat::Png)
        .unwrap();
    let mut png16 = Vec::new();
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(2, 1, vec![1000, 65535])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png16), image::ImageFormat::Png)
        .unwrap();
    let with = |material: &str| {
        doc(&TRI, &[0, 1, 2])
            .replace(
                "@EXT@",
                "\"extensionsUsed\":[\"KHR_materials_specular\",\"TEXMAP_surface_maps\"],",
            )
            .replace("@MATERIAL@", ",\"material\":0")
            .replace(
                "@MATERIALS@",
                &format!(
                    "\"materials\":[{material}],\
                     \"textures\":[{{\"source\":0}},{{\"source\":1}}],\
                     \"images\":[{{\"uri\":\"data:image/png;base64,{}\"}},{{\"uri\":\"data:image/png;base64,{}\"}}],",
                    b64(&png8),
                    b64(&png16)
                ),
            )
    };
    let json = with(
        "{\"pbrMetallicRoughness\":{\"metallicRoughnessTexture\":{\"index\":0,\"texCoord\":1}},\
         \"extensions\":{\"KHR_materials_specular\":{\"specularTexture\":{\"index\":0},\
         \"specularColorTexture\":{\"index\":0}},\
         \"TEXMAP_surface_maps\":{\"heightTexture\":{\"index\":1},\"bumpScale\":0.02,\"heightScale\":0.05,\
         \"lightMapTexture\":{\"index\":0},\"lightMapScale\":2.5,\"normalSpace\":\"object\",\
         \"parallax\":\"relief\",\"parallaxSteps\":24,\"binarySteps\":5}}}",
    );
    let s = import("surface.gltf", finish(json).as_bytes(), None).unwrap();
    let m = &s.materials[0];
    assert_eq!(
        m.metallic_roughness_texture.map(|t| (t.image, t.tex_coord)),
        Some((0, 1))
    );
    assert_eq!(m.specular_texture.map(|t| t.image), Some(0));
    assert_eq!(m.specular_color_texture.map(|t| t.image), Some(0));
    assert_eq!(m.height_texture.map(|t| t.image), Some(1));
    // Light maps default to TEXCOORD_1.
    assert_eq!(m.light_map.map(|t| (t.image, t.tex_coord)), Some((0, 1)));
    assert_eq!(
        (m.bump_scale, m.height_scale, m.light_map_scale),
        (0.02, 0.05, 2.5)
    );
    assert_eq!(m.normal_space, texmap::scene::NormalSpace::Object);
    assert_eq!(
        (m.parallax.mode, m.parallax.steps, m.parallax.binary_steps),
        (texmap::scene::ParallaxMode::Relief, 24, 5)
    );
    // The 16-bit height keeps its 16 bits.
    let h = &s.images[1];
    assert_eq!(h.rgba16.as_deref().map(|v| v[0]), Some(1000));
    assert!((h.channel(0, 0, 0) - 1000.0 / 65535.0).abs() < 1e-7);
    assert!(s.images[0].rgba16.is_none());
    // Bad extension input: a clear error naming the material and the field.
    for (material, needles) in [
        (
            "{\"extensions\":{\"TEXMAP_surface_maps\":{\"heightTexture\":{\"index\":7}}}}",
            &["material 0", "texture 7"][..],
        ),
        (
            "{\"extensions\":{\"TEXMAP_surface_maps\":{\"normalSpace\":\"world\"}}}",
            &["normalSpace", "world"][..],
        ),
        (
            "{\"extensions\":{\"TEXMAP_surface_maps\":{\"lightMapScale\":-1}}}",
            &["lightMapScale"][..],
        ),
        (
            "{\"extensions\":{\"TEXMAP_surface_maps\":{\"parallax\":\"magic\"}}}",
            &["parallax", "magic"][..],
        ),
        (
            "{\"extensions\":{\"TEXMAP_surface_maps\":{\"parallaxSteps\":2.5}}}",
            &["parallaxSteps"][..],
        ),
        (
            "{\"extensions\":{\"TEXMAP_surface_maps\":{\"heightTexture\":{\"texCoord\":0}}}}",
            &["index"][..],
        ),
    ] {
        expect_err(
            "bad-surface.gltf",
            finish(with(material)).as_bytes(),
            None,
            needles,
        );
    }
}

/// External URIs are sandboxed to the glTF file's folder: traversal in every form, absolute
/// paths, schemes, links out of the folder and special files are refused with a clear error that
/// never shows the bytes of the file it refused; `allow_outside` lets trusted files out.
/// `KHR_materials_clearcoat` and `KHR_materials_sheen`: factors and textures (with their UV
/// sets and the coat normal map's scale) read; a file that requires the extension loads
/// (gltf-json's validation does not know it); out-of-range factors and a texture out of range
/// are named errors; no warning calls them unimplemented.
#[test]
fn clearcoat_and_sheen_are_read_and_checked() {
    let mut png = Vec::new();
    image::RgbaImage::from_raw(1, 1, vec![200, 100, 50, 255])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let with_ext = |name: &str, body: &str| {
        finish(
            doc(&TRI, &[0, 1, 2])
                .replace(
                    "@EXT@",
                    &format!("\"extensionsUsed\":[\"{name}\"],\"extensionsRequired\":[\"{name}\"],"),
                )
                .replace("@MATERIAL@", ",\"material\":0")
                .replace(
                    "@MATERIALS@",
                    &format!(
                        "\"materials\":[{{\"name\":\"paint\",\"extensions\":{{\"{name}\":{body}}}}}],\
                         \"textures\":[{{\"source\":0}}],\
                         \"images\":[{{\"uri\":\"data:image/png;base64,{}\"}}],",
                        b64(&png)
                    ),
                ),
        )
    };
    let with = |coat: &str| with_ext("KHR_materials_clearcoat", coat);
    let json = with(
        "{\"clearcoatFactor\":0.75,\"clearcoatRoughnessFactor\":0.2,\"clearcoatTexture\":{\"index\":0},\
         \"clearcoatRoughnessTexture\":{\"index\":0,\"texCoord\":1},\
         \"clearcoatNormalTexture\":{\"index\":0,\"scale\":0.5}}",
    );
    let s = import("coat.gltf", json.as_bytes(), None).unwrap();
    let c = &s.materials[0].clearcoat;
    assert_eq!((c.factor, c.roughness, c.normal_scale), (0.75, 0.2, 0.5));
    assert_eq!(c.texture.map(|t| (t.image, t.tex_coord)), Some((0, 0)));
    assert_eq!(c.roughness_texture.map(|t| (t.image, t.tex_coord)), Some((0, 1)));
    assert_eq!(c.normal_texture.map(|t| t.image), Some(0));
    assert!(
        !s.warnings.iter().any(|w| w.contains("clearcoat")),
        "{:?}",
        s.warnings
    );
    // The defaults: no coat, smooth, unit normal scale.
    let s = import("coat-defaults.gltf", with("{}").as_bytes(), None).unwrap();
    let c = &s.materials[0].clearcoat;
    assert_eq!((c.factor, c.roughness, c.normal_scale), (0.0, 0.0, 1.0));
    assert!(!c.is_on() && c.texture.is_none());
    expect_err(
        "coat-factor.gltf",
        with("{\"clearcoatFactor\":1.5}").as_bytes(),
        None,
        &["KHR_materials_clearcoat.clearcoatFactor must be a number in [0, 1]"],
    );
    expect_err(
        "coat-rough.gltf",
        with("{\"clearcoatRoughnessFactor\":-0.1}").as_bytes(),
        None,
        &["clearcoatRoughnessFactor"],
    );
    expect_err(
        "coat-texture.gltf",
        with("{\"clearcoatFactor\":1,\"clearcoatTexture\":{\"index\":4}}").as_bytes(),
        None,
        &["texture 4 out of range"],
    );
    let sheen = |body: &str| with_ext("KHR_materials_sheen", body);
    let json = sheen(
        "{\"sheenColorFactor\":[0.5,0.25,1],\"sheenRoughnessFactor\":0.4,\
         \"sheenColorTexture\":{\"index\":0},\"sheenRoughnessTexture\":{\"index\":0,\"texCoord\":1}}",
    );
    let s = import("sheen.gltf", json.as_bytes(), None).unwrap();
    let sh = &s.materials[0].sheen;
    assert_eq!((sh.color, sh.roughness), (Vec3::new(0.5, 0.25, 1.0), 0.4));
    assert_eq!(sh.color_texture.map(|t| t.image), Some(0));
    assert_eq!(sh.roughness_texture.map(|t| t.tex_coord), Some(1));
    assert!(
        !s.warnings.iter().any(|w| w.contains("sheen")),
        "{:?}",
        s.warnings
    );
    let s = import("sheen-defaults.gltf", sheen("{}").as_bytes(), None).unwrap();
    assert!(!s.materials[0].sheen.is_on());
    expect_err(
        "sheen-color.gltf",
        sheen("{\"sheenColorFactor\":[0.5,2,0]}").as_bytes(),
        None,
        &["KHR_materials_sheen.sheenColorFactor"],
    );
    expect_err(
        "sheen-rough.gltf",
        sheen("{\"sheenRoughnessFactor\":1.5}").as_bytes(),
        None,
        &["KHR_materials_sheen.sheenRoughnessFactor must be in [0, 1]"],
    );
}

#[test]
fn external_uris_stay_inside_the_folder() {
    let root = std::env::temp_dir().join(format!("texmap-sandbox-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let dir = root.join("assets");
    std::fs::create_dir_all(&dir).unwrap();
    // A sibling "secret": a valid buffer for the triangle, so that reading it would succeed.
    let data = buffer(&TRI, &[0, 1, 2]);
    let mut secret = b"TOPSECRET".to_vec();
    secret.extend_from_slice(&data);
    std::fs::write(root.join("secret.bin"), &secret).unwrap();
    std::fs::write(dir.join("inside.bin"), &data).unwrap();
    #[cfg(unix)]
    {
        let _ = std::os::unix::fs::symlink(root.join("secret.bin"), dir.join("link.bin"));
        let _ = std::os::unix::fs::symlink("/dev/zero", dir.join("zero.bin"));
        let _ = std::process::Command::new("mkfifo")
            .arg(dir.join("fifo.bin"))
            .status();
    }
    let with_uri = |uri: &str| {
        let j = finish(doc(&TRI, &[0, 1, 2]));
        let start = j.find("\"uri\":\"").unwrap() + 7;
        let end = start + j[start..].find('"').unwrap();
        format!("{}{uri}{}", &j[..start], &j[end..])
    };
    let opts = |allow: bool| ImportOptions {
        allow_outside: allow,
        ..Default::default()
    };
    let load = |name: &str, uri: &str, allow: bool| {
        load_slice(with_uri(uri).as_bytes(), Some(&dir), name, opts(allow)).map_err(|e| e.to_string())
    };
    // Inside the folder: loads.
    assert_eq!(load("inside.gltf", "inside.bin", false).unwrap().triangles(), 1);
    assert_eq!(
        load("dot.gltf", "./sub/../inside.bin", false)
            .unwrap()
            .triangles(),
        1
    );
    let secret_path = root.join("secret.bin").display().to_string();
    let mut cases = vec![
        ("dotdot.gltf", "../secret.bin".to_string(), "`..`"),
        ("escaped.gltf", "..%2Fsecret.bin".to_string(), "`..`"),
        ("deep.gltf", "a/../../secret.bin".to_string(), "`..`"),
        ("absolute.gltf", secret_path.clone(), "absolute"),
        (
            "escaped-absolute.gltf",
            secret_path.replace('/', "%2F"),
            "absolute",
        ),
        ("file-scheme.gltf", format!("file://{secret_path}"), "scheme"),
        ("http.gltf", "http://example.invalid/a.bin".to_string(), "scheme"),
        ("dev-zero.gltf", "/dev/zero".to_string(), "absolute"),
    ];
    if cfg!(unix) {
        cases.push(("link.gltf", "link.bin".to_string(), "link"));
        cases.push(("zero-link.gltf", "zero.bin".to_string(), "link"));
    }
    for (name, uri, needle) in &cases {
        let msg = load(name, uri, false).expect_err(name);
        eprintln!("{msg}");
        assert!(msg.starts_with(name), "{name}: {msg}");
        assert!(msg.contains(needle), "{name}: `{msg}` should mention {needle}");
        assert!(
            !msg.contains("TOPSECRET") && !msg.contains("1414484819"),
            "{name} leaks: {msg}"
        );
    }
    // Special files are refused even when outside files are allowed; the FIFO must not hang.
    if cfg!(unix) {
        for (name, uri) in [("fifo.gltf", "fifo.bin"), ("zero-allowed.gltf", "/dev/zero")] {
            let msg = load(name, uri, true).expect_err(name);
            assert!(msg.contains("not a regular file"), "{name}: {msg}");
        }
    }
    // Trusted pipelines may reach outside: a valid sibling buffer loads only with the opt-in.
    std::fs::write(root.join("shared.bin"), &data).unwrap();
    assert_eq!(
        load("trusted.gltf", "../shared.bin", true).unwrap().triangles(),
        1
    );
    assert!(load("untrusted.gltf", "../shared.bin", false).is_err());
    // A buffer file larger than the limit is refused before it is read.
    let small = ImportOptions {
        max_file_bytes: 8,
        ..Default::default()
    };
    let msg = load_slice(with_uri("inside.bin").as_bytes(), Some(&dir), "big.gltf", small)
        .map_err(|e| e.to_string())
        .expect_err("over the limit");
    assert!(msg.contains("limit"), "{msg}");
    let _ = std::fs::remove_dir_all(&root);
}

/// What the specification forbids in cameras and lights is an error naming the field, not a
/// silent clamp; node graphs that expand past the instance limit are refused before anything is
/// built.
#[test]
fn spec_forbidden_cameras_lights_and_fan_out_bombs_are_errors() {
    let base = doc(&TRI, &[0, 1, 2]);
    let with_camera = |cam: &str| {
        finish(base.replace("@CHILDREN@", ",\"camera\":0").replace(
            "@MATERIALS@",
            &format!("\"cameras\":[{{\"type\":\"perspective\",\"perspective\":{cam}}}],"),
        ))
    };
    for (name, cam, needle) in [
        ("fov0.gltf", "{\"yfov\":0,\"znear\":0.1}", "yfov"),
        ("fovpi.gltf", "{\"yfov\":3.2,\"znear\":0.1}", "yfov"),
        ("near0.gltf", "{\"yfov\":0.8,\"znear\":0}", "znear"),
        ("farnear.gltf", "{\"yfov\":0.8,\"znear\":1,\"zfar\":0.5}", "zfar"),
        (
            "aspect.gltf",
            "{\"yfov\":0.8,\"znear\":0.1,\"aspectRatio\":-1}",
            "aspectRatio",
        ),
    ] {
        expect_err(name, with_camera(cam).as_bytes(), None, &["camera 0", needle]);
    }
    assert!(import(
        "good-camera.gltf",
        with_camera("{\"yfov\":0.8,\"znear\":0.1,\"zfar\":50}").as_bytes(),
        None
    )
    .is_ok());
    let with_light = |light: &str| {
        finish(
            base.replace("@EXT@", "\"extensionsUsed\":[\"KHR_lights_punctual\"],")
                .replace(
                    "@CHILDREN@",
                    ",\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}",
                )
                .replace(
                    "@MATERIALS@",
                    &format!("\"extensions\":{{\"KHR_lights_punctual\":{{\"lights\":[{light}]}}}},"),
                ),
        )
    };
    for (name, light, needle) in [
        (
            "neg-intensity.gltf",
            "{\"type\":\"point\",\"intensity\":-2}",
            "intensity",
        ),
        (
            "neg-color.gltf",
            "{\"type\":\"point\",\"color\":[1,-0.5,1]}",
            "color",
        ),
        (
            "big-color.gltf",
            "{\"type\":\"directional\",\"color\":[2,1,1]}",
            "color",
        ),
        ("range0.gltf", "{\"type\":\"point\",\"range\":0}", "range"),
        (
            "cones.gltf",
            "{\"type\":\"spot\",\"spot\":{\"innerConeAngle\":0.6,\"outerConeAngle\":0.4}}",
            "cones",
        ),
        (
            "wide-cone.gltf",
            "{\"type\":\"spot\",\"spot\":{\"innerConeAngle\":0.1,\"outerConeAngle\":2.0}}",
            "cones",
        ),
    ] {
        expect_err(name, with_light(light).as_bytes(), None, &["light 0", needle]);
    }
    let ok = import(
        "good-light.gltf",
        with_light("{\"type\":\"spot\",\"intensity\":5,\"range\":4,\"spot\":{\"innerConeAngle\":0.2,\"outerConeAngle\":0.5}}").as_bytes(),
        None,
    )
    .unwrap();
    assert_eq!(ok.lights.len(), 1);
    // A fan-out bomb: 40 levels of two nodes, each listing both nodes of the next level (2^40
    // instances of the mesh at the bottom). Refused at once, whether by the document's own
    // validation (a node with two parents) or by the instance limit.
    let mut nodes = Vec::new();
    for level in 0..40 {
        for _ in 0..2 {
            let kids = if level < 39 {
                format!(",\"children\":[{},{}]", 2 * (level + 1), 2 * (level + 1) + 1)
            } else {
                ",\"mesh\":0".to_string()
            };
            nodes.push(format!("{{\"name\":\"n{level}\"{kids}}}"));
        }
    }
    let bomb = finish(base.clone())
        .replace("\"scenes\":[{\"nodes\":[0]}]", "\"scenes\":[{\"nodes\":[0,1]}]")
        .replace(
            "\"nodes\":[{\"mesh\":0}]",
            &format!("\"nodes\":[{}]", nodes.join(",")),
        );
    let start = std::time::Instant::now();
    let msg = import("bomb.gltf", bomb.as_bytes(), None).expect_err("a 2^40 expansion must be refused");
    eprintln!("{msg}");
    assert!(
        start.elapsed().as_secs_f64() < 5.0,
        "the bomb took {:?}",
        start.elapsed()
    );
}

/// More of what the specification constrains, each refused with an error naming the element
/// (or, where viewers conventionally recover, loaded with a logged fallback): asset versions,
/// sampler enums, texture and image references, accessor types and normalisation, buffer views,
/// material factors, texture transforms, node transforms, scene references, size bombs.
#[test]
fn spec_constraints_on_every_field_read_are_checked() {
    let base = doc(&TRI, &[0, 1, 2]);
    let ok = finish(base.clone());
    let textured = |material: &str, extra: &str| {
        finish(base.replace("@MATERIAL@", ",\"material\":0").replace(
            "@MATERIALS@",
            &format!(
                "\"materials\":[{material}],\"textures\":[{{\"source\":0@TSAMPLER@}}],\
                 \"images\":[{{\"uri\":\"data:image/png;base64,{}\"}}],{extra}",
                b64(&tiny_png())
            ),
        ))
        .replace(
            "@TSAMPLER@",
            if extra.contains("samplers") {
                ",\"sampler\":0"
            } else {
                ""
            },
        )
    };
    let base_tex = |extra_tex: &str| {
        format!("{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0{extra_tex}}}}}}}")
    };
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "version3.gltf",
            ok.replace("\"version\":\"2.0\"", "\"version\":\"3.0\""),
            vec!["version"],
        ),
        (
            "version1.gltf",
            ok.replace("\"version\":\"2.0\"", "\"version\":\"1.0\""),
            vec!["version"],
        ),
        (
            "min-version.gltf",
            ok.replace(
                "\"version\":\"2.0\"",
                "\"version\":\"2.0\",\"minVersion\":\"2.1\"",
            ),
            vec!["minVersion"],
        ),
        (
            "mag-filter.gltf",
            textured(&base_tex(""), "\"samplers\":[{\"magFilter\":9999}],"),
            vec!["magFilter"],
        ),
        (
            "wrap-s.gltf",
            textured(&base_tex(""), "\"samplers\":[{\"wrapS\":1234}],"),
            vec!["wrapS"],
        ),
        (
            "texture-index.gltf",
            textured(&base_tex("").replace("\"index\":0", "\"index\":7"), ""),
            vec!["texture"],
        ),
        (
            "image-index.gltf",
            textured(&base_tex(""), "").replace("{\"source\":0}", "{\"source\":5}"),
            vec!["source"],
        ),
        (
            "metallic-2.gltf",
            textured("{\"pbrMetallicRoughness\":{\"metallicFactor\":2}}", ""),
            vec!["material 0", "metallicFactor"],
        ),
        (
            "roughness-neg.gltf",
            textured("{\"pbrMetallicRoughness\":{\"roughnessFactor\":-0.5}}", ""),
            vec!["material 0", "roughnessFactor"],
        ),
        (
            "base-color-over.gltf",
            textured("{\"pbrMetallicRoughness\":{\"baseColorFactor\":[1,2,1,1]}}", ""),
            vec!["material 0", "baseColorFactor"],
        ),
        (
            "alpha-cutoff.gltf",
            textured("{\"alphaMode\":\"MASK\",\"alphaCutoff\":-1}", ""),
            vec!["material 0", "alphaCutoff"],
        ),
        (
            "emissive-over.gltf",
            textured("{\"emissiveFactor\":[0,3,0]}", ""),
            vec!["material 0", "emissiveFactor"],
        ),
        (
            "normal-scale-nan.gltf",
            textured("{\"normalTexture\":{\"index\":0,\"scale\":1e999}}", ""),
            vec!["number out of range", "line"],
        ),
        (
            "transform-nan.gltf",
            textured(
                &base_tex(",\"extensions\":{\"KHR_texture_transform\":{\"scale\":[1e999,1]}}"),
                "\"extensionsUsed\":[\"KHR_texture_transform\"],",
            ),
            vec!["number out of range", "line"],
        ),
        (
            "accessor-type.gltf",
            ok.replace("\"count\":3,\"type\":\"VEC3\"", "\"count\":3,\"type\":\"VEC7\""),
            vec![],
        ),
        (
            "component-type.gltf",
            ok.replace("\"componentType\":5126", "\"componentType\":1"),
            vec![],
        ),
        (
            "position-int.gltf",
            ok.replace("\"componentType\":5126", "\"componentType\":5121"),
            vec!["POSITION"],
        ),
        (
            "index-float.gltf",
            ok.replace("\"componentType\":5123", "\"componentType\":5126"),
            vec!["indices"],
        ),
        // Found by the coverage-guided fuzz target: a GLB header whose total length is below
        // the header's own 12 bytes underflowed inside the parser.
        (
            "glb-short-length.glb",
            "glTF\u{2}\0\0\0\u{4}\0\0\0{\"asset\":{\"version\":\"2.0\"}}".to_string(),
            vec!["GLB header", "12"],
        ),
        (
            "glb-long-length.glb",
            "glTF\u{2}\0\0\0\u{ff}\u{7f}\0\0{}".to_string(),
            vec!["GLB header"],
        ),
        // Found by the importer fuzz smoke: attributes whose accessor type the specification
        // forbids reached an unreachable!() inside the glTF reader (here they point at the u16
        // SCALAR index accessor, or a VEC3 where a VEC2 belongs).
        (
            "color-scalar.gltf",
            finish(base.replace("@ATTR@", ",\"COLOR_0\":1")),
            vec!["COLOR_0", "VEC3 or VEC4"],
        ),
        (
            "texcoord-vec3.gltf",
            finish(base.replace("@ATTR@", ",\"TEXCOORD_0\":0")),
            vec!["TEXCOORD_0", "VEC2"],
        ),
        (
            "normal-scalar.gltf",
            finish(base.replace("@ATTR@", ",\"NORMAL\":1")),
            vec!["NORMAL", "float VEC3"],
        ),
        (
            "tangent-vec3.gltf",
            finish(base.replace("@ATTR@", ",\"TANGENT\":0")),
            vec!["TANGENT", "float VEC4"],
        ),
        (
            "stride-odd.gltf",
            ok.replace(
                "\"byteOffset\":0,\"byteLength\":36}",
                "\"byteOffset\":0,\"byteLength\":36,\"byteStride\":3}",
            ),
            vec!["byteStride"],
        ),
        (
            "buffer-bomb.gltf",
            ok.replace(
                &format!("\"byteLength\":{},", buffer(&TRI, &[0, 1, 2]).len()),
                "\"byteLength\":1099511627776,",
            ),
            vec!["buffer 0"],
        ),
        (
            "scene-index.gltf",
            ok.replace("\"scene\":0", "\"scene\":4"),
            vec!["scene"],
        ),
        (
            "node-matrix-nan.gltf",
            finish(base.replace("@CHILDREN@", ",\"matrix\":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,1e999,1]")),
            vec!["number out of range", "line"],
        ),
        (
            "node-rotation.gltf",
            finish(base.replace("@CHILDREN@", ",\"rotation\":[0,0,0,0]")),
            vec!["node 0", "rotation"],
        ),
        (
            "mesh-index.gltf",
            finish(base.replace("\"nodes\":[{\"mesh\":0", "\"nodes\":[{\"mesh\":3")),
            vec![],
        ),
    ];
    let mut refused = 0;
    let mut failures = Vec::new();
    for (name, json, needles) in &cases {
        match import(name, json.as_bytes(), None) {
            Ok(_) => failures.push(format!("{name}: loaded")),
            Err(msg) => {
                let missing: Vec<&&str> = needles.iter().filter(|n| !msg.contains(**n)).collect();
                if !msg.starts_with(name) || !missing.is_empty() {
                    failures.push(format!("{name}: `{msg}` lacks {missing:?}"));
                } else {
                    refused += 1;
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {}:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    assert_eq!(refused, cases.len());
    // Where viewers conventionally recover: a logged fallback, once.
    let s = expect_warning(
        "texcoord-9.gltf",
        textured(&base_tex(",\"texCoord\":9"), "").as_bytes(),
        "TEXCOORD_9 is not supported; using TEXCOORD_0",
    );
    assert_eq!(s.materials[0].base_color_texture.unwrap().tex_coord, 0);
    let hidden = finish(base.replace("@CHILDREN@", ",\"scale\":[0,0,0]"))
        .replace("\"scenes\":[{\"nodes\":[0]}]", "\"scenes\":[{\"nodes\":[0,1]}]")
        .replace("\"scale\":[0,0,0]}]", "\"scale\":[0,0,0]},{\"mesh\":0}]");
    let s = expect_warning("node-scale-zero.gltf", hidden.as_bytes(), "singular transform");
    assert_eq!(
        s.objects.len(),
        1,
        "the zero-scaled node draws nothing (no NaN normals)"
    );
    // Only a hidden node: nothing to draw, said so.
    expect_err(
        "only-hidden.gltf",
        finish(base.replace("@CHILDREN@", ",\"scale\":[0,0,0]")).as_bytes(),
        None,
        &["no triangles"],
    );
}

/// A 1x1 RGBA PNG.
fn tiny_png() -> Vec<u8> {
    let mut out = Vec::new();
    image::RgbaImage::from_pixel(1, 1, image::Rgba([200, 100, 50, 255]))
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

/// A document of one triangle whose buffer holds, after the positions and indices, the f32
/// data blocks given (one buffer view and accessor each, `accessor 2 + k`, of `ty`); `@TOKENS@`
/// as in [`doc`] for the rest.
fn doc_with(blocks: &[(&str, &[f32])]) -> String {
    let mut data = buffer(&TRI, &[0, 1, 2]);
    let mut views = String::new();
    let mut accessors = String::new();
    for (k, (ty, values)) in blocks.iter().enumerate() {
        let width = match *ty {
            "VEC3" => 3,
            "VEC4" => 4,
            _ => 1,
        };
        let offset = data.len();
        data.extend(values.iter().flat_map(|f| f.to_le_bytes()));
        views += &format!(
            ",{{\"buffer\":0,\"byteOffset\":{offset},\"byteLength\":{}}}",
            values.len() * 4
        );
        accessors += &format!(
            ",{{\"bufferView\":{},\"componentType\":5126,\"count\":{},\"type\":\"{ty}\"}}",
            k + 2,
            values.len() / width
        );
    }
    format!(
        r#"{{"asset":{{"version":"2.0"}},@EXT@"scene":0,"scenes":[{{"nodes":@ROOTS@}}],
"nodes":@NODES@,
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1@TARGETS@}}]@WEIGHTS@}}],
@MATERIALS@
"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}{views}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}{accessors}]}}"#,
        data.len(),
        b64(&data)
    )
}

#[test]
fn morph_targets_instancing_and_unimplemented_features() {
    let fill = |s: String, roots: &str, nodes: &str, rest: &[(&str, &str)]| {
        let s = s.replace("@ROOTS@", roots).replace("@NODES@", nodes);
        let s = rest.iter().fold(s, |s, (k, v)| s.replace(k, v));
        ["@EXT@", "@TARGETS@", "@WEIGHTS@", "@MATERIALS@"]
            .iter()
            .fold(s, |s, t| s.replace(t, ""))
    };
    // Morph targets: vertex i moves by (0, 0, i + 1) at weight 1; the mesh's default weight is
    // 0.5, the second node's own weight 1 (the specification: the node's weights win).
    let deltas = [0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 3.0];
    let morph = fill(
        doc_with(&[("VEC3", &deltas)]),
        "[0,1]",
        r#"[{"mesh":0},{"mesh":0,"weights":[1.0],"translation":[5,0,0]}]"#,
        &[
            ("@TARGETS@", r#","targets":[{"POSITION":2}]"#),
            ("@WEIGHTS@", r#","weights":[0.5]"#),
        ],
    );
    let s = import("morph.gltf", morph.as_bytes(), None).unwrap();
    assert_eq!(s.objects.len(), 2);
    for (o, w) in s.objects.iter().zip([0.5, 1.0]) {
        let mesh = &s.meshes[o.mesh];
        for (i, p) in TRI.iter().enumerate() {
            let want = Vec3::new(p[0], p[1], w * (i as f32 + 1.0));
            let v = mesh
                .vertices
                .iter()
                .map(|v| Vec3::from(v.position))
                .find(|v| (v.truncate() - want.truncate()).length() < 1e-6)
                .unwrap();
            assert!(
                (v - want).length() < 1e-6,
                "weight {w}: vertex {i} at {v}, want {want}"
            );
        }
    }
    // The same displacement of vertex 2 as a sparse accessor without a buffer view (zeros but
    // for the sparse values): only vertex 2 moves.
    let sparse_target = fill(
        doc_with(&[("SCALAR", &[f32::from_bits(2)]), ("VEC3", &[0.0, 0.0, 3.0])]),
        "[0]",
        r#"[{"mesh":0}]"#,
        &[
            ("@TARGETS@", r#","targets":[{"POSITION":4}]"#),
            ("@WEIGHTS@", r#","weights":[0.5]"#),
        ],
    );
    let at = sparse_target.rfind("]}").unwrap();
    let sparse_target = format!(
        "{},{{\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"sparse\":{{\"count\":1,\"indices\":{{\"bufferView\":2,\"componentType\":5123}},\"values\":{{\"bufferView\":3}}}}}}{}",
        &sparse_target[..at],
        &sparse_target[at..]
    );
    let s = import("sparse-morph.gltf", sparse_target.as_bytes(), None).unwrap();
    let z: Vec<f32> = s.meshes[0].vertices.iter().map(|v| v.position[2]).collect();
    assert!(
        z.iter().filter(|&&z| z == 1.5).count() >= 1 && z.iter().all(|&z| z == 0.0 || z == 1.5),
        "{z:?}"
    );
    let bad_weights = fill(
        doc_with(&[("VEC3", &deltas)]),
        "[0]",
        r#"[{"mesh":0}]"#,
        &[
            ("@TARGETS@", r#","targets":[{"POSITION":2}]"#),
            ("@WEIGHTS@", r#","weights":[0.5,0.5]"#),
        ],
    );
    expect_err(
        "weights.gltf",
        bad_weights.as_bytes(),
        None,
        &["2 morph weights for 1 morph targets"],
    );

    // EXT_mesh_gpu_instancing: three instances along x, after the node's own translation.
    let instanced = |attributes: &str, data: &[(&str, &[f32])]| {
        fill(
            doc_with(data),
            "[0]",
            &format!(
                r#"[{{"mesh":0,"translation":[0,1,0],"extensions":{{"EXT_mesh_gpu_instancing":{{"attributes":{attributes}}}}}}}]"#
            ),
            &[("@EXT@", r#""extensionsUsed":["EXT_mesh_gpu_instancing"],"#)],
        )
    };
    let t = [0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 4.0, 0.0, 0.0];
    let s = import(
        "instancing.gltf",
        instanced(r#"{"TRANSLATION":2}"#, &[("VEC3", &t)]).as_bytes(),
        None,
    )
    .unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let at: Vec<Vec3> = s
        .objects
        .iter()
        .map(|o| o.transform.transform_point3(Vec3::ZERO))
        .collect();
    assert_eq!(
        at,
        vec![
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(4.0, 1.0, 0.0)
        ]
    );
    // Scales and rotations per instance: a quarter turn about z and a scale of 2 take (1, 0, 0)
    // to (0, 2, 0).
    let (r, sc) = (
        [
            0.0,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
            std::f32::consts::FRAC_1_SQRT_2,
        ],
        [2.0, 2.0, 2.0],
    );
    let s = import(
        "instancing-trs.gltf",
        instanced(r#"{"ROTATION":2,"SCALE":3}"#, &[("VEC4", &r), ("VEC3", &sc)]).as_bytes(),
        None,
    )
    .unwrap();
    let p = s.objects[0].transform.transform_point3(Vec3::X);
    assert!((p - Vec3::new(0.0, 3.0, 0.0)).length() < 1e-5, "{p}");
    expect_err(
        "instancing-counts.gltf",
        instanced(r#"{"TRANSLATION":2,"SCALE":3}"#, &[("VEC3", &t), ("VEC3", &sc)]).as_bytes(),
        None,
        &["attributes of different counts"],
    );
    expect_err(
        "instancing-type.gltf",
        instanced(r#"{"TRANSLATION":2}"#, &[("VEC4", &r)]).as_bytes(),
        None,
        &["TRANSLATION accessor 2", "float VEC3"],
    );
    // The expansion limit counts instances before anything is read.
    let bomb = instanced(r#"{"TRANSLATION":2}"#, &[("VEC3", &t)]).replace(
        r#""bufferView":2,"componentType":5126,"count":3"#,
        r#""bufferView":2,"componentType":5126,"count":70000"#,
    );
    expect_err(
        "instancing-bomb.gltf",
        bomb.as_bytes(),
        None,
        &["70000 node instances"],
    );
    expect_err(
        "instancing-none.gltf",
        instanced("{}", &[]).as_bytes(),
        None,
        &["no TRANSLATION, ROTATION or SCALE"],
    );

    // Animations, skins and extensions the engine does not implement are named, not dropped in
    // silence; an extension it does not know is named too.
    let motion = fill(
        doc_with(&[("SCALAR", &[0.0, 1.0]), ("VEC3", &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0])]),
        "[0]",
        r#"[{"mesh":0,"material":0,"skin":0}]"#,
        &[
            (
                "@EXT@",
                r#""extensionsUsed":["KHR_materials_transmission","EXT_made_up"],"#,
            ),
            (
                "@MATERIALS@",
                r#""materials":[{"name":"Glass","extensions":{"KHR_materials_transmission":{"transmissionFactor":1}}}],
"animations":[{"name":"Slide","channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}],"samplers":[{"input":2,"output":3}]}],
"skins":[{"joints":[0]}],"#,
            ),
        ],
    );
    let s = import("motion.gltf", motion.as_bytes(), None).unwrap();
    // The clip plays: its node at t = 0.5 is halfway along x.
    let mut s = s;
    assert_eq!(s.animations.clips.len(), 1);
    assert_eq!(s.animations.clips[0].name, "Slide");
    s.animate_all(0.5);
    let at = s.objects[0].transform.transform_point3(Vec3::ZERO);
    assert!((at - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-6, "{at}");
    for needle in [
        "skin 0 but its mesh has no JOINTS_0",
        "`KHR_materials_transmission` is not implemented (materials `Glass`)",
        "`EXT_made_up` is not implemented",
    ] {
        assert!(
            s.warnings.iter().any(|w| w.contains(needle)),
            "no warning with `{needle}`: {:?}",
            s.warnings
        );
    }
}

/// A skinned triangle: JOINTS_0 (unsigned bytes) and WEIGHTS_0 read, weights that do not sum to
/// 1 renormalised with a warning, the node's own transform ignored (the specification), the
/// joint's motion applied by the CPU truth; a vertex naming a joint the skin lacks is an error.
#[test]
fn skins_are_read_and_checked() {
    let skinned = |joint: u32| {
        // Joints: four unsigned bytes per vertex, written as the bits of one f32 each.
        let joints = [f32::from_bits(joint); 3];
        let weights = [0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0];
        doc_with(&[("SCALAR", &joints), ("VEC4", &weights)])
            .replace(
                r#"{"bufferView":2,"componentType":5126,"count":3,"type":"SCALAR"}"#,
                r#"{"bufferView":2,"componentType":5121,"count":3,"type":"VEC4"}"#,
            )
            .replace("@ROOTS@", "[0,1]")
            .replace(
                "@NODES@",
                r#"[{"mesh":0,"skin":0,"translation":[0,0,9]},{"translation":[1,0,0]}]"#,
            )
            .replace("\"indices\":1@TARGETS@", "\"indices\":1")
            .replace(
                "\"attributes\":{\"POSITION\":0}",
                "\"attributes\":{\"POSITION\":0,\"JOINTS_0\":2,\"WEIGHTS_0\":3}",
            )
            .replace("@MATERIALS@", r#""skins":[{"joints":[1]}],"#)
            .replace("@EXT@", "")
            .replace("@WEIGHTS@", "")
    };
    let s = import("skinned.gltf", skinned(0).as_bytes(), None).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("do not sum to 1; renormalised")),
        "{:?}",
        s.warnings
    );
    assert_eq!(s.animations.skinned.len(), 1);
    let sk = &s.animations.skinned[0];
    assert_eq!(sk.influences[0].1[0], 1.0);
    assert_eq!(s.objects[0].transform, glam::Mat4::IDENTITY);
    let v = texmap::reference::skinning::skinned_vertices(&s, sk);
    for (got, p) in v.iter().zip(TRI) {
        let want = Vec3::from(p) + Vec3::X;
        assert!(
            (Vec3::from(got.position) - want).length() < 1e-6,
            "{:?}",
            got.position
        );
    }
    expect_err(
        "skinned-bad-joint.gltf",
        skinned(5).as_bytes(),
        None,
        &["names joint 5 of 1"],
    );
    // A joint past the skin's at weight 0 is no error, and is not left for the shader to read.
    let s = import("skinned-zero-weight.gltf", skinned(200 << 8).as_bytes(), None).unwrap();
    assert!(s.animations.skinned[0]
        .influences
        .iter()
        .all(|(j, _)| j.iter().all(|&j| j == 0)));
}

/// Repeated warnings of one kind are counted into one line (their one number summed); fewer
/// than four, or of different kinds, stay as they are. On MetalRoughSpheresNoTextures (98
/// primitives with degenerate triangles) the import warns once.
#[test]
fn repeated_warnings_are_counted_into_one_line() {
    use texmap::scene::gltf::coalesce_warnings;
    let many: Vec<String> = (0..5)
        .map(|i| format!("mesh {i} primitive 0: {} zero-area triangle(s) dropped", i + 1))
        .chain(["mesh 9 primitive 1: no drawable triangles; skipped".to_string()])
        .collect();
    assert_eq!(
        coalesce_warnings(many),
        [
            "15 zero-area triangle(s) dropped in 5 places (first mesh 0 primitive 0, last mesh 4 primitive 0)",
            "mesh 9 primitive 1: no drawable triangles; skipped",
        ]
    );
    let few: Vec<String> = (0..3)
        .map(|i| format!("mesh {i}: 1 zero-area triangle(s) dropped"))
        .collect();
    assert_eq!(coalesce_warnings(few.clone()), few);
    if let Some(d) = common::asset_dir("MetalRoughSpheresNoTextures") {
        let scene = texmap::scene::gltf::load(
            &d.join("glTF/MetalRoughSpheresNoTextures.gltf"),
            Default::default(),
        )
        .unwrap();
        let degenerate: Vec<&String> = scene
            .warnings
            .iter()
            .filter(|w| w.contains("zero-area"))
            .collect();
        assert_eq!(degenerate.len(), 1, "{:?}", scene.warnings);
        assert!(degenerate[0].contains("in 98 places"), "{}", degenerate[0]);
    }
}
