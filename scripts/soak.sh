#!/usr/bin/env bash
# Soak: one sample headless for many frames, twice.
# 1. Under validation: no message, the engine's live GPU allocations end where they were after
#    warm-up, nothing leaks at teardown.
# 2. Without validation, four times as many frames.
# In both runs the floor of the process's resident memory (its minimum over the last fifth
# against its minimum over 40-60% of the run, after llvmpipe's lazy shader compiles) stays
# within 1%. The floor, not the median: the resident size toggles by about 2 MiB as an allocator
# chunk comes and goes, which a median of a slice can land on either side of.
# Usage: scripts/soak.sh [SAMPLE] [FRAMES]   (default: cube_reflection 500)
# SOAK_FLAGS: extra sample flags (default: re-render the probe and the shadow maps every frame,
# so that the static scene's frame stays the heaviest one instead of being cached).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
texmap_setup
SAMPLE=${1:-cube_reflection}
FRAMES=${2:-500}
read -r -a FLAGS <<<"${SOAK_FLAGS:---update every --shadow-update every}"
OUT=${OUT:-out/soak}
BIN="${CARGO_TARGET_DIR:-target}/release"
mkdir -p "$OUT"
cargo build --release -p texmap-samples --bin "$SAMPLE"

# Runs the sample with extra flags; samples its resident memory into $OUT/$SAMPLE$tag.rss.
soak_run() {
    local tag=$1 frames=$2; shift 2
    local log="$OUT/$SAMPLE$tag.log" rss="$OUT/$SAMPLE$tag.rss"
    : >"$rss"
    "$BIN/$SAMPLE" --headless --size 320x180 --frames "$frames" --timings --out "$OUT/$SAMPLE.png" "$@" >"$log" 2>&1 &
    local pid=$!
    while kill -0 "$pid" 2>/dev/null; do
        awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null >>"$rss" || true
        sleep 0.25
    done
    local status=0
    wait "$pid" || status=$?
    if [ "$status" != 0 ]; then
        echo "soak: $SAMPLE $* exited $status" >&2; cat "$log" >&2; exit 1
    fi
    if grep -q "leaked at teardown" "$log"; then
        echo "soak: $SAMPLE leaked GPU allocations:" >&2; grep "leaked" "$log" >&2; exit 1
    fi
}

t0=$(date +%s)
soak_run "-validation" "$FRAMES" --validation "${FLAGS[@]}"
allocs=$(grep "gpu allocations" "$OUT/$SAMPLE-validation.log" || true)
read -r a_warm a_end <<<"$(echo "$allocs" | sed -E 's/[^0-9]+/ /g')"
if [ -z "${a_warm:-}" ] || [ "$a_warm" != "$a_end" ]; then
    echo "soak: live GPU allocations went from ${a_warm:-?} to ${a_end:-?}" >&2; exit 1
fi
t1=$(date +%s)
soak_run "" $((FRAMES * 4)) "${FLAGS[@]}"
t2=$(date +%s)
# The minimum of a slice of the samples (fractions of the run).
floor_of() {
    awk -v lo="$2" -v hi="$3" '{v[NR]=$1} END {a=int(NR*lo)+1; b=int(NR*hi); m=v[a]; for (i=a; i<=b; i++) if (v[i]<m) m=v[i]; print m}' "$1"
}
warm=$(floor_of "$OUT/$SAMPLE.rss" 0.4 0.6)
last=$(floor_of "$OUT/$SAMPLE.rss" 0.8 1.0)
n=$(wc -l <"$OUT/$SAMPLE.rss")
growth=$(awk -v a="$warm" -v b="$last" 'BEGIN {printf "%.2f", (b-a)*100/a}')
vwarm=$(floor_of "$OUT/$SAMPLE-validation.rss" 0.4 0.6)
vlast=$(floor_of "$OUT/$SAMPLE-validation.rss" 0.8 1.0)
echo "soak: $SAMPLE, $FRAMES frames: under validation ($((t1 - t0)) s) 0 messages, GPU allocations $a_warm after warm-up and $a_end at the end, RSS $vwarm -> $vlast KiB; without, $((FRAMES * 4)) frames ($((t2 - t1)) s), RSS floor $warm KiB at 40-60%, $last KiB in the last fifth (${growth}%, $n samples)"
for run in "validation $vwarm $vlast" "no-validation $warm $last"; do
    read -r name a b <<<"$run"
    if [ "$(awk -v a="$a" -v b="$b" 'BEGIN {print (b > a * 1.01) ? 1 : 0}')" = 1 ]; then
        echo "soak: resident memory floor grew by more than 1% ($name run: $a -> $b KiB)" >&2; exit 1
    fi
done
