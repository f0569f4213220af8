# SPDX-License-Identifier: Apache-2.0
find_package(benchmark REQUIRED)

add_executable(detector_bench detector_bench.cpp)
target_link_libraries(detector_bench PRIVATE cfguard::core_detect cfguard::core_estimate
                                             benchmark::benchmark
                                             cfguard::warnings cfguard::sanitize)
set_target_properties(detector_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

add_executable(decision_bench decision_bench.cpp)
target_link_libraries(decision_bench PRIVATE cfguard::core_arbiter cfguard::core_unbalance
                                             benchmark::benchmark cfguard::warnings
                                             cfguard::sanitize)
set_target_properties(decision_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
add_test(NAME bench.decision_smoke COMMAND decision_bench --benchmark_min_time=0.01)
set_tests_properties(bench.decision_smoke PROPERTIES LABELS bench TIMEOUT 120)

# Smoke runs: the benchmarks build and run; the figures themselves go to docs/benchmarks.md.
add_test(NAME bench.detector_smoke COMMAND detector_bench --benchmark_min_time=0.01)
set_tests_properties(bench.detector_smoke PROPERTIES LABELS bench TIMEOUT 120)

if(CFGUARD_BUILD_SERVICES)
  add_executable(detect_throughput_bench detect_throughput_bench.cpp)
  target_link_libraries(detect_throughput_bench PRIVATE cfguard::cli_commands benchmark::benchmark
                                                        cfguard::warnings cfguard::sanitize)
  target_compile_definitions(detect_throughput_bench PRIVATE
    CFGUARD_FIXTURE="${PROJECT_SOURCE_DIR}/tests/fixtures/detect/demo_flight.jsonl")
  set_target_properties(detect_throughput_bench PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_test(NAME bench.detect_throughput_smoke
           COMMAND detect_throughput_bench --benchmark_min_time=0.01)
  set_tests_properties(bench.detect_throughput_smoke PROPERTIES LABELS bench TIMEOUT 120)
endif()

if(CFGUARD_BUILD_SERVICES)
  add_executable(real_flights_bench real_flights_bench.cpp)
  target_link_libraries(real_flights_bench PRIVATE cfguard::cli_estimate benchmark::benchmark
                                                   cfguard::warnings cfguard::sanitize)
  target_include_directories(real_flights_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(real_flights_bench PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(real_flights_bench PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_test(NAME bench.real_flights_smoke COMMAND real_flights_bench --benchmark_min_time=0.01)
  set_tests_properties(bench.real_flights_smoke PROPERTIES LABELS bench TIMEOUT 120)
endif()

if(CFGUARD_BUILD_SERVICES)
  add_executable(override_latency_bench override_latency_bench.cpp)
  target_link_libraries(override_latency_bench PRIVATE cfguard::dds cfguard::warnings
                                                       cfguard::sanitize)
  target_compile_definitions(override_latency_bench PRIVATE
    CFGUARD_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
  set_target_properties(override_latency_bench PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_dependencies(override_latency_bench cfguard-residual cfguard-arbiter)
  add_executable(recorder_load recorder_load.cpp)
  target_link_libraries(recorder_load PRIVATE cfguard::dds cfguard::warnings cfguard::sanitize)
  set_target_properties(recorder_load PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_dependencies(recorder_load cfguard-recorder)
  # 5 vehicles for 3 s: every sample recorded, under 15 % of a core (about 5 % measured).
  add_test(NAME bench.recorder_smoke
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/recorder_bench.sh ${PROJECT_BINARY_DIR} 5 3 15)
  set_tests_properties(bench.recorder_smoke PROPERTIES RESOURCE_LOCK realtime_loop LABELS bench TIMEOUT 60
                       ENVIRONMENT "CFGUARD_DOMAIN=66;CFGUARD_PARTICIPANT_PROFILE=cfguard_participant_udp")
  add_test(NAME bench.override_latency_smoke COMMAND override_latency_bench --trials 20 --domain 91)
  set_tests_properties(bench.override_latency_smoke PROPERTIES RESOURCE_LOCK realtime_loop LABELS bench TIMEOUT 120)
endif()

if(CFGUARD_BUILD_GATEWAY)
  add_executable(crtp_bench crtp_bench.cpp)
  target_link_libraries(crtp_bench PRIVATE cfguard::crtp benchmark::benchmark cfguard::warnings
                                           cfguard::sanitize)
  set_target_properties(crtp_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_test(NAME bench.crtp_smoke COMMAND crtp_bench --benchmark_min_time=0.01)
  set_tests_properties(bench.crtp_smoke PROPERTIES LABELS bench TIMEOUT 120)

  add_executable(sim_bench sim_bench.cpp)
  target_link_libraries(sim_bench PRIVATE cfguard::sim benchmark::benchmark cfguard::warnings
                                          cfguard::sanitize)
  set_target_properties(sim_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_test(NAME bench.sim_smoke COMMAND sim_bench --benchmark_min_time=0.01)
  set_tests_properties(bench.sim_smoke PROPERTIES LABELS bench TIMEOUT 120)

  add_executable(radio_setpoint_bench radio_setpoint_bench.cpp)
  target_link_libraries(radio_setpoint_bench PRIVATE cfguard::link cfguard::warnings
                                                     cfguard::sanitize)
  set_target_properties(radio_setpoint_bench PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_test(NAME bench.radio_setpoint_smoke COMMAND radio_setpoint_bench 1)
  set_tests_properties(bench.radio_setpoint_smoke PROPERTIES LABELS bench TIMEOUT 60)

  add_executable(relay_bench relay_bench.cpp)
  target_link_libraries(relay_bench PRIVATE cfguard::crtp cfguard::link cfguard::warnings
                                            cfguard::sanitize)
  set_target_properties(relay_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  # The relay benchmark's script at 2 vehicles for 4 s: it runs, every client gets its samples.
  add_test(NAME bench.relay_smoke
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/relay_bench.sh ${PROJECT_BINARY_DIR} 200 2 4)
  set_tests_properties(bench.relay_smoke PROPERTIES RESOURCE_LOCK realtime_loop LABELS bench TIMEOUT 90
                       ENVIRONMENT "CFGUARD_DOMAIN=84;CFGUARD_PARTICIPANT_PROFILE=cfguard_participant_udp")

  add_executable(fleet_link_bench fleet_link_bench.cpp)
  target_link_libraries(fleet_link_bench PRIVATE cfguard::session cfguard::sim_crtp
                                                 cfguard::warnings cfguard::sanitize)
  set_target_properties(fleet_link_bench PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_test(NAME bench.fleet_link_smoke COMMAND fleet_link_bench --vehicles 2 --seconds 1 --check)
  # The scale benchmark's script with 5 vehicles (one noisy) for 12 s: it runs, and nothing is
  # lost at that size.
  add_test(NAME bench.scale_smoke
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scale_bench.sh ${PROJECT_BINARY_DIR}/bin 5 12)
  set_tests_properties(bench.scale_smoke PROPERTIES RESOURCE_LOCK realtime_loop LABELS bench TIMEOUT 90
                       ENVIRONMENT "CFGUARD_DOMAIN=63;CFGUARD_PARTICIPANT_PROFILE=cfguard_participant_udp")
  set_tests_properties(bench.fleet_link_smoke PROPERTIES RESOURCE_LOCK realtime_loop LABELS bench TIMEOUT 60)
endif()

if(TARGET cfguard::evaluate)
  # Every suite at 2 runs per cell, at no less than 20x real time per job (the benchmark proper,
  # 50 runs and 100x, is in docs/benchmarks.md).
  add_test(NAME bench.evaluate_smoke
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/evaluate_bench.sh ${PROJECT_BINARY_DIR}/bin 2 2 20)
  set_tests_properties(bench.evaluate_smoke PROPERTIES LABELS bench TIMEOUT 120)
endif()

# Google Benchmark exits 0 after a SkipWithError: its report says so, and that fails the smoke.
foreach(t IN ITEMS bench.crtp_smoke bench.decision_smoke bench.detect_throughput_smoke
                   bench.detector_smoke bench.real_flights_smoke bench.sim_smoke)
  if(TEST ${t})
    set_tests_properties(${t} PROPERTIES FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
  endif()
endforeach()
