# SPDX-License-Identifier: Apache-2.0
# Real Crazyflie flights (public logs, read from beside the tree, never shipped in it).
cfguard_add_test(real_flights_test
  SOURCES real_flights_test.cpp
  LIBS cfguard::cli_estimate cfguard::cli_detect nlohmann_json::nlohmann_json
  LABELS real
  TIMEOUT 300)
target_compile_definitions(real_flights_test PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
