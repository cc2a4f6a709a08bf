// Parallax-corrected cube lookups (box projection): the direction from a probe at `center` to
// where the ray p + t r (p inside the axis-aligned box) leaves the box, so that what the probe
// captured on the box's walls is seen from p rather than from the probe.
#ifndef TEXMAP_BOX_PROJECTION_GLSL
#define TEXMAP_BOX_PROJECTION_GLSL

vec3 box_project(vec3 p, vec3 r, vec3 box_min, vec3 box_max, vec3 center) {
    vec3 safe = mix(r, vec3(1e-8), lessThan(abs(r), vec3(1e-8)));
    vec3 t1 = (box_max - p) / safe;
    vec3 t2 = (box_min - p) / safe;
    vec3 tf = max(t1, t2);
    float t = max(min(min(tf.x, tf.y), tf.z), 0.0);
    return p + r * t - center;
}

#endif
