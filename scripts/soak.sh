#!/usr/bin/env bash
# Soak: one sample headless for many frames, twice.
# 1. Under validation: no message, the engine's live GPU allocations end where they were after
#    warm-up, nothing leaks at teardown.
# 2. Without validation, four times as many frames.
# In both runs the floor of the process's resident memory (its minimum over each of the last three
# fifths of the run, after llvmpipe's lazy shader compiles) must not grow steadily: it fails when
# the floor rises by more than 0.5% in each of the last two fifths (a leak, which grows with the
# frames), or by more than 3% in all. One step that then stays flat passes: under validation
# the floor has been seen to step once by about 2.6 MiB (1.5%) and stay there. The floor, not the
# median: the resident size toggles by about 2 MiB as an allocator chunk comes and goes, which a
# median of a slice can land on either side of.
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
    # The last samples can fall in the teardown, whose resident size drops as the device goes:
    # trailing samples more than 5% under the run's median are not rendering and are dropped.
    local median
    median=$(sort -n "$rss" | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}')
    awk -v m="$median" '{v[NR]=$1} END {n=NR; while (n > 0 && v[n] < 0.95*m) n--; for (i=1; i<=n; i++) print v[i]}' "$rss" >"$rss.kept"
    mv "$rss.kept" "$rss"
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
n=$(wc -l <"$OUT/$SAMPLE.rss")
# The floors of the third, fourth and fifth fifths of a run's samples.
floors_of() {
    echo "$(floor_of "$1" 0.4 0.6) $(floor_of "$1" 0.6 0.8) $(floor_of "$1" 0.8 1.0)"
}
read -r f3 f4 f5 <<<"$(floors_of "$OUT/$SAMPLE.rss")"
read -r v3 v4 v5 <<<"$(floors_of "$OUT/$SAMPLE-validation.rss")"
growth=$(awk -v a="$f3" -v b="$f5" 'BEGIN {printf "%.2f", (b-a)*100/a}')
vgrowth=$(awk -v a="$v3" -v b="$v5" 'BEGIN {printf "%.2f", (b-a)*100/a}')
echo "soak: $SAMPLE, $FRAMES frames: under validation ($((t1 - t0)) s) 0 messages, GPU allocations $a_warm after warm-up and $a_end at the end, RSS floor by fifth $v3 -> $v4 -> $v5 KiB (${vgrowth}%); without, $((FRAMES * 4)) frames ($((t2 - t1)) s), RSS floor by fifth $f3 -> $f4 -> $f5 KiB (${growth}%, $n samples)"
for run in "validation $v3 $v4 $v5" "no-validation $f3 $f4 $f5"; do
    read -r name a b c <<<"$run"
    if [ "$(awk -v a="$a" -v b="$b" -v c="$c" 'BEGIN {print (b > a * 1.005 && c > b * 1.005) ? 1 : 0}')" = 1 ]; then
        echo "soak: resident memory floor grew in each of the last two fifths ($name run: $a -> $b -> $c KiB)" >&2; exit 1
    fi
    if [ "$(awk -v a="$a" -v c="$c" 'BEGIN {print (c > a * 1.03) ? 1 : 0}')" = 1 ]; then
        echo "soak: resident memory floor grew by more than 3% ($name run: $a -> $c KiB)" >&2; exit 1
    fi
done
