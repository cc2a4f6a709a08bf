#!/usr/bin/env bash
# Side by side with the peers: the engine's peer-equivalent scenes against wgpu's and Sascha
# Willems' samples on this machine, runs interleaved engine / peer per round (process CPU per
# counted frame; see the kit's peerbench.py for the method).
#
# The peers are not built here: the kit in ../shared/peers (its README has every command) builds
# them into a work folder. Point PEERS_WORK at that folder; without it, or with a build missing,
# this script says what is missing and exits 0 (nothing is measured).
#
# Usage: PEERS_WORK=<kit work folder> bash scripts/peers.sh [ROUNDS] [PAIRS]
#   ROUNDS  rounds of the interleaved pairs (default 4)
#   PAIRS   comma-separated pairs of the kit (default a,b,c,d,e,a-storage), and the engine's
#           peer-matched settings against the same peers (scripts/peers_matched.py): a-every,
#           b-every, c-every, d-every, e-every (maps and probes re-rendered every frame, as the
#           peers do), a-matched, b-matched, c-matched (also --shading lambert), and a floor,
#           a-unlit, b-unlit, c-unlit (--shadows off --view unlit: no lighting at all), and a
#           bound, b-screen, b-screen-matched ((b)'s shading over every pixel once, no spheres);
#           and the peers' own files (scripts/peer_scenes.py): f (Sascha's multisampling at 4x),
#           f-1x, f-unlit, f-unlit-1x, f-prepass, f-double; g (his shadowmappingcascade),
#           g-cached; h (his pbribl), h-every
# Writes $PEERS_WORK/out-<time>/{results.jsonl,table.md,progress.log} and prints the table.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-4}
PAIRS=${2:-a,b,c,d,e,a-storage}
KIT=${PEERS_KIT:-../shared/peers}
WORK=${PEERS_WORK:-}

skip() {
    echo "peers: skipped: $1" >&2
    echo "peers: build the peers with the commands in $KIT/README.md, then run PEERS_WORK=<that folder> bash scripts/peers.sh" >&2
    exit 0
}
[ -n "$WORK" ] || skip "PEERS_WORK is not set"
[ -d "$WORK" ] || skip "PEERS_WORK=$WORK is not a folder"
# What the chosen pairs need: the runner, and each pair's peer binary.
needs=(peerbench.py aggregate.py present_shim.so)
for pair in ${PAIRS//,/ }; do
    case "${pair%%-*}" in
    a | d) needs+=(wgpu-bench/target/release/wgpu-bench) ;;
    b) needs+=(vulkan-sw/build/bin/shadowmapping) ;;
    c) needs+=(vulkan-sw/build/bin/shadowmappingomni) ;;
    e) needs+=(vulkan-sw/build/bin/texturecubemap) ;;
    f) needs+=(vulkan-sw/build/bin/multisampling vulkan-sw/assets/models/voyager.gltf) ;;
    g) needs+=(vulkan-sw/build/bin/shadowmappingcascade vulkan-sw/assets/models/terrain_gridlines.gltf
        vulkan-sw/assets/models/oaktree.gltf) ;;
    h) needs+=(vulkan-sw/build/bin/pbribl vulkan-sw/assets/models/sphere.gltf vulkan-sw/assets/models/cube.gltf) ;;
    esac
done
missing=()
for f in "${needs[@]}"; do
    [ -e "$WORK/$f" ] || missing+=("$f")
done
[ ${#missing[@]} -eq 0 ] || skip "missing in $WORK: ${missing[*]}"
command -v Xvfb >/dev/null || skip "Xvfb is not installed (the Sascha Willems samples need a display)"

source scripts/env.sh
texmap_setup
cargo build --release -p texmap-samples --bin shadow_mapping --bin point_shadows --bin cube_reflection --bin gltf_viewer --bin cascaded_shadows
cargo build --release -p texmap-bench
BIN=$(cd "${CARGO_TARGET_DIR:-target}/release" && pwd)
WORK=$(cd "$WORK" && pwd)
OUT=$WORK/out-$(date -u +%Y%m%d-%H%M%S)
mkdir -p "$OUT" "$WORK/xdg"
chmod 700 "$WORK/xdg"
# The engine's peer scenes as glTF (the bench writes them; the files are what every engine run
# loads).
(cd "$OUT" && "$BIN/bench" --only peers --fresh --out bench-peers --peers "$WORK/peers") >"$OUT/bench-peers.log" 2>&1
# The peers' own model files with their cameras and lights (f-voyager.gltf).
python3 scripts/peer_scenes.py "$WORK" 2>>"$OUT/bench-peers.log"

DISPLAY_NUM=:97
Xvfb "$DISPLAY_NUM" -screen 0 1920x1080x24 -nolisten tcp -noreset >"$OUT/xvfb.log" 2>&1 &
XVFB=$!
trap 'kill $XVFB 2>/dev/null || true' EXIT
sleep 1
export DISPLAY=$DISPLAY_NUM XDG_RUNTIME_DIR=$WORK/xdg XVFB_PID=$XVFB OUT
export ENGINE_BIN=$BIN PEERS=$WORK/peers WGPU_BENCH=$WORK/wgpu-bench/target/release/wgpu-bench
export SASCHA_BIN=$WORK/vulkan-sw/build/bin SHIM=$WORK/present_shim.so
date -u +"start %FT%TZ" >"$OUT/window.txt"
cat /proc/loadavg >>"$OUT/window.txt"
python3 scripts/peers_matched.py "$WORK" "$ROUNDS" "$PAIRS" >"$OUT/results.jsonl" 2>"$OUT/progress.log"
date -u +"end %FT%TZ" >>"$OUT/window.txt"
cat /proc/loadavg >>"$OUT/window.txt"
python3 "$WORK/aggregate.py" "$OUT/results.jsonl" >"$OUT/table.md"
cat "$OUT/table.md"
echo "peers: results in $OUT"
