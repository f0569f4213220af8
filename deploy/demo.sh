#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds cfguard if needed, then runs the most complete paths there are, offline:
# `cfguard detect` over a bundled two-vehicle recording (a fault timeline), `cfguard arbitrate`
# over a bundled three-vehicle fault scenario, and `cfguard unbalance` on a synthetic flight
# with a damaged propeller.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
case "${1:-}" in
    -h|--help) echo "usage: deploy/demo.sh"; exit 0 ;;
    "") ;;
    *) echo "demo.sh: unknown argument '$1'" >&2; exit 2 ;;
esac
"$root/deploy/bootstrap.sh"
dir=${CFGUARD_BUILD_DIR:-$root/build}
cfguard=$dir/bin/cfguard

echo
echo "== 1. cfguard detect: two Crazyflies, sweep noise, a sweep outage, a loose deck, a hot"
echo "==    deck and a reboot (tests/fixtures/detect/README.md)"
echo
"$cfguard" detect --config "$root/config/examples/demo.json" \
    --input "$root/tests/fixtures/detect/demo_flight.jsonl" --format table

echo
echo "== 2. cfguard arbitrate: an outage in flight, a deck fault on the ground then a run test,"
echo "==    a transient user fault then a tumble (tests/fixtures/arbitrate/README.md)"
echo
"$cfguard" arbitrate --input "$root/tests/fixtures/arbitrate/scenario.jsonl" |
    sed -E 's/,"levelout":\{.*/, …}/; s/"levelout_timeout_ms"/"levelout_ms"/; s/"descent_timeout_ms"/"descent_ms"/'
echo "   (setpoints omitted above; the full lines carry them, see docs/arbiter.md)"

echo
echo "== 3. cfguard unbalance: 30 s of synthetic flight, a 17 mg tip mass on propeller 2"
echo "==    (374 mg mm; docs/unbalance.md)"
echo
"$dir/tests/make_imu_flight" 2 17 30 5 | "$cfguard" unbalance --input -
