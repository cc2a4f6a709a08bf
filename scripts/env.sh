# Sourced by the other scripts: checks (and, as root, installs) the Debian packages the engine
# needs, then selects lavapipe unless ENGINE_USE_SYSTEM_DRIVER=1.
# Usage: source scripts/env.sh
PACKAGES="build-essential pkg-config libvulkan1 libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools glslc libfontconfig1-dev libfreetype-dev fonts-dejavu-core"

# The packages of the list in $1 that are not installed.
texmap_missing_packages() {
    local missing=""
    for p in $1; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
    done
    echo "$missing"
}

# Installs the missing packages of the list in $1 as root; otherwise prints the exact line and
# fails. $2 says what they are for.
texmap_install() {
    if ! command -v dpkg-query >/dev/null 2>&1; then
        echo "texmap: not a Debian/Ubuntu system; install the equivalents of: $1" >&2
        return 1
    fi
    local missing
    missing=$(texmap_missing_packages "$1")
    [ -z "$missing" ] && return 0
    if [ "$(id -u)" = 0 ]; then
        echo "texmap: installing$missing"
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends $missing >/dev/null || {
            echo "texmap: apt-get install failed for:$missing" >&2
            return 1
        }
    else
        echo "texmap: missing packages$2; run:" >&2
        echo "  sudo apt-get install -y --no-install-recommends$missing" >&2
        return 1
    fi
}

texmap_setup() {
    texmap_install "$PACKAGES" "" || return 1
    if ! command -v cargo >/dev/null 2>&1; then
        [ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
    fi
    command -v cargo >/dev/null 2>&1 || {
        echo "texmap: cargo not found; install a Rust toolchain (rustup) first" >&2
        return 1
    }
    if [ "${ENGINE_USE_SYSTEM_DRIVER:-0}" != 1 ]; then
        # Lavapipe even where a GPU driver is installed. Not VK_LOADER_DRIVERS_SELECT: the loader
        # then emits warnings through the debug messenger.
        export VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
        export VK_ICD_FILENAMES=$VK_DRIVER_FILES
    fi
    export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
    return 0
}

# The windowed checks' packages (scripts/window_ci.sh): an X server without a screen, and a tool
# to resize and key windows. Installed as root, otherwise the exact line is printed.
WINDOW_PACKAGES="xvfb xdotool"

texmap_setup_window() {
    texmap_install "$WINDOW_PACKAGES" " for the windowed checks"
}
