# SPDX-License-Identifier: Apache-2.0
# The detector services: cfguard-residual, cfguard-outage, cfguard-deck, each the core
# DetectorEngine with its own detectors enabled, wired to the telemetry and fault topics.
# The adapter (DDS messages in and out, no participant) is a library of its own, for the tests.
cfguard_add_library(detector_adapter
  SOURCES detector_adapter.cpp
  PUBLIC_DEPS cfguard::dds cfguard::core_detect cfguard::core_config
  PRIVATE_DEPS cfguard::wire)
target_include_directories(detector_adapter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(detector_node
  SOURCES detector_node.cpp
  PUBLIC_DEPS cfguard::detector_adapter
  PRIVATE_DEPS cfguard::wire cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)

foreach(kind residual outage deck)
  string(SUBSTRING ${kind} 0 1 first)
  string(TOUPPER ${first} first)
  string(SUBSTRING ${kind} 1 -1 rest)
  add_executable(cfguard-${kind} main.cpp)
  target_compile_definitions(cfguard-${kind} PRIVATE CFGUARD_DETECTOR=k${first}${rest})
  target_link_libraries(cfguard-${kind} PRIVATE cfguard::detector_node cfguard::warnings
                                                cfguard::sanitize)
endforeach()
