#!/usr/bin/env bash
# The windowed path under Xvfb, under validation: every sample renders a fixed number of frames
# in a window (with a scripted camera path where its camera moves) and its own screenshot of the
# last presented image must be byte-identical to the headless render of the same frame (and two
# headless runs byte-identical to each other); then a
# resize storm (20 resizes in 2 s) and an unmap/map (minimise/restore) with 0 validation messages.
# As root it installs Xvfb and xdotool when missing, and gdb: a sample that dies of a signal has
# its core's backtrace printed (where the kernel writes core files to a folder), so that a rare
# crash leaves more than its exit status in the log.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
texmap_setup
texmap_setup_window
if [ "$(id -u)" = 0 ]; then texmap_install gdb " for crash backtraces" || true; fi
OUT=${OUT:-out/window}
SIZE=${SIZE:-320x180}
FRAMES=${FRAMES:-4}
BIN="${CARGO_TARGET_DIR:-target}/release"
mkdir -p "$OUT"
cargo build --release -p texmap-samples --bins

# A free display number. -noreset: by default the server resets whenever its last client leaves,
# and a client that connects during the reset is refused (each polling xdotool below is such a
# last client): with one client polling, 26 of 300 connections of another were refused, none
# with -noreset.
n=90
while [ -e "/tmp/.X11-unix/X$n" ] || [ -e "/tmp/.X$n-lock" ]; do n=$((n + 1)); done
Xvfb ":$n" -screen 0 1280x1024x24 -nolisten tcp -noreset >"$OUT/xvfb.log" 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X$n" ] && break; sleep 0.1; done
export DISPLAY=":$n"
echo "window_ci: Xvfb on $DISPLAY"

# Crash reports: cores in the working folder or in the folder of an absolute core_pattern (a piped
# pattern hands them to a handler instead, and then only the signal is reported).
ulimit -c unlimited 2>/dev/null || true
core_pattern=$(cat /proc/sys/kernel/core_pattern 2>/dev/null || true)
core_dir=.
case "$core_pattern" in
/*) core_dir=$(dirname "$core_pattern") ;;
'|'*) core_dir="" ;;
esac
mark="$OUT/.run-start"
# Runs a sample with its output discarded; when it dies of a signal, says which and prints the
# backtrace of every thread from its core.
run_sample() {
    local bin=$1
    shift
    touch "$mark"
    "$bin" "$@" >/dev/null && return 0
    local rc=$?
    if [ "$rc" -ge 128 ]; then
        echo "window_ci: $(basename "$bin") died of signal $((rc - 128)) ($(kill -l $((rc - 128)) 2>/dev/null || echo unknown)): $*" >&2
        local core=""
        [ -n "$core_dir" ] && core=$(find "$core_dir" -maxdepth 1 -type f -name 'core*' -newer "$mark" 2>/dev/null | head -1)
        if [ -n "$core" ] && command -v gdb >/dev/null 2>&1; then
            gdb -q -batch -ex "thread apply all bt 40" "$bin" "$core" 2>&1 | grep -E '^(Thread|#)' | head -400 >&2 || true
        else
            echo "window_ci: no core file or no gdb for a backtrace (core_pattern: $core_pattern)" >&2
        fi
        [ -n "$core" ] && rm -f "$core"
    fi
    return "$rc"
}

start=$(date +%s)
t_all=$start
samples=$(awk '/^\[\[bin\]\]/{f=1; next} f && /^name/{gsub(/"/, "", $3); print $3; f=0}' samples/Cargo.toml | grep -v '^bake_lightmap$')
status=0
count=0
for s in $samples; do
    path="--orbit 7"
    # shellcheck disable=SC2086
    if ! run_sample "$BIN/$s" --window --validation --size "$SIZE" --frames "$FRAMES" $path --out "$OUT/$s-window.png"; then
        echo "window_ci: $s failed in a window" >&2; status=1; continue
    fi
    # shellcheck disable=SC2086
    if ! run_sample "$BIN/$s" --headless --validation --size "$SIZE" --frames "$FRAMES" $path --out "$OUT/$s-headless.png"; then
        echo "window_ci: $s failed headless" >&2; status=1; continue
    fi
    # A second headless run: the output is deterministic, run to run.
    # shellcheck disable=SC2086
    if ! run_sample "$BIN/$s" --headless --size "$SIZE" --frames "$FRAMES" $path --out "$OUT/$s-again.png"; then
        echo "window_ci: $s failed in its second headless run" >&2; status=1; continue
    fi
    if ! cmp -s "$OUT/$s-headless.png" "$OUT/$s-again.png"; then
        echo "window_ci: $s: two headless runs differ" >&2; status=1
    fi
    if cmp -s "$OUT/$s-window.png" "$OUT/$s-headless.png"; then
        count=$((count + 1))
    else
        echo "window_ci: $s: the presented image differs from the headless render" >&2; status=1
    fi
done
echo "window_ci: $count sample(s) presented exactly their headless image, and rendered it identically twice headless ($(( $(date +%s) - start )) s)"

# Multisampled (4x; the resolve continues the lighting's rendering, alpha to coverage on the
# cards): the window presents exactly the headless frame.
for s in forward opacity_maps cube_reflection; do
    if run_sample "$BIN/$s" --window --validation --msaa 4 --size "$SIZE" --frames "$FRAMES" --orbit 7 --out "$OUT/$s-msaa4-window.png" &&
        run_sample "$BIN/$s" --headless --validation --msaa 4 --size "$SIZE" --frames "$FRAMES" --orbit 7 --out "$OUT/$s-msaa4-headless.png" &&
        cmp -s "$OUT/$s-msaa4-window.png" "$OUT/$s-msaa4-headless.png"; then
        echo "window_ci: $s --msaa 4 presented exactly its headless image"
    else
        echo "window_ci: $s --msaa 4 failed, or its window differs from headless" >&2; status=1
    fi
done

# Resize storm and minimise/restore on a running window, then Esc (multisampled: the 4x images
# follow the window's size too).
RUST_LOG=texmap::vk::swapchain=info "$BIN/forward" --window --validation --msaa 4 --size "$SIZE" --out "$OUT/storm.png" >"$OUT/storm.log" 2>&1 &
app=$!
win=""
for _ in $(seq 100); do
    win=$(xdotool search --name 'texmap.*forward' 2>/dev/null | head -1 || true)
    [ -n "$win" ] && break
    sleep 0.1
done
if [ -z "$win" ]; then
    echo "window_ci: the forward window did not appear" >&2; kill $app 2>/dev/null || true; exit 1
fi
for i in $(seq 20); do
    xdotool windowsize "$win" $((160 + i * 23)) $((90 + (i * 37) % 300))
    sleep 0.1
done
xdotool windowunmap --sync "$win"
sleep 0.5
xdotool windowmap --sync "$win"
sleep 0.5
xdotool windowsize "$win" 320 180
sleep 0.3
xdotool windowfocus --sync "$win" 2>/dev/null || true
xdotool key --window "$win" Escape
for _ in $(seq 100); do kill -0 $app 2>/dev/null || break; sleep 0.1; done
if kill -0 $app 2>/dev/null; then
    echo "window_ci: forward did not quit on Esc" >&2; kill $app; exit 1
fi
if wait $app; then
    echo "window_ci: resize storm (20 resizes in 2 s) and unmap/map survived with 0 validation messages ($(grep -c 'swapchain:' "$OUT/storm.log") swapchain(s) built)"
else
    echo "window_ci: forward failed during the resize storm:" >&2; cat "$OUT/storm.log" >&2; status=1
fi
echo "window_ci: $(( $(date +%s) - t_all )) s in all"
exit $status
