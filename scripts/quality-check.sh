#!/usr/bin/env bash
# `--quality check` and three calibrations from scratch on the bench's scenes at 640x360: for each,
# the choice at two error and two time budgets against an exhaustive search of a small grid and
# on held-out views, and whether three calibrations choose the same. Writes docs/quality/<scene>.txt.
# Usage: bash scripts/quality-check.sh [scene ...]   (after `cargo build --release -p texmap-samples`)
set -euo pipefail
cd "$(dirname "$0")/.."
out=docs/quality
mkdir -p "$out"
declare -A targets=(
  [shadow_mapping]="error:0.003,error:0.001,ms:2.5,ms:6"
  [cascaded_shadows]="error:0.01,error:0.003,ms:5,ms:30"
  [parallax_mapping]="error:0.02,error:0.005,ms:6,ms:9"
  [image_based_lighting]="error:0.003,error:0.001,ms:30,ms:40"
)
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(shadow_mapping cascaded_shadows parallax_mapping image_based_lighting)
for s in "${scenes[@]}"; do
  t=${targets[$s]}
  e=${t%%,*}; e=${e#error:}
  {
    echo "# $s at 640x360, $(date -u +%Y-%m-%d)"
    ./target/release/"$s" --headless --size 640x360 --quality check --check-targets "$t" \
      --quality-out "out/quality-check/$s" 2>/dev/null | grep -E '^(check|quality):'
    for i in 1 2 3; do
      ./target/release/"$s" --headless --size 640x360 --quality auto --max-error "$e" \
        --quality-cache none --quality-out "out/quality-check/$s-run$i" --out "out/quality-check/$s-run$i.png" 2>/dev/null \
        | grep -E '^quality: (--|calibrated)' | sed "s/^/run $i: /"
    done
  } | tee "$out/$s.txt"
done
