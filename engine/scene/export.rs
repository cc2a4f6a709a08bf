//! glTF 2.0 export of a [`Scene`]: one `.gltf` (JSON) and one `.bin` next to it, with meshes
//! (POSITION, NORMAL, TEXCOORD_0, TEXCOORD_1, TANGENT, COLOR_0, u32 indices), materials (base
//! colour, metallic, roughness, emissive, alpha mode, double-sided), one node per object, the
//! camera (perspective) and KHR_lights_punctual lights. Textures and the embedded scenes'
//! procedural checker are not exported. Used to publish the benchmark's peer scenes so that any
//! sample can load them with `--scene`.

use std::fmt::Write as _;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};

use super::{AlphaMode, Light, Scene};
use crate::error::{Error, Result};

fn num(v: f32) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "0".into()
    }
}

fn list(v: &[f32]) -> String {
    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(",")
}

fn matrix(m: Mat4) -> String {
    format!("[{}]", list(&m.to_cols_array()))
}

/// A rotation taking −Z to `dir` (lights and cameras look along their node's −Z).
fn looking(dir: Vec3) -> Quat {
    Quat::from_rotation_arc(Vec3::NEG_Z, dir.normalize_or(Vec3::NEG_Z))
}

/// Writes `scene` to `path` (a `.gltf`; the binary buffer goes to the same stem with `.bin`).
pub fn write_gltf(scene: &Scene, path: &Path) -> Result<()> {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .ok_or_else(|| Error::Invalid(format!("{}: no file name", path.display())))?;
    let bin_name = format!("{stem}.bin");
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| -> usize {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        views.push(format!(
            "{{\"buffer\":0,\"byteOffset\":{offset},\"byteLength\":{},\"target\":{target}}}",
            bytes.len()
        ));
        views.len() - 1
    };
    let mut meshes = Vec::new();
    for (mi, mesh) in scene.meshes.iter().enumerate() {
        if mesh.vertices.is_empty() || mesh.indices.is_empty() {
            return Err(Error::Invalid(format!("mesh {mi} (`{}`) is empty", mesh.name)));
        }
        let mut attrs = Vec::new();
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for v in &mesh.vertices {
            lo = lo.min(Vec3::from(v.position));
            hi = hi.max(Vec3::from(v.position));
        }
        let n = mesh.vertices.len();
        let floats = |f: &dyn Fn(&super::Vertex) -> Vec<f32>| -> Vec<u8> {
            mesh.vertices
                .iter()
                .flat_map(f)
                .flat_map(f32::to_le_bytes)
                .collect()
        };
        let channels: [(&str, &str, Vec<u8>); 6] = [
            ("POSITION", "VEC3", floats(&|v| v.position.to_vec())),
            ("NORMAL", "VEC3", floats(&|v| v.normal.to_vec())),
            ("TEXCOORD_0", "VEC2", floats(&|v| v.uv0.to_vec())),
            ("TEXCOORD_1", "VEC2", floats(&|v| v.uv1.to_vec())),
            ("TANGENT", "VEC4", floats(&|v| v.tangent.to_vec())),
            ("COLOR_0", "VEC4", floats(&|v| v.color.to_vec())),
        ];
        for (name, ty, bytes) in channels {
            let view = push_view(&mut bin, &bytes, 34962);
            let bounds = if name == "POSITION" {
                format!(
                    ",\"min\":[{}],\"max\":[{}]",
                    list(&lo.to_array()),
                    list(&hi.to_array())
                )
            } else {
                String::new()
            };
            accessors.push(format!(
                "{{\"bufferView\":{view},\"componentType\":5126,\"count\":{n},\"type\":\"{ty}\"{bounds}}}"
            ));
            attrs.push(format!("\"{name}\":{}", accessors.len() - 1));
        }
        let idx: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = push_view(&mut bin, &idx, 34963);
        accessors.push(format!(
            "{{\"bufferView\":{view},\"componentType\":5125,\"count\":{},\"type\":\"SCALAR\"}}",
            mesh.indices.len()
        ));
        meshes.push((attrs.join(","), accessors.len() - 1));
    }
    // glTF meshes carry their material per primitive: one mesh entry per (mesh, material) used.
    let mut mesh_entries: Vec<(usize, usize)> = Vec::new();
    let mut nodes = Vec::new();
    for o in &scene.objects {
        let key = (o.mesh, o.material);
        let index = match mesh_entries.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                mesh_entries.push(key);
                mesh_entries.len() - 1
            }
        };
        nodes.push(format!(
            "{{\"name\":{:?},\"mesh\":{index},\"matrix\":{}}}",
            o.name,
            matrix(o.transform)
        ));
    }
    let mesh_json: Vec<String> = mesh_entries
        .iter()
        .map(|&(m, mat)| {
            format!(
                "{{\"name\":{:?},\"primitives\":[{{\"attributes\":{{{}}},\"indices\":{},\"material\":{mat}}}]}}",
                scene.meshes[m].name, meshes[m].0, meshes[m].1
            )
        })
        .collect();
    let materials: Vec<String> = scene
        .materials
        .iter()
        .map(|m| {
            let alpha = match m.alpha_mode {
                AlphaMode::Opaque => "\"OPAQUE\"".to_string(),
                AlphaMode::Mask => format!("\"MASK\",\"alphaCutoff\":{}", num(m.alpha_cutoff)),
                AlphaMode::Blend => "\"BLEND\"".to_string(),
            };
            // The material extensions the engine reads, where they differ from the defaults.
            let mut ext = Vec::new();
            if m.ior != 1.5 {
                ext.push(format!("\"KHR_materials_ior\":{{\"ior\":{}}}", num(m.ior)));
            }
            if m.unlit {
                ext.push("\"KHR_materials_unlit\":{}".to_string());
            }
            if m.clearcoat.is_on() {
                ext.push(format!(
                    "\"KHR_materials_clearcoat\":{{\"clearcoatFactor\":{},\"clearcoatRoughnessFactor\":{}}}",
                    num(m.clearcoat.factor.clamp(0.0, 1.0)),
                    num(m.clearcoat.roughness.clamp(0.0, 1.0))
                ));
            }
            if m.sheen.is_on() {
                ext.push(format!(
                    "\"KHR_materials_sheen\":{{\"sheenColorFactor\":[{}],\"sheenRoughnessFactor\":{}}}",
                    list(&m.sheen.color.clamp(Vec3::ZERO, Vec3::ONE).to_array()),
                    num(m.sheen.roughness.clamp(0.0, 1.0))
                ));
            }
            let ext = if ext.is_empty() {
                String::new()
            } else {
                format!(",\"extensions\":{{{}}}", ext.join(","))
            };
            format!(
                "{{\"name\":{:?},\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{}],\"metallicFactor\":{},\"roughnessFactor\":{}}},\"emissiveFactor\":[{}],\"alphaMode\":{alpha},\"doubleSided\":{}{ext}}}",
                m.name,
                list(&m.base_color.to_array()),
                num(m.metallic.clamp(0.0, 1.0)),
                num(m.roughness.clamp(0.0, 1.0)),
                list(&m.emissive.clamp(Vec3::ZERO, Vec3::ONE).to_array()),
                m.double_sided
            )
        })
        .collect();
    // Camera node: the inverse of the view matrix.
    let cam = &scene.camera;
    let camera_node = format!(
        "{{\"name\":\"camera\",\"camera\":0,\"matrix\":{}}}",
        matrix(cam.view().inverse())
    );
    nodes.push(camera_node);
    let mut lights = Vec::new();
    for (i, l) in scene.lights.iter().enumerate() {
        let (json, m) = match *l {
            Light::Directional { direction, color, .. } => {
                let (c, k) = split_color(color);
                (
                    format!(
                        "{{\"type\":\"directional\",\"color\":[{}],\"intensity\":{}}}",
                        list(&c),
                        num(k)
                    ),
                    Mat4::from_quat(looking(-direction)),
                )
            }
            Light::Point {
                position,
                color,
                range,
                ..
            } => {
                let (c, k) = split_color(color);
                (
                    format!(
                        "{{\"type\":\"point\",\"color\":[{}],\"intensity\":{}{}}}",
                        list(&c),
                        num(k),
                        range
                            .map(|r| format!(",\"range\":{}", num(r)))
                            .unwrap_or_default()
                    ),
                    Mat4::from_translation(position),
                )
            }
            Light::Spot {
                position,
                direction,
                color,
                range,
                inner_cone,
                outer_cone,
                ..
            } => {
                let (c, k) = split_color(color);
                (
                    format!(
                        "{{\"type\":\"spot\",\"color\":[{}],\"intensity\":{}{},\"spot\":{{\"innerConeAngle\":{},\"outerConeAngle\":{}}}}}",
                        list(&c),
                        num(k),
                        range.map(|r| format!(",\"range\":{}", num(r))).unwrap_or_default(),
                        num(inner_cone),
                        num(outer_cone)
                    ),
                    Mat4::from_rotation_translation(looking(direction), position),
                )
            }
        };
        lights.push(json);
        nodes.push(format!(
            "{{\"name\":\"light {i}\",\"matrix\":{},\"extensions\":{{\"KHR_lights_punctual\":{{\"light\":{i}}}}}}}",
            matrix(m)
        ));
    }
    let node_list: Vec<String> = (0..nodes.len()).map(|i| i.to_string()).collect();
    let mut json = String::new();
    let _ = write!(
        json,
        "{{\"asset\":{{\"version\":\"2.0\",\"generator\":\"texmap\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[{}]}}],\"nodes\":[{}],\"meshes\":[{}],\"materials\":[{}],\"accessors\":[{}],\"bufferViews\":[{}],\"buffers\":[{{\"uri\":{:?},\"byteLength\":{}}}],\"cameras\":[{{\"type\":\"perspective\",\"perspective\":{{\"yfov\":{},\"znear\":{},\"zfar\":{}}}}}]",
        node_list.join(","),
        nodes.join(","),
        mesh_json.join(","),
        materials.join(","),
        accessors.join(","),
        views.join(","),
        bin_name,
        bin.len(),
        num(cam.fov_y),
        num(cam.near),
        num(cam.far)
    );
    let mut used: Vec<&str> = Vec::new();
    if !lights.is_empty() {
        used.push("\"KHR_lights_punctual\"");
    }
    if scene.materials.iter().any(|m| m.ior != 1.5) {
        used.push("\"KHR_materials_ior\"");
    }
    if scene.materials.iter().any(|m| m.clearcoat.is_on()) {
        used.push("\"KHR_materials_clearcoat\"");
    }
    if scene.materials.iter().any(|m| m.sheen.is_on()) {
        used.push("\"KHR_materials_sheen\"");
    }
    if scene.materials.iter().any(|m| m.unlit) {
        used.push("\"KHR_materials_unlit\"");
    }
    if !used.is_empty() {
        let _ = write!(json, ",\"extensionsUsed\":[{}]", used.join(","));
    }
    if !lights.is_empty() {
        let _ = write!(
            json,
            ",\"extensions\":{{\"KHR_lights_punctual\":{{\"lights\":[{}]}}}}",
            lights.join(",")
        );
    }
    json.push('}');
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    std::fs::write(path, json).map_err(|e| Error::io(path, e))?;
    let bin_path = path.with_file_name(bin_name);
    std::fs::write(&bin_path, bin).map_err(|e| Error::io(&bin_path, e))
}

/// Splits a colour × intensity into a colour with max component 1 and the intensity.
fn split_color(c: Vec3) -> ([f32; 3], f32) {
    let k = c.max_element();
    if k > 0.0 {
        ((c / k).to_array(), k)
    } else {
        ([1.0, 1.0, 1.0], 0.0)
    }
}
