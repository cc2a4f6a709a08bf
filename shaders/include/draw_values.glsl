// The values a scene fragment shader reads in every pixel that are the same for the whole draw:
// the draw's material, the camera position, the ambient light, the exposure and the first
// lights. Either read from the uniform blocks and push constants where they live, or, with the
// fragment stage's DRAW_VALUES_IN_VARYINGS = 1, read once per vertex by forward.vert and passed
// as flat varyings (engine/passes/forward.rs `DrawValues`).
//
// Why: the workaround table's FragmentUniformsPerLane (docs/drivers.md). The values are
// bit-identical either way: flat interpolation passes the provoking vertex's value through.
//
// Locations (at most; the arrays are sized per pipeline by specialisation constants, below, to
// what it passes, but never below four material vectors, one light and one shadow slot; engine/
// passes/forward.rs `StageInterface`): 0-9 are forward.vert's interpolated outputs;
// 10-16 the material, 17-18 the frame, 19-24 the first DRAW_VALUE_LIGHTS lights (position,
// colour, direction; lights beyond those are read from the uniform block), 25 their inner cones
// (params.x); 26-30 the shadow slots' map coordinates (include/shadow.glsl). The validation
// layer counts gl_Position (and gl_Layer) against maxVertexOutputComponents (128 on lavapipe) as
// well: 123 of them are used at the most.
#ifndef TEXMAP_DRAW_VALUES_GLSL
#define TEXMAP_DRAW_VALUES_GLSL

#include "config.glsl"

// The material's per-draw factors a fragment reads (the texture-coordinate fields of Material
// are applied per vertex and are not here).
struct MaterialValues {
    vec4 base_color;
    vec4 emissive;
    vec4 specular;
    vec4 params;
    vec4 params2;
    vec4 params3;
    vec4 params4;
};

// Both stages define, before including this file: DRAW_MATERIAL (the Material uniform block
// member), DRAW_FRAME (the FrameUniforms member) and DRAW_EXPOSURE (the exposure push constant);
// the vertex stage also DRAW_VALUES_VERTEX.
#ifdef DRAW_VALUES_VERTEX
// What the pipeline's fragment stage reads (engine/passes/forward.rs sets them with its own):
// whether it reads the values here at all, and how many lights (up to DRAW_VALUE_LIGHTS). Unread
// outputs are not written: lavapipe keeps and copies every vertex output, read or not.
layout(constant_id = 0) const int DRAW_VALUES_WRITTEN = 1;
layout(constant_id = 1) const int DRAW_VALUE_LIGHTS_WRITTEN = DRAW_VALUE_LIGHTS;
// The lights' outputs are sized by it (one light's at least: an array cannot be empty), as the
// fragment stage's inputs are by DRAW_VALUE_LIGHTS_READ, the same number.
const int DRAW_VALUE_LIGHT_SLOTS = DRAW_VALUE_LIGHTS_WRITTEN > 0 ? DRAW_VALUE_LIGHTS_WRITTEN : 1;
// How many of the material's value vectors the fragment stage reads (its
// DRAW_MATERIAL_VALUES_READ, 4 to MATERIAL_VALUES): the outputs are sized by it.
layout(constant_id = 3) const int DRAW_MATERIAL_VALUES_WRITTEN = MATERIAL_VALUES;
layout(location = 10) flat out vec4 h_material[DRAW_MATERIAL_VALUES_WRITTEN];
layout(location = 17) flat out vec4 h_frame[2];  // camera position; ambient (rgb), exposure (w)
layout(location = 19) flat out vec4 h_lights[3 * DRAW_VALUE_LIGHT_SLOTS];
layout(location = 25) flat out vec2 h_light_cones;

void write_draw_values() {
    if (DRAW_VALUES_WRITTEN == 0) {
        return;
    }
    // In the order the fragment stage's draw_material_values() unpacks (the four every material
    // reads first); at least four are passed. (A `const int` alias of the constant would take
    // over its name in glslang's SPIR-V, and the reflection would lose it.)
#define N_VALUES DRAW_MATERIAL_VALUES_WRITTEN
    h_material[0] = DRAW_MATERIAL.base_color;
    h_material[1] = DRAW_MATERIAL.emissive;
    h_material[2] = DRAW_MATERIAL.specular;
    h_material[3] = DRAW_MATERIAL.params2;
    h_material[min(4, N_VALUES - 1)] = N_VALUES > 4 ? DRAW_MATERIAL.params : h_material[min(4, N_VALUES - 1)];
    h_material[min(5, N_VALUES - 1)] = N_VALUES > 5 ? DRAW_MATERIAL.params3 : h_material[min(5, N_VALUES - 1)];
    h_material[min(6, N_VALUES - 1)] = N_VALUES > 6 ? DRAW_MATERIAL.params4 : h_material[min(6, N_VALUES - 1)];
#undef N_VALUES
    h_frame = vec4[2](DRAW_FRAME.camera_pos, vec4(DRAW_FRAME.ambient.rgb, DRAW_EXPOSURE));
    for (int i = 0; i < min(DRAW_VALUE_LIGHTS_WRITTEN, DRAW_VALUE_LIGHT_SLOTS); ++i) {
        h_lights[3 * i] = DRAW_FRAME.lights[i].position;
        h_lights[3 * i + 1] = DRAW_FRAME.lights[i].color;
        h_lights[3 * i + 2] = DRAW_FRAME.lights[i].direction;
        h_light_cones[i] = DRAW_FRAME.lights[i].params.x;
    }
}
#else
layout(constant_id = 19) const int DRAW_VALUES_IN_VARYINGS = 0;
// How many lights' values the vertex stage passes (its DRAW_VALUE_LIGHTS_WRITTEN, at most
// DRAW_VALUE_LIGHTS): the inputs are sized by it, so a one-light pipeline declares one light's.
layout(constant_id = 20) const int DRAW_VALUE_LIGHTS_READ = DRAW_VALUE_LIGHTS;
const int DRAW_VALUE_LIGHT_SLOTS = DRAW_VALUE_LIGHTS_READ > 0 ? DRAW_VALUE_LIGHTS_READ : 1;
// How many of the material's value vectors the vertex stage passes, in this order: base colour,
// emissive, specular, params2 (the four every material reads), params, params3, params4. Five
// for the untextured interface (its features read nothing after params: config.glsl
// MATERIAL_VALUES_UNTEXTURED), seven for the textured one; a vector not passed reads zero.
layout(constant_id = 22) const int DRAW_MATERIAL_VALUES_READ = MATERIAL_VALUES;
layout(location = 10) flat in vec4 h_material[DRAW_MATERIAL_VALUES_READ];
layout(location = 17) flat in vec4 h_frame[2];
layout(location = 19) flat in vec4 h_lights[3 * DRAW_VALUE_LIGHT_SLOTS];
layout(location = 25) flat in vec2 h_light_cones;

MaterialValues draw_material_values() {
    if (DRAW_VALUES_IN_VARYINGS != 0) {
#define N_VALUES DRAW_MATERIAL_VALUES_READ
        return MaterialValues(h_material[0], h_material[1], h_material[2],
                              N_VALUES > 4 ? h_material[min(4, N_VALUES - 1)] : vec4(0.0), h_material[3],
                              N_VALUES > 5 ? h_material[min(5, N_VALUES - 1)] : vec4(0.0),
                              N_VALUES > 6 ? h_material[min(6, N_VALUES - 1)] : vec4(0.0));
#undef N_VALUES
    }
    return MaterialValues(DRAW_MATERIAL.base_color, DRAW_MATERIAL.emissive, DRAW_MATERIAL.specular,
                          DRAW_MATERIAL.params, DRAW_MATERIAL.params2, DRAW_MATERIAL.params3,
                          DRAW_MATERIAL.params4);
}

vec3 draw_camera_pos() {
    return DRAW_VALUES_IN_VARYINGS != 0 ? h_frame[0].xyz : DRAW_FRAME.camera_pos.xyz;
}

vec3 draw_ambient() {
    return DRAW_VALUES_IN_VARYINGS != 0 ? h_frame[1].rgb : DRAW_FRAME.ambient.rgb;
}

float draw_exposure() {
    return DRAW_VALUES_IN_VARYINGS != 0 ? h_frame[1].w : DRAW_EXPOSURE;
}

// Sorted light i (a constant after the light loops unroll, so the choice folds).
Light draw_light(int i) {
    if (DRAW_VALUES_IN_VARYINGS != 0 && i < DRAW_VALUE_LIGHTS_READ) {
        // Of `params` only x (the inner cone) is read. (j = i here; clamped so that the side
        // not taken indexes in bounds too.)
        int j = min(i, DRAW_VALUE_LIGHT_SLOTS - 1);
        return Light(h_lights[3 * j], h_lights[3 * j + 1], h_lights[3 * j + 2], vec4(h_light_cones[j], 0.0, 0.0, 0.0));
    }
    return DRAW_FRAME.lights[i];
}
#endif

#endif
