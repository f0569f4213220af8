# SPDX-License-Identifier: Apache-2.0
set(fixtures ${PROJECT_SOURCE_DIR}/tests/fixtures/detect)
set(out ${CMAKE_CURRENT_BINARY_DIR})

# The bundled input is exactly what the generator writes.
add_test(NAME replay.detect_fixture_is_reproducible
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:make_detect_fixture>"
          -DACTUAL=${out}/demo_flight.jsonl -DEXPECTED=${fixtures}/demo_flight.jsonl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)

# Golden events: any change in a detector's decisions shows up as a diff.
add_test(NAME replay.detect_demo_events_match_golden
  COMMAND ${CMAKE_COMMAND}
          "-DCMD=$<TARGET_FILE:cfguard>;detect;--config;${PROJECT_SOURCE_DIR}/config/examples/demo.json;--input;${fixtures}/demo_flight.jsonl"
          -DACTUAL=${out}/demo_flight.events.jsonl
          -DEXPECTED=${fixtures}/demo_flight.events.jsonl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)

add_test(NAME replay.detect_demo_table_matches_golden
  COMMAND ${CMAKE_COMMAND}
          "-DCMD=$<TARGET_FILE:cfguard>;detect;--config;${PROJECT_SOURCE_DIR}/config/examples/demo.json;--input;${fixtures}/demo_flight.jsonl;--format;table"
          -DACTUAL=${out}/demo_flight.table.txt -DEXPECTED=${fixtures}/demo_flight.table.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)

set_tests_properties(replay.detect_fixture_is_reproducible replay.detect_demo_events_match_golden
                     replay.detect_demo_table_matches_golden
                     PROPERTIES LABELS replay TIMEOUT 120)

# cfguard unbalance names the damaged propeller of a synthetic 30 s flight, and none when all
# are balanced (the estimator's own accuracy is unit-tested; this checks the whole command).
foreach(prop 0 2 4)
  add_test(NAME replay.unbalance_synthetic_damaged_${prop}
    COMMAND ${CMAKE_COMMAND} "-DPRODUCER=$<TARGET_FILE:make_imu_flight>;${prop};17;30;5"
            "-DCONSUMER=$<TARGET_FILE:cfguard>;unbalance;--input;-"
            "-DMATCH=\"vehicle\":\"cf1\",\"unbalance_mg_mm\":.*\"damaged\":${prop},"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/pipe_and_match.cmake)
  set_tests_properties(replay.unbalance_synthetic_damaged_${prop} PROPERTIES
                       LABELS replay TIMEOUT 120)
endforeach()

add_test(NAME replay.arbitrate_scenario_matches_golden
  COMMAND ${CMAKE_COMMAND}
          "-DCMD=$<TARGET_FILE:cfguard>;arbitrate;--input;${PROJECT_SOURCE_DIR}/tests/fixtures/arbitrate/scenario.jsonl"
          -DACTUAL=${out}/scenario.decisions.jsonl
          -DEXPECTED=${PROJECT_SOURCE_DIR}/tests/fixtures/arbitrate/scenario.decisions.jsonl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)
set_tests_properties(replay.arbitrate_scenario_matches_golden PROPERTIES LABELS replay TIMEOUT 60)
