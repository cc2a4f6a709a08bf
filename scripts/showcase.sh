#!/usr/bin/env bash
# Renders every sample headless on its embedded scene, under validation, into out/showcase/.
# Fails if any sample fails or the validation layer reports anything.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
texmap_setup
OUT=${OUT:-out/showcase}
SIZE=${SIZE:-1280x720}
FRAMES=${FRAMES:-}
mkdir -p "$OUT"
cargo build --release -p texmap-samples --bins
# Every [[bin]] of samples/Cargo.toml is a sample.
samples=$(awk '/^\[\[bin\]\]/{f=1; next} f && /^name/{gsub(/"/, "", $3); print $3; f=0}' samples/Cargo.toml | grep -v '^bake_lightmap$')
status=0
for s in $samples; do
    if "${CARGO_TARGET_DIR:-target}"/release/"$s" --headless --validation --size "$SIZE" ${FRAMES:+--frames "$FRAMES"} --out "$OUT/$s.png"; then
        :
    else
        echo "showcase: $s failed" >&2
        status=1
    fi
done
[ "$status" = 0 ] && echo "showcase: $(echo $samples | wc -w | awk '{print $1}') sample(s) rendered into $OUT/"
exit $status
