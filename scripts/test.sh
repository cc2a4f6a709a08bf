#!/usr/bin/env bash
# Runs the whole test suite on lavapipe with validation: `cargo test --release --workspace`
# (the engine, the samples' command-line contracts and the bench).
# GPU tests fail (instead of skipping) when no device is found.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
texmap_setup
export ENGINE_REQUIRE_GPU=${ENGINE_REQUIRE_GPU:-1}
export ENGINE_PIPELINE_CACHE_DIR=${ENGINE_PIPELINE_CACHE_DIR:-}
# The tests render offscreen (samples open a window by default when a display is set); the
# windowed checks run under Xvfb in scripts/window_ci.sh.
unset DISPLAY WAYLAND_DISPLAY
exec cargo test --release --workspace "$@"
