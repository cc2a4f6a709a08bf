#version 460
// Linear blend skinning on the GPU (engine/passes/skinning.rs): each vertex of a skinned mesh,
// from its rest copy, through the weighted sum of its joints' matrices (world(joint) x inverse
// bind, up to eight influences, weights summing to 1), written in place into the scene's vertex
// buffer that every later draw of the frame reads (shadow maps, probe captures, lighting). The
// normal goes through the inverse transpose of the blended matrix, the tangent through the
// matrix itself; texture coordinates and colour are copied. The CPU truth is
// engine/reference/skinning.rs.
layout(local_size_x = 64) in;

// engine/scene/mod.rs Vertex: position 3, normal 3, uv0 2, uv1 2, tangent 4, colour 4 floats.
const uint VERTEX_FLOATS = 18u;

struct Influence {
    uvec4 joints0;
    uvec4 joints1;
    vec4 weights0;
    vec4 weights1;
};

layout(std430, set = 0, binding = 0) readonly buffer Rest { float rest[]; };
layout(std430, set = 0, binding = 1) readonly buffer Influences { Influence influences[]; };
layout(std430, set = 0, binding = 2) readonly buffer Palette { mat4 joints[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Vertices { float vertices[]; };

layout(push_constant) uniform Push {
    uint first;    // the mesh's first vertex in Rest and Influences
    uint dst;      // its first vertex in the scene's vertex buffer
    uint count;    // its vertex count
    uint palette;  // its skin's first joint matrix in Palette
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    Influence f = influences[pc.first + i];
    mat4 m = mat4(0.0);
    for (int k = 0; k < 4; k++) {
        m += f.weights0[k] * joints[pc.palette + f.joints0[k]];
        m += f.weights1[k] * joints[pc.palette + f.joints1[k]];
    }
    uint s = (pc.first + i) * VERTEX_FLOATS;
    uint d = (pc.dst + i) * VERTEX_FLOATS;
    vec3 p = vec3(rest[s], rest[s + 1u], rest[s + 2u]);
    vec3 n = vec3(rest[s + 3u], rest[s + 4u], rest[s + 5u]);
    vec4 t = vec4(rest[s + 10u], rest[s + 11u], rest[s + 12u], rest[s + 13u]);
    mat3 m3 = mat3(m);
    vec3 sp = (m * vec4(p, 1.0)).xyz;
    // The cofactor matrix, det(M) times the inverse transpose, is defined for a singular M too
    // (a joint scaled to zero on one axis); its sign follows det(M) so mirrored joints keep
    // the normal's side.
    mat3 cof = mat3(cross(m3[1], m3[2]), cross(m3[2], m3[0]), cross(m3[0], m3[1]));
    vec3 sn = (determinant(m3) < 0.0 ? -1.0 : 1.0) * (cof * n);
    vec3 st = m3 * t.xyz;
    sn = dot(sn, sn) > 1e-20 ? normalize(sn) : n;
    st = dot(st, st) > 1e-20 ? normalize(st) : t.xyz;
    vertices[d] = sp.x;
    vertices[d + 1u] = sp.y;
    vertices[d + 2u] = sp.z;
    vertices[d + 3u] = sn.x;
    vertices[d + 4u] = sn.y;
    vertices[d + 5u] = sn.z;
    for (uint k = 6u; k < 10u; k++) {
        vertices[d + k] = rest[s + k];
    }
    vertices[d + 10u] = st.x;
    vertices[d + 11u] = st.y;
    vertices[d + 12u] = st.z;
    vertices[d + 13u] = t.w;
    for (uint k = 14u; k < VERTEX_FLOATS; k++) {
        vertices[d + k] = rest[s + k];
    }
}
