#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds cfguard if needed (deploy/bootstrap.sh), then its Debian package with CPack:
# cfguard_<version>_amd64.deb in the build directory (dependencies from dpkg-shlibdeps; what
# goes where: cmake/cfguard_package.cmake). Install it with: apt install ./cfguard_*.deb
set -euo pipefail

usage() {
    cat <<'TXT'
usage: deploy/package.sh [--output DIR]
  --output DIR   copy the package there too
environment: CFGUARD_BUILD_DIR   build directory (default: build/ beside deploy/)
TXT
}

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
output=
while [ $# -gt 0 ]; do
    case "$1" in
        --output) output=${2:?package.sh: --output needs a directory}; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "package.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
    esac
    shift
done
dir=${CFGUARD_BUILD_DIR:-$root/build}
"$root/deploy/bootstrap.sh"
# The programs find their installed files by comparing where they run with the configured
# prefix (services/runtime/layout.hpp): a package of another prefix would not find them.
prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$dir/CMakeCache.txt")
if [ "$prefix" != /usr ]; then
    echo "package.sh: $dir is configured for $prefix; the package installs to /usr:" >&2
    echo "  cmake -S $root -B $dir -DCMAKE_INSTALL_PREFIX=/usr" >&2
    exit 2
fi
rm -f "$dir"/cfguard_*.deb
(cd "$dir" && cpack -G DEB >"$dir/cpack.log" 2>&1) || {
    echo "package.sh: cpack failed; its log:" >&2
    cat "$dir/cpack.log" >&2
    exit 1
}
deb=$(ls "$dir"/cfguard_*.deb)
echo "package.sh: $deb"
dpkg-deb --field "$deb" Package Version Architecture Depends
if [ -n "$output" ]; then
    mkdir -p "$output"
    cp "$deb" "$output/"
fi
