// Constants the shaders and the engine share, defined once: build.rs turns each
// `#define NAME VALUE` (an unsigned integer literal) into `engine::shaders::config::NAME`, a
// `usize` for the MAX_* and *_SLOTS counts and a `u32` for the others; the comment lines just above a define
// become its Rust documentation. Only plain defines belong here (no expressions, no functions).
#ifndef TEXMAP_CONFIG_GLSL
#define TEXMAP_CONFIG_GLSL

// Lights the forward pass shades with (the first ones in scene order).
#define MAX_LIGHTS 8
// Shadowed lights the lighting pass reads (the first shadow-casting lights in scene order).
#define MAX_SHADOWED 4
// Cascades of one directional light's shadow map (its layers; engine/view/cascades.rs).
#define MAX_CASCADES 8

// Lights whose values the vertex stage passes to the fragment stage as flat varyings
// (include/draw_values.glsl); the others are read from the uniform block.
#define DRAW_VALUE_LIGHTS 2
// Shadow slots whose map coordinates come from the vertex stage (include/shadow.glsl).
#define VERTEX_SHADOW_SLOTS 2
// The material's value vectors the vertex stage passes to a fragment stage with the textured
// interface (include/draw_values.glsl).
#define MATERIAL_VALUES 7
// The leading ones of them the untextured interface reads: its features (the alpha test and
// blend) read nothing after `params`.
#define MATERIAL_VALUES_UNTEXTURED 5

// Light kind in `Light.position.w`: directional.
#define LIGHT_DIRECTIONAL 0
// Light kind in `Light.position.w`: point.
#define LIGHT_POINT 1
// Light kind in `Light.position.w`: spot.
#define LIGHT_SPOT 2

// Material texture slot (and UV-set index in `Material.tex_coords`): base colour.
#define TEX_BASE 0
// Material texture slot: normal map.
#define TEX_NORMAL 1
// Material texture slot: occlusion.
#define TEX_OCCLUSION 2
// Material texture slot: emissive.
#define TEX_EMISSIVE 3
// Material texture slot: glTF metallic-roughness (G roughness, B metalness).
#define TEX_METAL_ROUGH 4
// Material texture slot: KHR_materials_specular strength (A).
#define TEX_SPECULAR 5
// Material texture slot: KHR_materials_specular colour (RGB, sRGB).
#define TEX_SPECULAR_COLOR 6
// Material texture slot: height field (R, linear, 8 or 16 bits).
#define TEX_HEIGHT 7
// Material texture slot: light map (RGB irradiance, linear, times the material's scale).
#define TEX_LIGHT_MAP 8
// Material texture slot: KHR_materials_clearcoat `clearcoatTexture` (R scales the factor).
#define TEX_CLEARCOAT 9
// Material texture slot: KHR_materials_clearcoat `clearcoatRoughnessTexture` (G scales the
// roughness).
#define TEX_CLEARCOAT_ROUGHNESS 10
// Material texture slot: KHR_materials_clearcoat `clearcoatNormalTexture` (tangent space).
#define TEX_CLEARCOAT_NORMAL 11
// Material texture slot: KHR_materials_sheen `sheenColorTexture` (RGB, sRGB).
#define TEX_SHEEN_COLOR 12
// Material texture slot: KHR_materials_sheen `sheenRoughnessTexture` (A).
#define TEX_SHEEN_ROUGHNESS 13
// Number of material texture slots.
#define TEX_SLOTS 14

// Shadow filter (specialisation constant FILTER): one nearest tap.
#define FILTER_NEAREST 0
// Shadow filter: the hardware 2x2 comparison.
#define FILTER_HARDWARE 1
// Shadow filter: N x N percentage-closer filtering.
#define FILTER_PCF 2
// Shadow filter: a rotated Poisson disk.
#define FILTER_POISSON 3
// Shadow filter: percentage-closer soft shadows.
#define FILTER_PCSS 4

// Shadow bias mode (specialisation constant BIAS): none.
#define BIAS_NONE 0
// Shadow bias mode: the rasteriser's depth bias (set per draw).
#define BIAS_HARDWARE 1
// Shadow bias mode: the receiver moved along its normal by a number of shadow texels.
#define BIAS_NORMAL_OFFSET 2
// Shadow bias mode: derived from texel footprint, slope and filter radius.
#define BIAS_AUTO 3

// Material feature bits (specialisation constant MATERIAL_FEATURES of the lighting pass): one
// include under shaders/include/material/ each, switched on per material from the scene
// (engine/passes/material.rs), so a material pays only for the features it uses.
// Feature bit: the base-colour texture multiplies the base colour.
#define FEATURE_BASE_COLOR_MAP 0
// Feature bit: the procedural checker of the embedded scenes darkens every other cell.
#define FEATURE_CHECKER 1
// Feature bit: alpha test (glTF MASK): fragments below the cutoff are discarded.
#define FEATURE_ALPHA_TEST 2
// Feature bit: blended output (glTF BLEND): the fragment keeps its alpha.
#define FEATURE_ALPHA_BLEND 3
// Feature bit: tangent-space normal map.
#define FEATURE_NORMAL_MAP 4
// Feature bit: ambient-occlusion texture (R).
#define FEATURE_OCCLUSION_MAP 5
// Feature bit: emissive texture.
#define FEATURE_EMISSIVE_MAP 6
// Feature bit: glTF metallic-roughness texture.
#define FEATURE_METAL_ROUGH_MAP 7
// Feature bit: KHR_materials_specular strength texture.
#define FEATURE_SPECULAR_MAP 8
// Feature bit: KHR_materials_specular colour texture.
#define FEATURE_SPECULAR_COLOR_MAP 9
// Feature bit: bump mapping from the height field (Blinn 1978).
#define FEATURE_BUMP_MAP 10
// Feature bit: the normal map holds object-space normals (with FEATURE_NORMAL_MAP).
#define FEATURE_OBJECT_NORMALS 11
// Feature bit: a light map supplies the baked lights' diffuse irradiance.
#define FEATURE_LIGHT_MAP 12

// Material feature field (bits 13..15 of MATERIAL_FEATURES): the parallax mode, 0 none.
#define FEATURE_PARALLAX_SHIFT 13
// Parallax mode: offset parallax (Kaneko et al. 2001).
#define PARALLAX_OFFSET 1
// Parallax mode: offset limiting (Welsh 2004).
#define PARALLAX_LIMITED 2
// Parallax mode: steep parallax, no refinement.
#define PARALLAX_STEEP 3
// Parallax mode: parallax occlusion mapping, secant refinement (Tatarchuk 2006).
#define PARALLAX_POM 4
// Parallax mode: relief mapping, binary refinement (Policarpo et al. 2005).
#define PARALLAX_RELIEF 5
// Feature bit: fragments whose parallax-shifted coordinates leave [0, 1]^2 are discarded.
#define FEATURE_PARALLAX_CLIP 16
// Feature bit: the height field shadows itself for the first light (a march toward it).
#define FEATURE_PARALLAX_SHADOWS 17
// Feature bit: with FEATURE_PARALLAX_SHADOWS, soft instead of hard self-shadows.
#define FEATURE_PARALLAX_SOFT 18
// Feature bit (set by the lighting pass, not the material: multisampled frames with alpha to
// coverage on): an alpha-tested material's alpha, sharpened to the pixel's footprint, becomes
// its sample coverage instead of a discard.
#define FEATURE_ALPHA_TO_COVERAGE 19
// Feature bit (set by the lighting pass: specular anti-aliasing on): the roughness is widened
// by the shading normal's screen-space variance.
#define FEATURE_SPECULAR_AA 20
// Feature bit: KHR_materials_unlit, the lit view shows the base colour alone.
#define FEATURE_UNLIT 21
// Feature bit: KHR_materials_clearcoat, a second GGX specular layer over the material.
#define FEATURE_CLEARCOAT 22
// Feature bit: the clearcoat texture (R) scales the clearcoat factor.
#define FEATURE_CLEARCOAT_MAP 23
// Feature bit: the clearcoat roughness texture (G) scales the clearcoat roughness.
#define FEATURE_CLEARCOAT_ROUGHNESS_MAP 24
// Feature bit: the clearcoat layer's own tangent-space normal map.
#define FEATURE_CLEARCOAT_NORMAL_MAP 25
// Feature bit (with a texture whose coordinates the fragment stage computes, TEX_CLEARCOAT on):
// every such texture reads TEXCOORD_0 untransformed, so the stage reads no UV set or transform
// from the material block (on lavapipe a per-lane read: a third of a coated, textured surface's
// cost).
#define FEATURE_FRAGMENT_UV0 26
// Feature bit: KHR_materials_sheen, the Charlie sheen lobe over the material, which is scaled
// by the lobe's albedo.
#define FEATURE_SHEEN 27
// Feature bit: the sheen colour texture (RGB) scales the sheen colour.
#define FEATURE_SHEEN_COLOR_MAP 28
// Feature bit: the sheen roughness texture (A) scales the sheen roughness.
#define FEATURE_SHEEN_ROUGHNESS_MAP 29

// Bump-mapping difference scheme (Material.params3.y): forward texel differences.
#define BUMP_FORWARD 0
// Bump-mapping difference scheme: central texel differences.
#define BUMP_CENTRAL 1
// Bump-mapping difference scheme: screen-space derivatives.
#define BUMP_SCREEN 2

#endif
