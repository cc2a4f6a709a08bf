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
        case "${ENGINE_DRIVER:-stock}" in
        stock)
            # Lavapipe even where a GPU driver is installed. Not VK_LOADER_DRIVERS_SELECT: the
            # loader then emits warnings through the debug messenger.
            export VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
            ;;
        backports)
            texmap_backports_lavapipe || return 1
            ;;
        *)
            echo "texmap: ENGINE_DRIVER must be stock or backports, not '${ENGINE_DRIVER}'" >&2
            return 1
            ;;
        esac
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

# The second driver: lavapipe from the distribution's backports suite (Debian bookworm-backports
# carries Mesa 25), unpacked into a folder of the project's and never installed, so that the
# stock driver stays the system's. The archive is the one this machine's own apt sources name;
# the packages are fetched with a private apt state. Sets VK_DRIVER_FILES and LD_LIBRARY_PATH.
# ENGINE_DRIVER_DIR: where to unpack (default target/drivers/backports; reused when present).
texmap_backports_lavapipe() {
    local dir=${ENGINE_DRIVER_DIR:-$PWD/target/drivers/backports}
    local lib
    if [ ! -f "$dir/lvp_icd.json" ]; then
        local codename uri
        codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
        [ -n "$codename" ] || { echo "texmap: no VERSION_CODENAME in /etc/os-release for the backports driver" >&2; return 1; }
        # The first archive URI of the machine's sources (deb822 .sources files or one-line lists).
        uri=$(cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '/^URIs:/ {print $2; exit}')
        [ -n "$uri" ] || uri=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
            awk '$1 == "deb" {for (i = 2; i <= NF; i++) if ($i !~ /^\[/) {print $i; exit}}')
        [ -n "$uri" ] || { echo "texmap: no archive URI in this machine's apt sources for the backports driver" >&2; return 1; }
        rm -rf "$dir" && mkdir -p "$dir/apt/state/lists/partial" "$dir/apt/cache/archives/partial" "$dir/debs" || return 1
        cat >"$dir/apt/backports.sources" <<SRC
Types: deb
URIs: $uri
Suites: $codename-backports
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
        local apt_opts=(-q -o "Dir::Etc::sourcelist=$dir/apt/backports.sources" -o Dir::Etc::sourceparts=/nonexistent
            -o "Dir::State=$dir/apt/state" -o "Dir::Cache=$dir/apt/cache" -o Dir::State::status=/var/lib/dpkg/status
            -o APT::Sandbox::User=root -o Debug::NoLocking=1)
        echo "texmap: fetching lavapipe from $codename-backports into $dir"
        apt-get "${apt_opts[@]}" update >"$dir/apt.log" 2>&1 &&
            (cd "$dir/debs" && apt-get "${apt_opts[@]}" download "mesa-vulkan-drivers/$codename-backports" \
                "libdrm2/$codename-backports" "libdrm-amdgpu1/$codename-backports" >>"$dir/apt.log" 2>&1) || {
            echo "texmap: could not fetch mesa-vulkan-drivers from $codename-backports (see $dir/apt.log)" >&2
            return 1
        }
        for deb in "$dir"/debs/*.deb; do dpkg-deb -x "$deb" "$dir/root" || return 1; done
        # Wherever the package puts them (the library folder depends on the architecture).
        local so icd api
        so=$(find "$dir/root" -name libvulkan_lvp.so | head -n 1)
        [ -n "$so" ] || { echo "texmap: no libvulkan_lvp.so in the backports package" >&2; return 1; }
        icd=$(find "$dir/root" -name 'lvp_icd*.json' | head -n 1)
        api=$(sed -n 's/.*"api_version": *"\([^"]*\)".*/\1/p' "$icd" 2>/dev/null | head -n 1)
        printf '{\n    "ICD": {\n        "api_version": "%s",\n        "library_path": "%s"\n    },\n    "file_format_version": "1.0.0"\n}\n' \
            "${api:-1.3.0}" "$so" >"$dir/lvp_icd.json"
    fi
    lib=$(sed -n 's/.*"library_path": *"\([^"]*\)".*/\1/p' "$dir/lvp_icd.json")
    lib=$(dirname "$lib")
    export VK_DRIVER_FILES="$dir/lvp_icd.json"
    export LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
}
