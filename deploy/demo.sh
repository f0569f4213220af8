#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds cfguard if needed, then runs the most complete path there is: `cfguard detect` over a
# bundled two-vehicle recording (tests/fixtures/detect/README.md), printed as a fault timeline.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
case "${1:-}" in
    -h|--help) echo "usage: deploy/demo.sh"; exit 0 ;;
    "") ;;
    *) echo "demo.sh: unknown argument '$1'" >&2; exit 2 ;;
esac
"$root/deploy/bootstrap.sh"
dir=${CFGUARD_BUILD_DIR:-$root/build}
input=$root/tests/fixtures/detect/demo_flight.jsonl
config=$root/config/examples/demo.json
echo
echo "cfguard detect: two Crazyflies, sweep noise, a sweep outage, a loose deck, a hot deck and"
echo "a reboot (what is in the file: tests/fixtures/detect/README.md)"
echo
"$dir/bin/cfguard" detect --config "$config" --input "$input" --format table
echo
echo "JSON lines for tools: $dir/bin/cfguard detect --config $config --input $input"
