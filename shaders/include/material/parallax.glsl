// Feature field PARALLAX_MODE (bits FEATURE_PARALLAX_SHIFT.. of MATERIAL_FEATURES): the parallax
// family. The height field h (height_tex, R, h = 1 on the polygon, h = 0 at depth S below it in
// texture-coordinate units, S = M.params3.z) is seen through the polygon along the view ray; the
// coordinates where the ray meets it replace the fragment's own for every texture of the material
// (`parallax_shift`, in the height map's coordinates: the material's slots are assumed to share
// its UV set and scale). Silhouettes are not corrected: the polygon's outline stays.
//
// In the tangent frame (t along +u, the bitangent b toward decreasing v, so y = -v.b points along
// +v) the view vector is V = (v.t, -v.b, v.n); one unit of h down the ray moves the coordinates by
// -V.xy / V.z * S. Every height lookup is at an explicit LOD (mip 0, bilinear): there are no
// implicit derivatives inside the loops.
#define PARALLAX_MODE ((MATERIAL_FEATURES >> FEATURE_PARALLAX_SHIFT) & 7)
// The linear search never takes more layers than this.
#define PARALLAX_MAX_LAYERS 256

vec2 parallax_shift = vec2(0.0);
// The frame, the layer count and the field's height at the hit, for the self-shadow march.
vec3 parallax_t = vec3(1.0, 0.0, 0.0);
vec3 parallax_b = vec3(0.0, 0.0, 1.0);
vec3 parallax_n = vec3(0.0, 1.0, 0.0);
int parallax_layers = 1;
float parallax_hit_h = 1.0;

float parallax_height(vec2 uv) {
    return textureLod(height_tex, uv, 0.0).r;
}

// Shifts the coordinates for the fragment with facing geometric normal `n` and unit vector `v`
// toward the eye; returns false where a non-repeating material's coordinates leave [0, 1]^2.
bool material_parallax(vec3 n, vec3 v) {
    int mode = PARALLAX_MODE;
    if (mode == 0) {
        return true;
    }
    vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
    if (!(dot(t, t) > 1e-12)) {
        return true;  // no tangent frame: no shift
    }
    t = normalize(t);
    vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
    parallax_t = t;
    parallax_b = b;
    parallax_n = n;
    vec3 view = vec3(dot(v, t), -dot(v, b), dot(v, n));
    // Grazing rays: V.z is kept above 1e-3 (at 89.9 degrees the shift is large but finite).
    float vz = max(view.z, 1e-3);
    float depth = M.params3.z;
    vec2 uv = v_tex67.zw;
    vec2 hit = uv;
    // Layers of the linear searches (the view's and the self-shadow's): fixed (M.params4.x), or
    // from min (facing) to max (grazing) by |N.V|.
    float fixed_layers = M.params4.x;
    float layers = fixed_layers > 0.5 ? fixed_layers : mix(M.params4.z, M.params4.y, clamp(abs(view.z), 0.0, 1.0));
    int count = clamp(int(layers + 0.5), 1, PARALLAX_MAX_LAYERS);
    parallax_layers = count;
    if (mode == PARALLAX_OFFSET) {
        hit = uv - view.xy / vz * (1.0 - parallax_height(uv)) * depth;
    } else if (mode == PARALLAX_LIMITED) {
        hit = uv - view.xy * (1.0 - parallax_height(uv)) * depth;
    } else {
        // Linear search over `count` uniform layers from h = 1 to h = 0 along the ray.
        float dh = 1.0 / float(count);
        vec2 step_uv = -view.xy / vz * depth * dh;
        vec2 cur = uv;
        float ray = 1.0;
        float h = parallax_height(cur);
        vec2 prev = cur;
        float prev_gap = ray - h;
        for (int i = 0; i < PARALLAX_MAX_LAYERS; ++i) {
            if (i >= count || h >= ray) {
                break;
            }
            prev = cur;
            prev_gap = ray - h;
            cur += step_uv;
            ray -= dh;
            h = parallax_height(cur);
        }
        hit = cur;
        float gap = ray - h;  // <= 0: at or below the surface
        if (mode == PARALLAX_POM && prev_gap > 0.0) {
            // The secant between the last layer above and the first below.
            float w = prev_gap / max(prev_gap - gap, 1e-12);
            hit = mix(prev, cur, w);
        } else if (mode == PARALLAX_RELIEF && prev_gap > 0.0) {
            // Binary search between them (M.params4.w steps).
            vec2 above = prev;
            vec2 below = cur;
            float ray_above = ray + dh;
            float ray_below = ray;
            int steps = int(M.params4.w + 0.5);
            for (int i = 0; i < 16; ++i) {
                if (i >= steps) {
                    break;
                }
                vec2 mid = 0.5 * (above + below);
                float ray_mid = 0.5 * (ray_above + ray_below);
                if (parallax_height(mid) >= ray_mid) {
                    below = mid;
                    ray_below = ray_mid;
                } else {
                    above = mid;
                    ray_above = ray_mid;
                }
            }
            hit = 0.5 * (above + below);
        }
    }
    parallax_shift = hit - uv;
    if (HAS_FEATURE(FEATURE_PARALLAX_SHADOWS)) {
        parallax_hit_h = parallax_height(hit);
    }
    if (HAS_FEATURE(FEATURE_PARALLAX_CLIP) && (any(lessThan(hit, vec2(0.0))) || any(greaterThan(hit, vec2(1.0))))) {
        return false;
    }
    return true;
}

// Self-shadowing toward the unit direction `l` (world) from the hit: the same layers, from the
// hit's height up to the polygon (h = 1) along the ray to the light. Hard: 0 where any sample of
// the field lies above the ray. Soft: 1 - the largest (h - ray) * layers weighted by
// (1 - i / count), so occluders near the hit darken most (after Tatarchuk 2006).
float parallax_shadow(vec3 l) {
    vec3 lt = vec3(dot(l, parallax_t), -dot(l, parallax_b), dot(l, parallax_n));
    if (lt.z <= 0.0) {
        return 0.0;
    }
    float h0 = parallax_hit_h;
    if (h0 >= 1.0) {
        return 1.0;
    }
    vec2 uv = v_tex67.zw + parallax_shift;
    int count = parallax_layers;
    float dh = (1.0 - h0) / float(count);
    vec2 step_uv = lt.xy / max(lt.z, 1e-3) * M.params3.z * dh;
    float vis = 1.0;
    for (int i = 1; i < PARALLAX_MAX_LAYERS; ++i) {
        if (i > count) {
            break;
        }
        float ray = h0 + dh * float(i);
        float above = parallax_height(uv + step_uv * float(i)) - ray;
        if (HAS_FEATURE(FEATURE_PARALLAX_SOFT)) {
            vis = min(vis, 1.0 - clamp(above * float(count) * (1.0 - float(i) / float(count)), 0.0, 1.0));
        } else if (above > 1e-4) {
            return 0.0;
        }
    }
    return vis;
}
