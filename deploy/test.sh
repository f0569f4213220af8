#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds cfguard if needed (deploy/bootstrap.sh), then runs every test with CTest.
# Exits non-zero on any failure.
set -euo pipefail

usage() {
    cat <<'TXT'
usage: deploy/test.sh [--sanitize | --tsan] [--fuzz SECONDS] [-- CTEST_ARGS...]
  --sanitize        run the suite built with AddressSanitizer and UndefinedBehaviorSanitizer
  --tsan            run the tests of the multi-threaded parts (label tsan: the gateway's
                    ticker, the session with served vehicles, DDS readers and their callbacks,
                    the recorder's writer thread) built with ThreadSanitizer; any report fails
  --fuzz SECONDS    instead of the suite, run every libFuzzer target (tests/fuzz/targets.cmake)
                    for SECONDS each, from the corpora earlier runs left in build/tests/fuzz;
                    a crash input is kept there as crash-* (needs clang)
  CTEST_ARGS        passed to ctest, e.g. -- -L unit
TXT
}

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
boot_args=()
ctest_args=()
fuzz_seconds=
while [ $# -gt 0 ]; do
    case "$1" in
        --sanitize) boot_args+=(--sanitize) ;;
        --tsan) boot_args+=(--tsan); ctest_args=(-L tsan) ;;
        --fuzz)
            fuzz_seconds=${2:-}
            [[ $fuzz_seconds =~ ^[1-9][0-9]*$ ]] ||
                { echo "test.sh: --fuzz needs a whole number of seconds" >&2; usage >&2; exit 2; }
            shift ;;
        -h|--help) usage; exit 0 ;;
        --) shift; ctest_args+=("$@"); break ;;
        *) echo "test.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
    esac
    shift
done

if [ ${#boot_args[@]} -gt 1 ]; then
    echo "test.sh: --sanitize and --tsan are separate builds: give one" >&2; exit 2
fi
"$root/deploy/bootstrap.sh" "${boot_args[@]}"
if [ -n "$fuzz_seconds" ]; then
    clangxx=$(command -v clang++ || command -v clang++-14 || true)
    [ -n "$clangxx" ] || { echo "test.sh: --fuzz needs clang++ (deploy/bootstrap.sh installs it)" >&2; exit 2; }
    exec cmake -DSRC="$root" -DBIN="${CFGUARD_BUILD_DIR:-$root/build}/tests/fuzz" \
        -DCLANGXX="$clangxx" -DSECONDS="$fuzz_seconds" -P "$root/tests/fuzz/fuzz_all.cmake"
fi
if [ "${boot_args[*]:-}" = "--tsan" ]; then
    dir=${CFGUARD_BUILD_DIR:-$root/build-tsan}
    export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tests/tsan.supp}
elif [ ${#boot_args[@]} -gt 0 ]; then
    dir=${CFGUARD_BUILD_DIR:-$root/build-sanitize}
    # new_delete_type_mismatch=0: Debian's libfastrtps 2.9.1 itself deletes its statistics
    # writer through the wrong type when a DataWriter is deleted (the report is inside
    # RTPSWriter::~RTPSWriter, allocated by StatisticsWriterImpl); cfguard's own code is still
    # checked for every other error.
    export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:new_delete_type_mismatch=0}
    export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
else
    dir=${CFGUARD_BUILD_DIR:-$root/build}
fi
ctest --test-dir "$dir" --output-on-failure --parallel "$(nproc)" "${ctest_args[@]}"
