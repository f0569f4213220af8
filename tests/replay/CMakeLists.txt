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

# Recorded numeric outputs (tests/fixtures/numeric/README.md): any change in the unbalance EKF,
# cfguard tune or the closed loop's drag velocity observer shows up as a diff in review.
set(numeric ${PROJECT_SOURCE_DIR}/tests/fixtures/numeric)
foreach(prop 0 2)
  add_test(NAME replay.unbalance_damaged_${prop}_matches_golden
    COMMAND ${CMAKE_COMMAND} "-DPRODUCER=$<TARGET_FILE:make_imu_flight>;${prop};17;30;5"
            "-DCMD=$<TARGET_FILE:cfguard>;unbalance;--input;-"
            -DACTUAL=${out}/unbalance-damaged${prop}.jsonl
            -DEXPECTED=${numeric}/unbalance-damaged${prop}.jsonl
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)
  set_tests_properties(replay.unbalance_damaged_${prop}_matches_golden PROPERTIES
                       LABELS replay TIMEOUT 120)
endforeach()
if(TARGET cfguard::evaluate)
  add_test(NAME replay.tune_hover_matches_golden
    COMMAND ${CMAKE_COMMAND}
            "-DCMD=$<TARGET_FILE:cfguard>;tune;--scenario;${PROJECT_SOURCE_DIR}/config/scenarios/hover.json;--flights;3;--delay-runs;1;--no-progress"
            -DACTUAL=${out}/tune-hover.txt -DEXPECTED=${numeric}/tune-hover.txt
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)
  add_test(NAME replay.drag_observer_closed_loop_matches_golden
    COMMAND ${CMAKE_COMMAND}
            "-DCMD=$<TARGET_FILE:cfguard>;evaluate;--suite;robustness;--suites-dir;${PROJECT_SOURCE_DIR}/config/suites;--runs;1;--seed;5;--jobs;2;--json;-;--no-progress"
            -DACTUAL=${out}/robustness.evaluate.json -DEXPECTED=${numeric}/robustness.evaluate.json
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)
  set_tests_properties(replay.tune_hover_matches_golden
                       replay.drag_observer_closed_loop_matches_golden
                       PROPERTIES LABELS replay TIMEOUT 120)
endif()

add_test(NAME replay.arbitrate_scenario_matches_golden
  COMMAND ${CMAKE_COMMAND}
          "-DCMD=$<TARGET_FILE:cfguard>;arbitrate;--input;${PROJECT_SOURCE_DIR}/tests/fixtures/arbitrate/scenario.jsonl"
          -DACTUAL=${out}/scenario.decisions.jsonl
          -DEXPECTED=${PROJECT_SOURCE_DIR}/tests/fixtures/arbitrate/scenario.decisions.jsonl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)
set_tests_properties(replay.arbitrate_scenario_matches_golden PROPERTIES LABELS replay TIMEOUT 60)

if(CFGUARD_BUILD_GATEWAY)
  # The simulator's telemetry is the commands' input: a nominal flight names no propeller, and
  # an ordinary hover passes cfguard detect without a single event.
  add_test(NAME replay.sim_nominal_flight_through_unbalance
    COMMAND ${CMAKE_COMMAND} -DSIM=$<TARGET_FILE:cfguard-sim>
            -DSCENARIO=${PROJECT_SOURCE_DIR}/config/scenarios/thesis-5.4-nominal.json
            -DDURATION=36 -DOUT=${out}/sim_nominal -DCFGUARD=$<TARGET_FILE:cfguard>
            -DSUBCOMMAND=unbalance "-DMATCH=\"damaged\":0,"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/sim_then.cmake)
  add_test(NAME replay.sim_hover_through_detect
    COMMAND ${CMAKE_COMMAND} -DSIM=$<TARGET_FILE:cfguard-sim>
            -DSCENARIO=${PROJECT_SOURCE_DIR}/config/scenarios/hover.json
            -DDURATION=10 -DOUT=${out}/sim_hover -DCFGUARD=$<TARGET_FILE:cfguard>
            -DSUBCOMMAND=detect "-DMATCH=^$"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/sim_then.cmake)
  # A user module's heartbeat that stops at 8 s: the 500 ms watchdog rule fires at 8.5 s.
  add_test(NAME replay.sim_user_check_stop_through_detect
    COMMAND ${CMAKE_COMMAND} -DSIM=$<TARGET_FILE:cfguard-sim>
            -DSCENARIO=${PROJECT_SOURCE_DIR}/config/scenarios/user-check-stop-hover.json
            -DDURATION=12 -DOUT=${out}/sim_user -DCFGUARD=$<TARGET_FILE:cfguard>
            -DSUBCOMMAND=detect
            "-DARGS=--config;${PROJECT_SOURCE_DIR}/tests/fixtures/detect/user-watchdog.json"
            "-DMATCH=\\{\"t_us\":8500000,\"vehicle\":\"cf1\",\"detector\":\"user\",\"channel\":\"alive\",\"event\":\"fault\",\"kind\":\"user\",\"active\":true"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/sim_then.cmake)
  add_test(NAME replay.sim_bad_scenario_exits_2
    COMMAND sh -c "\"$0\" run --scenario \"$1\" --out \"$2\"; test $? -eq 2"
            $<TARGET_FILE:cfguard-sim> ${PROJECT_SOURCE_DIR}/tests/fixtures/detect/README.md
            ${out}/sim_bad)
  set_tests_properties(replay.sim_nominal_flight_through_unbalance replay.sim_hover_through_detect
                       replay.sim_user_check_stop_through_detect replay.sim_bad_scenario_exits_2
                       PROPERTIES LABELS replay TIMEOUT 120)
endif()

if(CFGUARD_BUILD_GATEWAY)
  # Table 5.3 scenario: an outage on the circle at 1 m/s, the override, a landing: not crashed,
  # touching down below the 1 m/s crash line, within 4 m of the override (1 m/s for the 4 s a
  # blind descent from 1 m may take); the distances per strategy are evaluated in
  # docs/evaluation.md.
  foreach(strategy kalman velocity-pwm)
    add_test(NAME replay.sim_thesis53_1ms_${strategy}_lands
      COMMAND sh -c "\"$0\" run --scenario \"$1\" --strategy $2 --out \"$3\" | python3 -c 'import json, sys; d = json.loads(sys.stdin.read()); print(d); sys.exit(0 if d[\"landed_at_s\"] is not None and not d[\"crashed\"] and d[\"touchdown_mps\"] < 1.0 and d[\"ground_distance_m\"] <= 4.0 else 1)'"
              $<TARGET_FILE:cfguard-sim>
              ${PROJECT_SOURCE_DIR}/config/scenarios/thesis-5.3-circle-1ms.json ${strategy}
              ${out}/sim53_${strategy})
    set_tests_properties(replay.sim_thesis53_1ms_${strategy}_lands PROPERTIES LABELS replay
                         TIMEOUT 120)
  endforeach()
endif()

if(TARGET cfguard::evaluate)
  # A 2-run thesis-5.1 evaluation: deterministic for any number of jobs, the nominal cells
  # without a trigger, the 8 sigma_R cells detected twice, a plot per cell.
  add_test(NAME replay.evaluate_thesis51_two_runs
    COMMAND ${CMAKE_COMMAND} -DCFGUARD=$<TARGET_FILE:cfguard> -DSUITE=thesis-5.1
            -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${out}/evaluate51 -DPLOTS=8
            "-DMATCH=\"name\": \"nominal-default\",[ \n]+\"runs\": 2,[ \n]+\"triggers\": 0;\"name\": \"8sigma-highspeed\",[ \n]+\"runs\": 2,[ \n]+\"triggers\": 2"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/evaluate_twice.cmake)
  set_tests_properties(replay.evaluate_thesis51_two_runs PROPERTIES LABELS replay TIMEOUT 120)
endif()
