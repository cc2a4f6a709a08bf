//! The parts of a glTF file beyond static meshes and materials: what the importer does with
//! morph targets (their default weights applied), `EXT_mesh_gpu_instancing` (one object per
//! instance), and the warnings that name every feature of a file the engine does not implement
//! (animations, skins, extensions it does not know), so that nothing is dropped in silence.

use std::collections::BTreeMap;

use glam::{Mat4, Quat, Vec3};

use super::Importer;
use crate::error::Result;

/// `EXT_mesh_gpu_instancing`: a node's mesh drawn once per instance.
pub const EXT_MESH_GPU_INSTANCING: &str = "EXT_mesh_gpu_instancing";

/// Extensions the importer knows but does not implement, with what a file that uses them gets
/// instead (named in a warning when a file lists one in `extensionsUsed`; refused when it lists
/// one in `extensionsRequired`).
pub const KNOWN_UNIMPLEMENTED: &[(&str, &str)] = &[
    (
        "KHR_materials_transmission",
        "transmissive surfaces are drawn opaque",
    ),
    (
        "KHR_materials_volume",
        "volumes are not attenuated (thickness and attenuation ignored)",
    ),
    (
        "KHR_materials_iridescence",
        "no thin-film interference; the base layer is drawn",
    ),
    ("KHR_materials_anisotropy", "specular highlights are isotropic"),
    ("KHR_materials_dispersion", "no dispersion"),
    (
        "KHR_materials_diffuse_transmission",
        "no diffuse transmission; surfaces are opaque",
    ),
    (
        "KHR_materials_variants",
        "each primitive keeps its default material",
    ),
    (
        "KHR_materials_pbrSpecularGlossiness",
        "the metal-rough fallback of those materials is drawn",
    ),
    (
        "KHR_texture_basisu",
        "KTX2 textures are not decoded; the fallback images are used",
    ),
    (
        "EXT_texture_webp",
        "WebP textures are not decoded; the fallback images are used",
    ),
    (
        "MSFT_texture_dds",
        "DDS textures are not decoded; the fallback images are used",
    ),
    (
        "KHR_draco_mesh_compression",
        "compressed geometry is not decoded; the uncompressed fallback is drawn",
    ),
    (
        "EXT_meshopt_compression",
        "compressed buffers are not decoded; the fallback buffers are read",
    ),
    (
        "KHR_mesh_quantization",
        "quantized attributes are refused where a primitive uses them",
    ),
    ("KHR_animation_pointer", "animations are not played"),
    (
        "EXT_lights_image_based",
        "its environment is not read (give one with --env)",
    ),
    ("KHR_lights_area", "area lights are not imported"),
    ("KHR_xmp", "XMP metadata is not read"),
    ("KHR_xmp_json_ld", "XMP metadata is not read"),
];

/// The attributes a morph target moves: positions, normals and tangents (xyz of xyzw).
pub(super) type MorphedAttributes<'a> = (
    &'a mut [[f32; 3]],
    Option<&'a mut [[f32; 3]]>,
    Option<&'a mut [[f32; 4]]>,
);

impl Importer<'_> {
    /// Warns once per extension in `extensionsUsed` that the importer does not implement, with
    /// the materials that use it where it is a material extension.
    pub(super) fn warn_unimplemented_extensions(&mut self, doc: &gltf::Document, supported: &[&str]) {
        let mut users: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for m in doc.materials() {
            if let Some(ext) = m.extensions() {
                for name in ext.keys() {
                    let label = match m.name() {
                        Some(n) => format!("`{n}`"),
                        None => format!("#{}", m.index().unwrap_or(0)),
                    };
                    users.entry(name.clone()).or_default().push(label);
                }
            }
        }
        for ext in doc.extensions_used() {
            if supported.contains(&ext) {
                continue;
            }
            let what = KNOWN_UNIMPLEMENTED
                .iter()
                .find(|(n, _)| *n == ext)
                .map_or("not known to this importer; ignored", |(_, w)| w);
            let used_by = match users.get(ext) {
                Some(list) => {
                    let shown: Vec<&str> = list.iter().take(6).map(String::as_str).collect();
                    let more = list.len().saturating_sub(shown.len());
                    format!(
                        " (materials {}{})",
                        shown.join(", "),
                        if more > 0 {
                            format!(" and {more} more")
                        } else {
                            String::new()
                        }
                    )
                }
                None => String::new(),
            };
            self.warn(format!("extension `{ext}` is not implemented{used_by}: {what}"));
        }
    }

    /// Warns about what of a file's motion is not played: morph-weight tracks.
    pub(super) fn warn_motion(&mut self, doc: &gltf::Document) {
        let morph: Vec<String> = doc
            .animations()
            .filter(|a| {
                a.channels()
                    .any(|c| c.target().property() == gltf::animation::Property::MorphTargetWeights)
            })
            .map(|a| match a.name() {
                Some(n) => format!("`{n}`"),
                None => format!("#{}", a.index()),
            })
            .collect();
        if !morph.is_empty() {
            self.warn(format!(
                "the morph-weight tracks of animation(s) {} are not played (animated morph weights are not implemented); morph targets keep their default weights",
                morph.join(", ")
            ));
        }
    }

    /// The morph-target weights a node's mesh is drawn with: the node's, else the mesh's, else
    /// zeros (the specification's order). A list longer or shorter than the targets is an error.
    pub(super) fn morph_weights(&self, node: Option<&gltf::Node>, mesh: &gltf::Mesh) -> Result<Vec<f32>> {
        let targets = mesh
            .primitives()
            .map(|p| p.morph_targets().len())
            .max()
            .unwrap_or(0);
        let weights = node.and_then(|n| n.weights()).or(mesh.weights()).unwrap_or(&[]);
        if targets == 0 {
            return Ok(Vec::new());
        }
        if !weights.is_empty() && weights.len() != targets {
            return Err(self.err(format!(
                "mesh {}: {} morph weights for {targets} morph targets",
                mesh.index(),
                weights.len()
            )));
        }
        if let Some(w) = weights.iter().find(|w| !w.is_finite()) {
            return Err(self.err(format!("mesh {}: morph weight {w} is not finite", mesh.index())));
        }
        let mut out = weights.to_vec();
        out.resize(targets, 0.0);
        Ok(out)
    }

    /// Adds the morph targets' displacements, scaled by `weights`, to a primitive's positions,
    /// normals and tangents (a weight of zero reads nothing).
    pub(super) fn apply_morph_targets(
        &self,
        what: &str,
        p: &gltf::Primitive,
        buffers: &[Vec<u8>],
        weights: &[f32],
        attributes: MorphedAttributes<'_>,
    ) -> Result<()> {
        use gltf::accessor::{DataType, Dimensions};
        let (positions, mut normals, mut tangents) = attributes;
        let n = positions.len();
        for (t, target) in p.morph_targets().enumerate() {
            let w = weights.get(t).copied().unwrap_or(0.0);
            if w == 0.0 {
                continue;
            }
            let read = |a: Option<gltf::Accessor>, name: &str| -> Result<Option<Vec<[f32; 3]>>> {
                let Some(a) = a else { return Ok(None) };
                self.check_accessor(what, &a, buffers)?;
                if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Vec3 {
                    return Err(self.err(format!(
                        "{what}: morph target {t} {name} accessor {} is {:?} {:?}; float VEC3 is read (KHR_mesh_quantization is not supported)",
                        a.index(),
                        a.data_type(),
                        a.dimensions()
                    )));
                }
                let v: Vec<[f32; 3]> =
                    gltf::accessor::Iter::new(a, |b| buffers.get(b.index()).map(|d| d.as_slice()))
                        .map(|i| i.collect())
                        .unwrap_or_default();
                if v.len() != n {
                    return Err(self.err(format!(
                        "{what}: morph target {t} {name} has {} elements, POSITION has {n}",
                        v.len()
                    )));
                }
                if v.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(self.err(format!("{what}: morph target {t} {name} is not finite")));
                }
                Ok(Some(v))
            };
            let add = |dst: &mut [f32], d: &[f32; 3]| {
                for k in 0..3 {
                    dst[k] += w * d[k];
                }
            };
            if let Some(d) = read(target.positions(), "POSITION")? {
                positions.iter_mut().zip(&d).for_each(|(p, d)| add(p, d));
            }
            if let (Some(d), Some(dst)) = (read(target.normals(), "NORMAL")?, normals.as_deref_mut()) {
                dst.iter_mut().zip(&d).for_each(|(p, d)| add(p, d));
            }
            if let (Some(d), Some(dst)) = (read(target.tangents(), "TANGENT")?, tangents.as_deref_mut()) {
                dst.iter_mut().zip(&d).for_each(|(p, d)| add(&mut p[..3], d));
            }
        }
        Ok(())
    }

    /// The instance transforms of a node's `EXT_mesh_gpu_instancing` (None without it): each
    /// instance's TRS in the node's space (the node's world transform applies after it), from
    /// float translations and scales and float or normalized-integer rotations.
    pub(super) fn gpu_instances(
        &self,
        doc: &gltf::Document,
        node: &gltf::Node,
        buffers: &[Vec<u8>],
    ) -> Result<Option<Vec<Mat4>>> {
        use gltf::accessor::{DataType, Dimensions};
        let Some(ext) = node.extension_value(EXT_MESH_GPU_INSTANCING) else {
            return Ok(None);
        };
        let what = format!("node {} {EXT_MESH_GPU_INSTANCING}", node.index());
        let attributes = ext.get("attributes").and_then(|a| a.as_object());
        let accessor = |name: &str| -> Result<Option<gltf::Accessor>> {
            let Some(v) = attributes.and_then(|a| a.get(name)) else {
                return Ok(None);
            };
            let index = v
                .as_u64()
                .ok_or_else(|| self.err(format!("{what}: {name} is not an accessor index")))?;
            let a = doc
                .accessors()
                .nth(index as usize)
                .ok_or_else(|| self.err(format!("{what}: {name} accessor {index} out of range")))?;
            self.check_accessor(&what, &a, buffers)?;
            Ok(Some(a))
        };
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());
        let (t, r, s) = (
            accessor("TRANSLATION")?,
            accessor("ROTATION")?,
            accessor("SCALE")?,
        );
        let counts: Vec<usize> = [&t, &r, &s]
            .iter()
            .filter_map(|a| a.as_ref().map(|a| a.count()))
            .collect();
        let Some(&count) = counts.first() else {
            return Err(self.err(format!("{what}: no TRANSLATION, ROTATION or SCALE attribute")));
        };
        if counts.iter().any(|&c| c != count) {
            return Err(self.err(format!("{what}: attributes of different counts {counts:?}")));
        }
        let vec3 = |a: &gltf::Accessor, name: &str| -> Result<Vec<Vec3>> {
            if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Vec3 {
                return Err(self.err(format!(
                    "{what}: {name} accessor {} is {:?} {:?}; the extension requires float VEC3",
                    a.index(),
                    a.data_type(),
                    a.dimensions()
                )));
            }
            let v: Vec<[f32; 3]> = gltf::accessor::Iter::new(a.clone(), get)
                .map(|i| i.collect())
                .unwrap_or_default();
            Ok(v.into_iter().map(Vec3::from).collect())
        };
        let translations = match &t {
            Some(a) => vec3(a, "TRANSLATION")?,
            None => vec![Vec3::ZERO; count],
        };
        let scales = match &s {
            Some(a) => vec3(a, "SCALE")?,
            None => vec![Vec3::ONE; count],
        };
        let rotations: Vec<Quat> = match &r {
            None => vec![Quat::IDENTITY; count],
            Some(a) => {
                // Normalized integers as the specification's Animations section decodes them.
                let q: Vec<[f32; 4]> = match (a.data_type(), a.dimensions(), a.normalized()) {
                    (DataType::F32, Dimensions::Vec4, _) => gltf::accessor::Iter::<[f32; 4]>::new(a.clone(), get)
                        .map(|i| i.collect())
                        .unwrap_or_default(),
                    (DataType::I16, Dimensions::Vec4, true) => gltf::accessor::Iter::<[i16; 4]>::new(a.clone(), get)
                        .map(|i| i.map(|c| c.map(|x| (x as f32 / 32767.0).max(-1.0))).collect())
                        .unwrap_or_default(),
                    (DataType::I8, Dimensions::Vec4, true) => gltf::accessor::Iter::<[i8; 4]>::new(a.clone(), get)
                        .map(|i| i.map(|c| c.map(|x| (x as f32 / 127.0).max(-1.0))).collect())
                        .unwrap_or_default(),
                    (ty, dim, _) => {
                        return Err(self.err(format!(
                            "{what}: ROTATION accessor {} is {ty:?} {dim:?}; the extension requires float or normalized byte or short VEC4",
                            a.index()
                        )))
                    }
                };
                q.into_iter().map(|c| Quat::from_array(c).normalize()).collect()
            }
        };
        let mut out = Vec::with_capacity(count);
        for i in 0..count {
            let m = Mat4::from_scale_rotation_translation(scales[i], rotations[i], translations[i]);
            if !m.is_finite() {
                return Err(self.err(format!("{what}: instance {i} transform is not finite")));
            }
            out.push(m);
        }
        Ok(Some(out))
    }
}

/// The number of instances a node's `EXT_mesh_gpu_instancing` declares (1 without it), read from
/// the accessors' counts alone (the expansion limits are checked before anything is read).
pub(super) fn instance_count(doc: &gltf::Document, node: &gltf::Node) -> u64 {
    let Some(attributes) = node
        .extension_value(EXT_MESH_GPU_INSTANCING)
        .and_then(|e| e.get("attributes"))
        .and_then(|a| a.as_object())
    else {
        return 1;
    };
    attributes
        .values()
        .filter_map(|v| v.as_u64())
        .filter_map(|i| doc.accessors().nth(i as usize))
        .map(|a| a.count() as u64)
        .max()
        .unwrap_or(1)
}

impl Importer<'_> {
    /// The file's animations as clips over the node instances (`instances[n]`: the instances of
    /// glTF node n in the traversal, usually one). Accessor types the specification does not
    /// allow, keys that do not increase, and non-finite values are errors naming the channel.
    pub(super) fn clips(
        &self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
        instances: &[Vec<usize>],
        targets: &[usize],
    ) -> Result<Vec<crate::scene::animation::Clip>> {
        use crate::scene::animation::{Clip, Interpolation, Property, Track};
        use gltf::accessor::{DataType, Dimensions};
        use gltf::animation::util::ReadOutputs;
        let mut clips = Vec::new();
        for anim in doc.animations() {
            let name = anim
                .name()
                .map_or_else(|| format!("{}", anim.index()), str::to_string);
            let mut tracks = Vec::new();
            for (c, channel) in anim.channels().enumerate() {
                let what = format!("animation `{name}` channel {c}");
                let sampler = channel.sampler();
                let (input, output) = (sampler.input(), sampler.output());
                self.check_accessor(&what, &input, buffers)?;
                self.check_accessor(&what, &output, buffers)?;
                if input.data_type() != DataType::F32 || input.dimensions() != Dimensions::Scalar {
                    return Err(self.err(format!(
                        "{what}: input accessor {} is {:?} {:?}; the specification requires float SCALAR times",
                        input.index(),
                        input.data_type(),
                        input.dimensions()
                    )));
                }
                let node = channel.target().node().index();
                let property = match channel.target().property() {
                    gltf::animation::Property::Translation => Property::Translation,
                    gltf::animation::Property::Rotation => Property::Rotation,
                    gltf::animation::Property::Scale => Property::Scale,
                    gltf::animation::Property::MorphTargetWeights => Property::Weights,
                };
                let (dims, ints) = match property {
                    Property::Translation | Property::Scale => (Dimensions::Vec3, false),
                    Property::Rotation => (Dimensions::Vec4, true),
                    Property::Weights => (Dimensions::Scalar, true),
                };
                let int_ok = ints
                    && output.normalized()
                    && matches!(
                        output.data_type(),
                        DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16
                    );
                if output.dimensions() != dims || !(output.data_type() == DataType::F32 || int_ok) {
                    return Err(self.err(format!(
                        "{what}: output accessor {} is {:?} {:?} for {property:?}; the specification requires float{} {dims:?}",
                        output.index(),
                        output.data_type(),
                        output.dimensions(),
                        if ints { " or normalized integer" } else { "" }
                    )));
                }
                let reader = channel.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
                let times: Vec<f32> = reader.read_inputs().map(|i| i.collect()).unwrap_or_default();
                let values: Vec<f32> = match reader.read_outputs() {
                    Some(ReadOutputs::Translations(i)) | Some(ReadOutputs::Scales(i)) => {
                        i.flatten().collect()
                    }
                    Some(ReadOutputs::Rotations(r)) => r.into_f32().flatten().collect(),
                    Some(ReadOutputs::MorphTargetWeights(w)) => w.into_f32().collect(),
                    None => Vec::new(),
                };
                let interpolation = match sampler.interpolation() {
                    gltf::animation::Interpolation::Step => Interpolation::Step,
                    gltf::animation::Interpolation::Linear => Interpolation::Linear,
                    gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
                };
                let per_key = if interpolation == Interpolation::CubicSpline {
                    3
                } else {
                    1
                };
                let width = match property {
                    Property::Weights => targets.get(node).copied().unwrap_or(0).max(1),
                    p => p.width(0),
                };
                if values.len() != times.len() * per_key * width {
                    return Err(self.err(format!(
                        "{what}: {} output values for {} keys (expected {} per key)",
                        values.len(),
                        times.len(),
                        per_key * width
                    )));
                }
                for &instance in instances.get(node).map(Vec::as_slice).unwrap_or(&[]) {
                    tracks.push(Track {
                        node: instance,
                        property,
                        interpolation,
                        times: times.clone(),
                        values: values.clone(),
                        width,
                    });
                }
            }
            clips.push(Clip { name, tracks });
        }
        Ok(clips)
    }
}

/// One vertex's joint influences: up to eight (JOINTS_0/WEIGHTS_0 then JOINTS_1/WEIGHTS_1)
/// joint indices into the skin's joint list and their weights, renormalised to sum 1.
pub type Influence = ([u32; 8], [f32; 8]);

impl Importer<'_> {
    /// A primitive's joint influences per vertex (None without JOINTS_0): accessor types the
    /// specification allows (unsigned byte or short joints; float or normalized unsigned byte or
    /// short weights), counts equal to POSITION's. Weights that do not sum to 1 are renormalised
    /// (with a warning); a vertex whose weights are all zero follows its first joint alone.
    pub(super) fn influences(
        &mut self,
        what: &str,
        p: &gltf::Primitive,
        buffers: &[Vec<u8>],
        n: usize,
    ) -> Result<Option<Vec<Influence>>> {
        use gltf::accessor::{DataType, Dimensions};
        use gltf::Semantic;
        if p.get(&Semantic::Joints(0)).is_none() {
            return Ok(None);
        }
        let reader = p.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
        let mut out: Vec<Influence> = vec![([0; 8], [0.0; 8]); n];
        for set in 0..2u32 {
            let (Some(j), w) = (p.get(&Semantic::Joints(set)), p.get(&Semantic::Weights(set))) else {
                continue;
            };
            let Some(w) = w else {
                return Err(self.err(format!("{what}: JOINTS_{set} without WEIGHTS_{set}")));
            };
            let joints_ok = matches!(j.data_type(), DataType::U8 | DataType::U16)
                && !j.normalized()
                && j.dimensions() == Dimensions::Vec4;
            let weights_ok = w.dimensions() == Dimensions::Vec4
                && (w.data_type() == DataType::F32
                    || (matches!(w.data_type(), DataType::U8 | DataType::U16) && w.normalized()));
            if !joints_ok || !weights_ok {
                return Err(self.err(format!(
                    "{what}: JOINTS_{set} is {:?} {:?} and WEIGHTS_{set} {:?} {:?}{}; the specification requires unsigned byte or short VEC4 joints and float or normalized unsigned byte or short VEC4 weights",
                    j.data_type(),
                    j.dimensions(),
                    w.data_type(),
                    w.dimensions(),
                    if w.normalized() { " normalized" } else { "" }
                )));
            }
            let joints: Vec<[u16; 4]> = reader
                .read_joints(set)
                .map(|i| i.into_u16().collect())
                .unwrap_or_default();
            let weights: Vec<[f32; 4]> = reader
                .read_weights(set)
                .map(|i| i.into_f32().collect())
                .unwrap_or_default();
            if joints.len() != n || weights.len() != n {
                return Err(self.err(format!(
                    "{what}: JOINTS_{set} has {} and WEIGHTS_{set} {} elements, POSITION has {n}",
                    joints.len(),
                    weights.len()
                )));
            }
            let base = 4 * set as usize;
            for (v, (j, w)) in out.iter_mut().zip(joints.iter().zip(&weights)) {
                for k in 0..4 {
                    v.0[base + k] = u32::from(j[k]);
                    v.1[base + k] = if w[k].is_finite() { w[k].max(0.0) } else { 0.0 };
                }
            }
        }
        let mut off = 0usize;
        for v in &mut out {
            let sum: f32 = v.1.iter().sum();
            if (sum - 1.0).abs() > 2e-3 {
                off += 1;
            }
            if sum > 0.0 {
                v.1.iter_mut().for_each(|w| *w /= sum);
            } else {
                v.1 = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            }
            // A joint of weight 0 is never read: the skinning shader reads all eight slots, so
            // an index past the skin's joints must not be left there.
            for k in 0..8 {
                if v.1[k] == 0.0 {
                    v.0[k] = 0;
                }
            }
        }
        if off > 0 {
            self.warn(format!(
                "{what}: {off} vertex weight set(s) do not sum to 1; renormalised"
            ));
        }
        Ok(Some(out))
    }
}

impl Importer<'_> {
    /// The skins of the skinned objects `pending` ((object, mesh, glTF skin)): each used skin's
    /// joints as node instances and its inverse bind matrices (identity without them), and every
    /// skinned object with its influences. A joint outside the scene, an inverse-bind accessor
    /// that is not float MAT4 or holds fewer matrices than joints, or an influence naming a joint
    /// the skin does not have is an error.
    pub(super) fn skins(
        &mut self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
        instances: &[Vec<usize>],
        pending: &[(usize, usize, usize)],
        meshes: &[crate::scene::Mesh],
        animations: &mut crate::scene::animation::Animations,
    ) -> Result<()> {
        use crate::scene::animation::{Skin, SkinnedMesh};
        use gltf::accessor::{DataType, Dimensions};
        let mut made: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
        for &(object, mesh, skin_index) in pending {
            let skin = match made.get(&skin_index) {
                Some(&s) => s,
                None => {
                    let gs = doc
                        .skins()
                        .nth(skin_index)
                        .ok_or_else(|| self.err(format!("skin {skin_index} out of range")))?;
                    let what = format!("skin {skin_index}");
                    let mut joints = Vec::new();
                    for j in gs.joints() {
                        let instance = instances
                            .get(j.index())
                            .and_then(|i| i.first().copied())
                            .ok_or_else(|| {
                                self.err(format!("{what}: joint node {} is not in the scene", j.index()))
                            })?;
                        joints.push(instance);
                    }
                    let inverse_bind = match gs.inverse_bind_matrices() {
                        None => vec![Mat4::IDENTITY; joints.len()],
                        Some(a) => {
                            self.check_accessor(&what, &a, buffers)?;
                            if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Mat4 {
                                return Err(self.err(format!(
                                    "{what}: inverseBindMatrices accessor {} is {:?} {:?}; the specification requires float MAT4",
                                    a.index(),
                                    a.data_type(),
                                    a.dimensions()
                                )));
                            }
                            let m: Vec<Mat4> = gs
                                .reader(|b| buffers.get(b.index()).map(|d| d.as_slice()))
                                .read_inverse_bind_matrices()
                                .map(|i| i.map(|m| Mat4::from_cols_array_2d(&m)).collect())
                                .unwrap_or_default();
                            if m.len() < joints.len() {
                                return Err(self.err(format!(
                                    "{what}: {} inverse bind matrices for {} joints",
                                    m.len(),
                                    joints.len()
                                )));
                            }
                            if !m.iter().all(|m| m.is_finite()) {
                                return Err(self.err(format!("{what}: an inverse bind matrix is not finite")));
                            }
                            m[..joints.len()].to_vec()
                        }
                    };
                    animations.skins.push(Skin { joints, inverse_bind });
                    made.insert(skin_index, animations.skins.len() - 1);
                    animations.skins.len() - 1
                }
            };
            let influences = self.influences.get(&mesh).cloned().unwrap_or_default();
            let count = animations.skins[skin].joints.len() as u32;
            if let Some(bad) = influences
                .iter()
                .flat_map(|(j, w)| j.iter().zip(w))
                .find(|(&j, &w)| w > 0.0 && j >= count)
            {
                return Err(self.err(format!(
                    "skin {skin_index}: a vertex names joint {} of {count}",
                    bad.0
                )));
            }
            let positions: Vec<glam::Vec3> = meshes
                .get(mesh)
                .map(|m| m.vertices.iter().map(|v| glam::Vec3::from(v.position)).collect())
                .unwrap_or_default();
            let joint_reach = SkinnedMesh::reach(&animations.skins[skin], &influences, &positions);
            animations.skinned.push(SkinnedMesh {
                object,
                mesh,
                skin,
                influences,
                joint_reach,
            });
        }
        Ok(())
    }
}
