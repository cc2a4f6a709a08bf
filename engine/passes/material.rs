//! The material stage of the lighting pass: surface techniques are *features*, each one GLSL
//! include under `shaders/include/material/` and one entry in [`FEATURES`]. A material's
//! feature set ([`features_of`]) becomes the lighting pipeline's `MATERIAL_FEATURES`
//! specialisation constant, so the shader's feature branches fold when the pipeline is created:
//! a material without a normal map runs no normal-map code and fetches no normal texture, and
//! the context's pipeline cache holds one lighting pipeline per feature set the scene uses.
//!
//! Adding a feature (a light map, a specular map, bump or parallax mapping):
//! 1. `shaders/include/config.glsl`: a bit `FEATURE_<NAME>` (generated into
//!    [`crate::shaders::config`]).
//! 2. `shaders/include/material/<name>.glsl`: `void feature_<name>(inout Surface s)`, included
//!    and called under `HAS_FEATURE(FEATURE_<NAME>)` in `shaders/include/material.glsl` (in
//!    the stage it belongs to: colour and coverage, or shading inputs).
//! 3. One entry in [`FEATURES`]: its bit and which materials use it.
//! 4. One test: the feature's output against its ground truth, and a material without it
//!    unchanged (the forward golden and the plan snapshots pin the rest).
//!
//! Invariant: a feature's bit is set exactly when the material needs it; the shader must give
//! the same result for a feature that is off as for the neutral input it replaces.
#![forbid(unsafe_code)]

use crate::scene::{AlphaMode, Material, NormalSpace, ParallaxMode, ParallaxShadows};
use crate::shaders::config;

/// One material feature: a bit of `MATERIAL_FEATURES` and the materials that use it.
#[derive(Debug, Clone, Copy)]
pub struct Feature {
    /// Name (the include's file stem).
    pub name: &'static str,
    /// Bit index in `MATERIAL_FEATURES` (from `config.glsl`).
    pub bit: u32,
    /// Whether `material` needs the feature.
    pub used_by: fn(&Material) -> bool,
    /// Whether the feature reads the texture coordinates or the tangent (`v_uv`, `v_tex01` ..
    /// `v_tex8`, `v_tangent`): pipelines whose feature set has one draw with the lighting
    /// shaders' `textured` variants, the others with an interface of world position, normal and
    /// vertex colour alone ([`textured`]).
    pub textured: bool,
}

/// Every material feature, in the order the shader applies them.
pub const FEATURES: &[Feature] = &[
    Feature {
        name: "base_color_map",
        bit: config::FEATURE_BASE_COLOR_MAP,
        used_by: |m| m.base_color_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "checker",
        bit: config::FEATURE_CHECKER,
        used_by: |m| m.checker > 0.0,
        textured: true,
    },
    Feature {
        name: "alpha_test",
        bit: config::FEATURE_ALPHA_TEST,
        used_by: |m| m.alpha_mode == AlphaMode::Mask,
        textured: false,
    },
    Feature {
        name: "alpha_blend",
        bit: config::FEATURE_ALPHA_BLEND,
        used_by: |m| m.alpha_mode == AlphaMode::Blend,
        textured: false,
    },
    Feature {
        name: "normal_map",
        bit: config::FEATURE_NORMAL_MAP,
        used_by: |m| m.normal_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "occlusion_map",
        bit: config::FEATURE_OCCLUSION_MAP,
        used_by: |m| m.occlusion_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "emissive_map",
        bit: config::FEATURE_EMISSIVE_MAP,
        used_by: |m| m.emissive_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "metal_rough_map",
        bit: config::FEATURE_METAL_ROUGH_MAP,
        used_by: |m| m.metallic_roughness_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "specular_map",
        bit: config::FEATURE_SPECULAR_MAP,
        used_by: |m| m.specular_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "specular_color_map",
        bit: config::FEATURE_SPECULAR_COLOR_MAP,
        used_by: |m| m.specular_color_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "bump_map",
        bit: config::FEATURE_BUMP_MAP,
        used_by: |m| m.height_texture.is_some() && m.bump_scale != 0.0,
        textured: true,
    },
    Feature {
        name: "object_normals",
        bit: config::FEATURE_OBJECT_NORMALS,
        used_by: |m| m.normal_texture.is_some() && m.normal_space == NormalSpace::Object,
        textured: true,
    },
    Feature {
        name: "light_map",
        bit: config::FEATURE_LIGHT_MAP,
        used_by: |m| m.light_map.is_some(),
        textured: true,
    },
    Feature {
        name: "unlit",
        bit: config::FEATURE_UNLIT,
        used_by: |m| m.unlit,
        textured: false,
    },
    Feature {
        name: "clearcoat",
        bit: config::FEATURE_CLEARCOAT,
        used_by: |m| m.clearcoat.is_on(),
        textured: false,
    },
    Feature {
        name: "clearcoat_map",
        bit: config::FEATURE_CLEARCOAT_MAP,
        used_by: |m| m.clearcoat.is_on() && m.clearcoat.texture.is_some(),
        textured: true,
    },
    Feature {
        name: "clearcoat_roughness_map",
        bit: config::FEATURE_CLEARCOAT_ROUGHNESS_MAP,
        used_by: |m| m.clearcoat.is_on() && m.clearcoat.roughness_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "clearcoat_normal_map",
        bit: config::FEATURE_CLEARCOAT_NORMAL_MAP,
        used_by: |m| m.clearcoat.is_on() && m.clearcoat.normal_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "sheen",
        bit: config::FEATURE_SHEEN,
        used_by: |m| m.sheen.is_on(),
        textured: false,
    },
    Feature {
        name: "sheen_color_map",
        bit: config::FEATURE_SHEEN_COLOR_MAP,
        used_by: |m| m.sheen.is_on() && m.sheen.color_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "sheen_roughness_map",
        bit: config::FEATURE_SHEEN_ROUGHNESS_MAP,
        used_by: |m| m.sheen.is_on() && m.sheen.roughness_texture.is_some(),
        textured: true,
    },
    Feature {
        name: "fragment_uv0",
        bit: config::FEATURE_FRAGMENT_UV0,
        used_by: fragment_uv0,
        textured: true,
    },
    Feature {
        name: "parallax_clip",
        bit: config::FEATURE_PARALLAX_CLIP,
        used_by: |m| parallax_mode(m) != 0 && m.parallax.clip,
        textured: true,
    },
    Feature {
        name: "parallax_shadows",
        bit: config::FEATURE_PARALLAX_SHADOWS,
        used_by: |m| parallax_mode(m) != 0 && m.parallax.shadows != ParallaxShadows::Off,
        textured: true,
    },
    Feature {
        name: "parallax_soft",
        bit: config::FEATURE_PARALLAX_SOFT,
        used_by: |m| parallax_mode(m) != 0 && m.parallax.shadows == ParallaxShadows::Soft,
        textured: true,
    },
];

/// Whether `m` samples a texture whose coordinates the fragment stage computes (the slots from
/// `TEX_CLEARCOAT` on: the vertex stage's outputs are full) and every such texture reads
/// TEXCOORD_0 untransformed ([`config::FEATURE_FRAGMENT_UV0`]).
fn fragment_uv0(m: &Material) -> bool {
    let (c, sh) = (&m.clearcoat, &m.sheen);
    let coat = [&c.texture, &c.roughness_texture, &c.normal_texture]
        .into_iter()
        .filter(|_| c.is_on());
    let sheen = [&sh.color_texture, &sh.roughness_texture]
        .into_iter()
        .filter(|_| sh.is_on());
    let sampled: Vec<&crate::scene::TextureRef> = coat.chain(sheen).flatten().collect();
    !sampled.is_empty()
        && sampled
            .iter()
            .all(|t| t.tex_coord == 0 && t.transform == crate::scene::UvTransform::default())
}

/// A feature the lighting pass sets from its anti-aliasing settings and the material (one
/// include and one bit, as a [`Feature`]).
#[derive(Debug, Clone, Copy)]
pub struct PassFeature {
    /// Name (the include's file stem).
    pub name: &'static str,
    /// Bit index in `MATERIAL_FEATURES`.
    pub bit: u32,
    /// Whether a draw of `material` under `aa` uses it.
    pub used_by: fn(&Material, &crate::view::Antialiasing) -> bool,
}

/// The features of the anti-aliasing settings, in shader order. Neither reads texture
/// coordinates.
pub const PASS_FEATURES: &[PassFeature] = &[
    PassFeature {
        name: "alpha_to_coverage",
        bit: config::FEATURE_ALPHA_TO_COVERAGE,
        used_by: |m, aa| m.alpha_mode == AlphaMode::Mask && aa.coverage(),
    },
    PassFeature {
        name: "specular_aa",
        bit: config::FEATURE_SPECULAR_AA,
        used_by: |_, aa| aa.specular_aa,
    },
];

/// The feature set of `material` drawn by a lighting pass with anti-aliasing `aa`:
/// [`features_of`] and the [`PASS_FEATURES`] it uses.
pub fn features_with(material: &Material, aa: &crate::view::Antialiasing) -> u32 {
    PASS_FEATURES
        .iter()
        .filter(|f| (f.used_by)(material, aa))
        .fold(features_of(material), |mask, f| mask | 1 << f.bit)
}

/// The parallax family's mode field (`PARALLAX_*`, bits `FEATURE_PARALLAX_SHIFT`.. of
/// `MATERIAL_FEATURES`): 0 unless the material has a height field, a depth and a mode.
pub fn parallax_mode(m: &Material) -> u32 {
    if m.height_texture.is_none() || m.height_scale <= 0.0 {
        return 0;
    }
    match m.parallax.mode {
        ParallaxMode::None => 0,
        ParallaxMode::Offset => config::PARALLAX_OFFSET,
        ParallaxMode::Limited => config::PARALLAX_LIMITED,
        ParallaxMode::Steep => config::PARALLAX_STEEP,
        ParallaxMode::Occlusion => config::PARALLAX_POM,
        ParallaxMode::Relief => config::PARALLAX_RELIEF,
    }
}

/// The bits of the parallax mode field.
const PARALLAX_FIELD: u32 = 7 << config::FEATURE_PARALLAX_SHIFT;

/// The feature set of `material`: the `MATERIAL_FEATURES` value of its lighting pipeline.
pub fn features_of(material: &Material) -> u32 {
    FEATURES.iter().filter(|f| (f.used_by)(material)).fold(
        parallax_mode(material) << config::FEATURE_PARALLAX_SHIFT,
        |mask, f| mask | 1 << f.bit,
    )
}

/// Whether a pipeline with feature set `mask` reads texture coordinates or tangents (a parallax
/// mode or a [`Feature::textured`] feature): the lighting pass then draws with the `textured`
/// variants of its shaders.
pub fn textured(mask: u32) -> bool {
    mask & PARALLAX_FIELD != 0 || FEATURES.iter().any(|f| f.textured && mask & (1 << f.bit) != 0)
}

/// The names of the features in `mask`, in shader order (plans, logs, tests).
pub fn feature_names(mask: u32) -> Vec<&'static str> {
    let parallax = match (mask & PARALLAX_FIELD) >> config::FEATURE_PARALLAX_SHIFT {
        0 => None,
        config::PARALLAX_OFFSET => Some("parallax_offset"),
        config::PARALLAX_LIMITED => Some("parallax_limited"),
        config::PARALLAX_STEEP => Some("parallax_steep"),
        config::PARALLAX_POM => Some("parallax_occlusion"),
        _ => Some("parallax_relief"),
    };
    parallax
        .into_iter()
        .chain(
            FEATURES
                .iter()
                .map(|f| (f.bit, f.name))
                .chain(PASS_FEATURES.iter().map(|f| (f.bit, f.name)))
                .filter(|(bit, _)| mask & (1 << bit) != 0)
                .map(|(_, name)| name),
        )
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::TextureRef;

    #[test]
    fn bits_are_distinct_and_fit_the_constant() {
        let mut seen = 0u32;
        let all = FEATURES
            .iter()
            .map(|f| (f.name, f.bit))
            .chain(PASS_FEATURES.iter().map(|f| (f.name, f.bit)));
        for (name, bit) in all {
            let f = Feature {
                name,
                bit,
                used_by: |_| false,
                textured: false,
            };
            assert!(
                f.bit < 31,
                "{}: bit {} does not fit a positive int",
                f.name,
                f.bit
            );
            assert_eq!(seen & (1 << f.bit), 0, "{}: bit {} used twice", f.name, f.bit);
            assert_eq!(
                PARALLAX_FIELD & (1 << f.bit),
                0,
                "{}: bit {} inside the parallax field",
                f.name,
                f.bit
            );
            seen |= 1 << f.bit;
        }
    }

    #[test]
    fn a_material_pays_only_for_what_it_uses() {
        let plain = Material::default();
        assert_eq!(features_of(&plain), 0, "{:?}", feature_names(features_of(&plain)));
        let tex = TextureRef {
            image: 0,
            sampler: 0,
            tex_coord: 0,
            transform: Default::default(),
        };
        let normal_mapped = Material {
            normal_texture: Some(tex),
            ..Default::default()
        };
        assert_eq!(feature_names(features_of(&normal_mapped)), ["normal_map"]);
        let masked_textured = Material {
            base_color_texture: Some(tex),
            alpha_mode: AlphaMode::Mask,
            ..Default::default()
        };
        assert_eq!(
            feature_names(features_of(&masked_textured)),
            ["base_color_map", "alpha_test"]
        );
        // Only the texture readers pay for texture coordinates.
        assert!(!textured(features_of(&plain)));
        assert!(textured(features_of(&normal_mapped)));
        assert!(textured(features_of(&masked_textured)));
        let masked = Material {
            alpha_mode: AlphaMode::Mask,
            ..Default::default()
        };
        assert!(!textured(features_of(&masked)));
        assert!(textured(config::PARALLAX_POM << config::FEATURE_PARALLAX_SHIFT));
    }

    #[test]
    fn clear_coats_pay_for_their_maps_and_coordinates() {
        let tex = TextureRef {
            image: 0,
            sampler: 0,
            tex_coord: 0,
            transform: Default::default(),
        };
        let mut coated = Material::default();
        coated.clearcoat.factor = 1.0;
        assert_eq!(feature_names(features_of(&coated)), ["clearcoat"]);
        assert!(!textured(features_of(&coated)));
        // A map on TEXCOORD_0 untransformed: no reads of the UV set or transform per fragment.
        coated.clearcoat.texture = Some(tex);
        assert_eq!(
            feature_names(features_of(&coated)),
            ["clearcoat", "clearcoat_map", "fragment_uv0"]
        );
        assert!(textured(features_of(&coated)));
        // A transformed (or second-set) coat map takes them from the material block.
        coated.clearcoat.normal_texture = Some(TextureRef {
            transform: crate::scene::UvTransform {
                scale: [2.0, 2.0],
                ..Default::default()
            },
            ..tex
        });
        assert_eq!(
            feature_names(features_of(&coated)),
            ["clearcoat", "clearcoat_map", "clearcoat_normal_map"]
        );
        // Without a coat its maps are not sampled.
        coated.clearcoat.factor = 0.0;
        assert_eq!(features_of(&coated), 0);
        // A sheen with its colour map on TEXCOORD_0.
        let mut velvet = Material::default();
        velvet.sheen.color = glam::Vec3::splat(0.5);
        assert_eq!(feature_names(features_of(&velvet)), ["sheen"]);
        velvet.sheen.color_texture = Some(tex);
        assert_eq!(
            feature_names(features_of(&velvet)),
            ["sheen", "sheen_color_map", "fragment_uv0"]
        );
    }

    #[test]
    fn anti_aliasing_features_follow_the_settings() {
        use crate::view::Antialiasing;
        let masked = Material {
            alpha_mode: AlphaMode::Mask,
            ..Default::default()
        };
        let plain = Material::default();
        let one = Antialiasing::default();
        let four = Antialiasing {
            msaa: 4,
            ..Default::default()
        };
        // Alpha to coverage needs samples and an alpha-tested material.
        assert_eq!(feature_names(features_with(&masked, &one)), ["alpha_test"]);
        assert_eq!(
            feature_names(features_with(&masked, &four)),
            ["alpha_test", "alpha_to_coverage"]
        );
        assert_eq!(features_with(&plain, &four), 0);
        let off = Antialiasing {
            alpha_to_coverage: false,
            ..four
        };
        assert_eq!(feature_names(features_with(&masked, &off)), ["alpha_test"]);
        let specular = Antialiasing {
            specular_aa: true,
            ..one
        };
        assert_eq!(feature_names(features_with(&plain, &specular)), ["specular_aa"]);
        assert!(!textured(features_with(&plain, &specular)));
    }
}
