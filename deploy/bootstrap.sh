#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the Debian 12 packages cfguard needs (apt-get, as root) and builds it in Release into
# build/ (or $CFGUARD_BUILD_DIR). Idempotent: installed packages and an up-to-date build are
# left as they are.
set -euo pipefail

usage() {
    cat <<'TXT'
usage: deploy/bootstrap.sh [--sanitize | --tsan] [--no-build]
  --sanitize   build with -DCFGUARD_SANITIZE=address,undefined into build-sanitize/
               (or $CFGUARD_BUILD_DIR)
  --tsan       build the tests labelled tsan (target tsan_tests) with ThreadSanitizer into
               build-tsan/ (or $CFGUARD_BUILD_DIR)
  --no-build   install packages only
environment: CFGUARD_BUILD_DIR   build directory (default: build/ beside deploy/)
TXT
}

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
sanitize=""
tsan=0
build=1
while [ $# -gt 0 ]; do
    case "$1" in
        --sanitize) sanitize="address,undefined" ;;
        --tsan) sanitize="thread"; tsan=1 ;;
        --no-build) build=0 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "bootstrap.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
    esac
    shift
done

packages=(
    build-essential cmake ninja-build pkg-config git
    clang clang-format clang-tidy libclang-rt-14-dev
    libeigen3-dev nlohmann-json3-dev libspdlog-dev libfmt-dev libcli11-dev
    libgtest-dev libgmock-dev libbenchmark-dev
    libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
    cyclonedds-dev cyclonedds-tools
    libsqlite3-dev sqlite3 python3
    python3-usb python3-numpy python3-scipy python3-yaml python3-packaging
    libusb-1.0-0-dev libyaml-cpp-dev libssl-dev
    xz-utils
    chromium
    dpkg-dev systemd adduser
)
# The dashboard's page is bundled with npm at build time (its lock file); a machine that has
# Node.js and npm from elsewhere keeps them, one without gets Debian's.
if ! command -v npm >/dev/null || ! command -v node >/dev/null; then
    packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
        missing+=("$p")
    fi
done
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "bootstrap.sh: missing packages: ${missing[*]}" >&2
        echo "bootstrap.sh: run as root, or: sudo apt-get install ${missing[*]}" >&2
        exit 1
    fi
    echo "bootstrap.sh: installing ${missing[*]}"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
fi

[ "$build" -eq 1 ] || exit 0

targets=()
if [ "$tsan" -eq 1 ]; then
    dir=${CFGUARD_BUILD_DIR:-$root/build-tsan}
    type=RelWithDebInfo
    targets=(--target tsan_tests)
elif [ -n "$sanitize" ]; then
    dir=${CFGUARD_BUILD_DIR:-$root/build-sanitize}
    type=RelWithDebInfo
else
    dir=${CFGUARD_BUILD_DIR:-$root/build}
    type=Release
fi
generator=()
[ -f "$dir/CMakeCache.txt" ] || generator=(-G Ninja)
cmake -S "$root" -B "$dir" "${generator[@]}" -DCMAKE_BUILD_TYPE="$type" \
    -DCFGUARD_SANITIZE="$sanitize" >/dev/null
cmake --build "$dir" --parallel "$(nproc)" "${targets[@]}"
echo "bootstrap.sh: built in $dir"
