# SPDX-License-Identifier: Apache-2.0
# Real Crazyflie flights (public logs, read from beside the tree, never shipped in it).
cfguard_add_test(real_flights_test
  SOURCES real_flights_test.cpp
  LIBS cfguard::cli_estimate cfguard::cli_commands nlohmann_json::nlohmann_json
  LABELS real
  TIMEOUT 300)
target_compile_definitions(real_flights_test PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The commands themselves, through pipes, and their answers to bad input.
add_test(NAME real.cli
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/real_cli_test.sh ${PROJECT_BINARY_DIR}/bin
          ${PROJECT_SOURCE_DIR}/../shared/data/real-flights)
set_tests_properties(real.cli PROPERTIES LABELS real TIMEOUT 120 SKIP_RETURN_CODE 77)
