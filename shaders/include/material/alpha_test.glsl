// Feature FEATURE_ALPHA_TEST: glTF MASK, fragments whose alpha is below the cutoff are dropped.
void feature_alpha_test(Surface s) {
    if (s.base.a < M.params.z) {
        discard;
    }
}
