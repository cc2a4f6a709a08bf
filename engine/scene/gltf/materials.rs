//! Materials: samplers, texture references (with `KHR_texture_transform`), the metallic-roughness
//! material and its extensions, and the engine's surface maps.

use glam::{Vec3, Vec4};

use super::{Importer, SUPPORTED_EXTENSIONS, TEXMAP_SURFACE_MAPS};
use crate::error::Result;
use crate::scene::{AlphaMode, Material, SamplerInfo, Scene, TextureRef, UvTransform, Wrap};

fn uv_transform(ext: Option<&gltf::json::Value>) -> (UvTransform, Option<u32>) {
    let Some(v) = ext else {
        return (UvTransform::default(), None);
    };
    let pair = |key: &str, default: [f32; 2]| {
        v.get(key)
            .and_then(|a| a.as_array())
            .filter(|a| a.len() == 2)
            .and_then(|a| Some([a[0].as_f64()? as f32, a[1].as_f64()? as f32]))
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .unwrap_or(default)
    };
    let rotation = v
        .get("rotation")
        .and_then(|r| r.as_f64())
        .map(|r| r as f32)
        .filter(|r| r.is_finite())
        .unwrap_or(0.0);
    let tex_coord = v.get("texCoord").and_then(|t| t.as_u64()).map(|t| t as u32);
    (
        UvTransform {
            offset: pair("offset", [0.0; 2]),
            rotation,
            scale: pair("scale", [1.0; 2]),
        },
        tex_coord,
    )
}

/// `KHR_texture_transform` of a base-colour or emissive texture (parsed by gltf-json itself).
fn info_transform(info: &gltf::texture::Info) -> (UvTransform, Option<u32>) {
    match info.texture_transform() {
        Some(t) => {
            let finite2 = |v: [f32; 2], d: [f32; 2]| if v.iter().all(|x| x.is_finite()) { v } else { d };
            let r = t.rotation();
            (
                UvTransform {
                    offset: finite2(t.offset(), [0.0; 2]),
                    rotation: if r.is_finite() { r } else { 0.0 },
                    scale: finite2(t.scale(), [1.0; 2]),
                },
                t.tex_coord(),
            )
        }
        None => (UvTransform::default(), None),
    }
}

/// One sampler per glTF texture into `scene.samplers` (they are cheap and deduplicated at
/// upload); returns each texture's sampler and image.
pub(super) fn samplers(doc: &gltf::Document, scene: &mut Scene) -> (Vec<usize>, Vec<usize>) {
    let mut texture_sampler = Vec::new();
    let mut texture_image = Vec::new();
    for t in doc.textures() {
        texture_image.push(t.source().index());
        let s = t.sampler();
        use gltf::texture::{MagFilter, MinFilter, WrappingMode};
        let wrap = |w: WrappingMode| match w {
            WrappingMode::Repeat => Wrap::Repeat,
            WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
            WrappingMode::ClampToEdge => Wrap::Clamp,
        };
        let (min_linear, mip_linear) = match s.min_filter() {
            None | Some(MinFilter::LinearMipmapLinear) => (true, Some(true)),
            Some(MinFilter::Nearest) => (false, None),
            Some(MinFilter::Linear) => (true, None),
            Some(MinFilter::NearestMipmapNearest) => (false, Some(false)),
            Some(MinFilter::LinearMipmapNearest) => (true, Some(false)),
            Some(MinFilter::NearestMipmapLinear) => (false, Some(true)),
        };
        scene.samplers.push(SamplerInfo {
            mag_linear: !matches!(s.mag_filter(), Some(MagFilter::Nearest)),
            min_linear,
            mip_linear,
            wrap: [wrap(s.wrap_s()), wrap(s.wrap_t())],
        });
        texture_sampler.push(scene.samplers.len() - 1);
    }
    (texture_sampler, texture_image)
}

impl Importer<'_> {
    /// The file's materials into `scene.materials`, then the glTF default material (returned:
    /// its index, for primitives without one).
    pub(super) fn materials(
        &mut self,
        doc: &gltf::Document,
        texture_sampler: &[usize],
        texture_image: &[usize],
        scene: &mut Scene,
    ) -> Result<usize> {
        for m in doc.materials() {
            let mat = self.material(&m, texture_sampler, texture_image)?;
            scene.materials.push(mat);
        }
        let default_material = scene.materials.len();
        scene.materials.push(Material {
            name: "default".into(),
            base_color: Vec4::ONE,
            roughness: 1.0,
            ..Default::default()
        });
        Ok(default_material)
    }

    fn texture_ref(
        &self,
        what: &str,
        texture: gltf::Texture,
        tex_coord: u32,
        transform: (UvTransform, Option<u32>),
        samplers: &[usize],
    ) -> Result<TextureRef> {
        let (transform, override_set) = transform;
        Ok(TextureRef {
            image: texture.source().index(),
            sampler: *samplers
                .get(texture.index())
                .ok_or_else(|| self.err(format!("{what}: texture {} out of range", texture.index())))?,
            tex_coord: override_set.unwrap_or(tex_coord),
            transform,
        })
    }

    /// A texture reference written as a glTF `textureInfo` object inside an extension (the
    /// engine's own, [`TEXMAP_SURFACE_MAPS`]): `index`, optional `texCoord` (default
    /// `default_set`) and `KHR_texture_transform`.
    fn extension_texture(
        &self,
        what: &str,
        info: &gltf::json::Value,
        default_set: u32,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<TextureRef> {
        let index = info
            .get("index")
            .and_then(|i| i.as_u64())
            .ok_or_else(|| self.err(format!("{what}: texture info without an `index`")))?
            as usize;
        let (&image, &sampler) = images
            .get(index)
            .zip(samplers.get(index))
            .ok_or_else(|| self.err(format!("{what}: texture {index} out of range")))?;
        let (transform, override_set) = uv_transform(
            info.get("extensions")
                .and_then(|e| e.get("KHR_texture_transform")),
        );
        let set = info
            .get("texCoord")
            .and_then(|t| t.as_u64())
            .map_or(default_set, |t| t as u32);
        Ok(TextureRef {
            image,
            sampler,
            tex_coord: override_set.unwrap_or(set),
            transform,
        })
    }

    /// The texture info `key` of a material extension's object `ext`, if present (UV set 0 by
    /// default).
    fn optional_texture(
        &self,
        what: &str,
        ext: &gltf::json::Value,
        key: &str,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<Option<TextureRef>> {
        ext.get(key)
            .map(|info| self.extension_texture(what, info, 0, samplers, images))
            .transpose()
    }

    /// The engine extension's maps and factors on `mat` (see [`TEXMAP_SURFACE_MAPS`]).
    fn surface_maps(
        &self,
        what: &str,
        ext: &gltf::json::Value,
        mat: &mut Material,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<()> {
        let factor = |key: &str| -> Result<Option<f32>> {
            match ext.get(key) {
                None => Ok(None),
                Some(v) => match v.as_f64() {
                    Some(x) if x.is_finite() => Ok(Some(x as f32)),
                    _ => Err(self.err(format!(
                        "{what}: {TEXMAP_SURFACE_MAPS}.{key} must be a finite number"
                    ))),
                },
            }
        };
        if let Some(info) = ext.get("heightTexture") {
            mat.height_texture = Some(self.extension_texture(what, info, 0, samplers, images)?);
        }
        if let Some(info) = ext.get("lightMapTexture") {
            mat.light_map = Some(self.extension_texture(what, info, 1, samplers, images)?);
        }
        if let Some(x) = factor("bumpScale")? {
            mat.bump_scale = x;
        }
        if let Some(x) = factor("heightScale")? {
            mat.height_scale = x;
        }
        if let Some(x) = factor("lightMapScale")? {
            if x < 0.0 {
                return Err(self.err(format!("{what}: {TEXMAP_SURFACE_MAPS}.lightMapScale is negative")));
            }
            mat.light_map_scale = x;
        }
        match ext.get("parallax").and_then(|v| v.as_str()) {
            None => {}
            Some(mode) => {
                use crate::scene::ParallaxMode as P;
                mat.parallax.mode = match mode {
                    "none" => P::None,
                    "offset" => P::Offset,
                    "limited" => P::Limited,
                    "steep" => P::Steep,
                    "pom" => P::Occlusion,
                    "relief" => P::Relief,
                    other => {
                        return Err(self.err(format!(
                        "{what}: {TEXMAP_SURFACE_MAPS}.parallax `{other}`: expected none, offset, limited, \
                             steep, pom or relief"
                    )))
                    }
                };
            }
        }
        for (key, slot, max) in [
            ("parallaxSteps", &mut mat.parallax.steps, 256.0),
            ("binarySteps", &mut mat.parallax.binary_steps, 16.0),
        ] {
            if let Some(x) = factor(key)? {
                if !(0.0..=max).contains(&x) || x.fract() != 0.0 {
                    return Err(self.err(format!(
                        "{what}: {TEXMAP_SURFACE_MAPS}.{key} must be a whole number in 0..={max}"
                    )));
                }
                *slot = x as u32;
            }
        }
        match ext.get("normalSpace").and_then(|v| v.as_str()) {
            None | Some("tangent") => {}
            Some("object") => mat.normal_space = crate::scene::NormalSpace::Object,
            Some(other) => {
                return Err(self.err(format!(
                    "{what}: {TEXMAP_SURFACE_MAPS}.normalSpace `{other}`: expected tangent or object"
                )))
            }
        }
        Ok(())
    }

    /// `KHR_materials_clearcoat` on `mat`: the factors (in [0, 1]) and the three textures.
    fn clearcoat(
        &self,
        what: &str,
        ext: &gltf::json::Value,
        mat: &mut Material,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<()> {
        let unit = |key: &str, default: f32| -> Result<f32> {
            match ext.get(key) {
                None => Ok(default),
                Some(v) => match v.as_f64() {
                    Some(x) if (0.0..=1.0).contains(&x) => Ok(x as f32),
                    _ => Err(self.err(format!(
                        "{what}: KHR_materials_clearcoat.{key} must be a number in [0, 1]"
                    ))),
                },
            }
        };
        let texture = |key: &str| self.optional_texture(what, ext, key, samplers, images);
        let c = &mut mat.clearcoat;
        c.factor = unit("clearcoatFactor", 0.0)?;
        c.roughness = unit("clearcoatRoughnessFactor", 0.0)?;
        c.texture = texture("clearcoatTexture")?;
        c.roughness_texture = texture("clearcoatRoughnessTexture")?;
        c.normal_texture = texture("clearcoatNormalTexture")?;
        c.normal_scale = match ext.get("clearcoatNormalTexture").and_then(|i| i.get("scale")) {
            None => 1.0,
            Some(v) => match v.as_f64() {
                Some(x) if x.is_finite() => x as f32,
                _ => {
                    return Err(self.err(format!(
                        "{what}: KHR_materials_clearcoat.clearcoatNormalTexture.scale must be a finite number"
                    )))
                }
            },
        };
        Ok(())
    }

    /// `KHR_materials_sheen` on `mat`: the colour and roughness (in [0, 1]) and their textures.
    fn sheen(
        &self,
        what: &str,
        ext: &gltf::json::Value,
        mat: &mut Material,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<()> {
        let bad = |key: &str| self.err(format!("{what}: KHR_materials_sheen.{key} must be in [0, 1]"));
        let unit = |v: &gltf::json::Value| v.as_f64().filter(|x| (0.0..=1.0).contains(x)).map(|x| x as f32);
        let sh = &mut mat.sheen;
        if let Some(v) = ext.get("sheenColorFactor") {
            let c: Option<Vec<f32>> = v.as_array().and_then(|a| a.iter().map(unit).collect());
            match c.as_deref() {
                Some(&[r, g, b]) => sh.color = Vec3::new(r, g, b),
                _ => return Err(bad("sheenColorFactor (three numbers)")),
            }
        }
        if let Some(v) = ext.get("sheenRoughnessFactor") {
            sh.roughness = unit(v).ok_or_else(|| bad("sheenRoughnessFactor"))?;
        }
        let texture = |key: &str| self.optional_texture(what, ext, key, samplers, images);
        sh.color_texture = texture("sheenColorTexture")?;
        sh.roughness_texture = texture("sheenRoughnessTexture")?;
        Ok(())
    }

    fn material(&mut self, m: &gltf::Material, samplers: &[usize], images: &[usize]) -> Result<Material> {
        let what = format!("material {}", m.index().unwrap_or(0));
        let pbr = m.pbr_metallic_roughness();
        let tex = |t: gltf::Texture, set: u32, xf| self.texture_ref(&what, t, set, xf, samplers);
        let base_color_texture = pbr
            .base_color_texture()
            .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
            .transpose()?;
        let normal = m.normal_texture();
        let normal_texture = normal
            .as_ref()
            .map(|n| {
                tex(
                    n.texture(),
                    n.tex_coord(),
                    uv_transform(n.extension_value("KHR_texture_transform")),
                )
            })
            .transpose()?;
        let occ = m.occlusion_texture();
        let occlusion_texture = occ
            .as_ref()
            .map(|o| {
                tex(
                    o.texture(),
                    o.tex_coord(),
                    uv_transform(o.extension_value("KHR_texture_transform")),
                )
            })
            .transpose()?;
        let emissive_texture = m
            .emissive_texture()
            .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
            .transpose()?;
        let mut mat = Material {
            name: m.name().map(str::to_string).unwrap_or(what.clone()),
            base_color: Vec4::from(pbr.base_color_factor()),
            base_color_texture,
            normal_texture,
            normal_scale: normal.as_ref().map(|n| n.scale()).unwrap_or(1.0),
            occlusion_texture,
            occlusion_strength: occ.as_ref().map(|o| o.strength()).unwrap_or(1.0),
            emissive: Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0),
            emissive_texture,
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            metallic_roughness_texture: pbr
                .metallic_roughness_texture()
                .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
                .transpose()?,
            specular_factor: 1.0,
            specular_color: Vec3::ONE,
            alpha_mode: match m.alpha_mode() {
                gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                gltf::material::AlphaMode::Mask => AlphaMode::Mask,
                gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            },
            alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
            double_sided: m.double_sided(),
            checker: 0.0,
            ..Default::default()
        };
        if let Some(s) = m.specular() {
            mat.specular_factor = s.specular_factor();
            mat.specular_color = Vec3::from(s.specular_color_factor());
            mat.specular_texture = s
                .specular_texture()
                .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
                .transpose()?;
            mat.specular_color_texture = s
                .specular_color_texture()
                .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
                .transpose()?;
        }
        // KHR_materials_ior: a number ≥ 1, or 0 (F₀ = 1); default 1.5.
        if let Some(ior) = m.ior() {
            if !(ior == 0.0 || (ior >= 1.0 && ior.is_finite())) {
                return Err(self.err(format!(
                    "{what}: KHR_materials_ior ior {ior} is outside the range the specification allows (≥ 1, or 0)"
                )));
            }
            mat.ior = ior;
        }
        if let Some(ext) = m.extension_value("KHR_materials_clearcoat") {
            self.clearcoat(&what, ext, &mut mat, samplers, images)?;
        }
        if let Some(ext) = m.extension_value("KHR_materials_sheen") {
            self.sheen(&what, ext, &mut mat, samplers, images)?;
        }
        mat.unlit = m.unlit();
        if let Some(ext) = m.extensions() {
            mat.ignored_extensions = ext
                .keys()
                .filter(|k| !SUPPORTED_EXTENSIONS.contains(&k.as_str()))
                .cloned()
                .collect();
        }
        if let Some(ext) = m.extension_value(TEXMAP_SURFACE_MAPS) {
            self.surface_maps(&what, ext, &mut mat, samplers, images)?;
        }
        for t in mat.textures_mut().into_iter().flatten() {
            if t.tex_coord > 1 {
                let set = t.tex_coord;
                t.tex_coord = 0;
                self.warnings.push(format!(
                    "{what}: TEXCOORD_{set} is not supported; using TEXCOORD_0"
                ));
            }
        }
        if !mat.base_color.is_finite() || !mat.emissive.is_finite() {
            return Err(self.err(format!("{what}: non-finite colour factor")));
        }
        // The factors' ranges the specification states (emissive before its strength).
        let unit = |x: f32| (0.0..=1.0).contains(&x);
        let checks = [
            ("metallicFactor", unit(pbr.metallic_factor())),
            ("roughnessFactor", unit(pbr.roughness_factor())),
            (
                "baseColorFactor",
                pbr.base_color_factor().iter().all(|&c| unit(c)),
            ),
            ("emissiveFactor", m.emissive_factor().iter().all(|&c| unit(c))),
            ("alphaCutoff", m.alpha_cutoff().is_none_or(|c| c >= 0.0)),
            (
                "emissiveStrength",
                m.emissive_strength().is_none_or(|s| s >= 0.0 && s.is_finite()),
            ),
        ];
        if let Some((field, _)) = checks.iter().find(|(_, ok)| !ok) {
            return Err(self.err(format!(
                "{what}: {field} is outside the range the specification allows"
            )));
        }
        Ok(mat)
    }
}
