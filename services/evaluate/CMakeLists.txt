# SPDX-License-Identifier: Apache-2.0
# `cfguard evaluate`: closed-loop flights of the simulator with the detectors and the arbiter
# in one process (no DDS), suites of them, and their reports.
cfguard_add_library(evaluate
  SOURCES src/closed_loop.cpp src/suite.cpp src/evaluate.cpp src/plot.cpp src/tune.cpp
  PUBLIC_DEPS cfguard::sim cfguard::core_config
  PRIVATE_DEPS nlohmann_json::nlohmann_json cfguard::core_estimate)
target_include_directories(evaluate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
