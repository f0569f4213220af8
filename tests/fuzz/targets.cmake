# SPDX-License-Identifier: Apache-2.0
# The libFuzzer targets of tests/fuzz and how each is fed, in one place: the suite's short runs
# (tests/CMakeLists.txt) and `deploy/test.sh --fuzz SECONDS` (fuzz_all.cmake) both read it.
# Set FUZZ_SRC to the source tree before including it. Per target: the longest input, the runs
# of the suite's short run, and seeds (files that join its corpus); tests/fuzz/regressions/
# (inputs that once crashed a target) seeds every JSON target.
file(GLOB _fuzz_regressions ${FUZZ_SRC}/tests/fuzz/regressions/*)
list(FILTER _fuzz_regressions EXCLUDE REGEX "/README.md$")
set(CFGUARD_FUZZ_TARGETS crtp_fuzz usd_log_fuzz json_fuzz loaders_fuzz recording_fuzz)

set(crtp_fuzz_MAX_LEN 31)
set(crtp_fuzz_RUNS 300000)
set(crtp_fuzz_SEEDS "")

set(usd_log_fuzz_MAX_LEN 4096)
set(usd_log_fuzz_RUNS 2000000)
set(usd_log_fuzz_SEEDS "")

# The detectors config and the JSON lines: the shipped config and a recorded flight's lines.
set(json_fuzz_MAX_LEN 4096)
set(json_fuzz_RUNS 40000)
set(json_fuzz_SEEDS ${FUZZ_SRC}/config/detectors.json ${FUZZ_SRC}/config/examples/user-rules.json
                    ${FUZZ_SRC}/tests/fixtures/detect/user-watchdog.json
                    ${FUZZ_SRC}/tests/fuzz/seeds/lines.jsonl ${_fuzz_regressions})

# Scenarios, suites and lab files: every shipped one.
file(GLOB _fuzz_scenarios ${FUZZ_SRC}/config/scenarios/*.json)
file(GLOB _fuzz_suites ${FUZZ_SRC}/config/suites/*.json)
set(loaders_fuzz_MAX_LEN 4096)
set(loaders_fuzz_RUNS 40000)
set(loaders_fuzz_SEEDS ${_fuzz_scenarios} ${_fuzz_suites} ${FUZZ_SRC}/config/lab-sim.json
                       ${_fuzz_regressions})

# Recordings: samples of every topic with any CDR put into a well-formed file, and whole files
# (a small recording of the shipped schema, with 512-byte pages, as the seed to damage). Each
# input writes and reads an SQLite file: about 170 inputs/s.
set(recording_fuzz_MAX_LEN 8192)
set(recording_fuzz_RUNS 3000)
set(recording_fuzz_SEEDS ${FUZZ_SRC}/tests/fuzz/seeds/recording-small.bin
                         ${FUZZ_SRC}/tests/fuzz/seeds/recording-samples.bin
                         ${FUZZ_SRC}/tests/fuzz/regressions/recording-invalid-utf8-meta.bin)
