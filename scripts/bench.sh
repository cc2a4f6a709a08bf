#!/usr/bin/env bash
# Runs the speed-against-accuracy benchmark (arguments are passed on, e.g. --quick, --only
# shadows, --fresh) with the same package check and driver selection as the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
texmap_setup
cargo build --release -p texmap-bench --bin bench
"${CARGO_TARGET_DIR:-target}"/release/bench "$@"
