# SPDX-License-Identifier: Apache-2.0
# The detector services: cfguard-residual, cfguard-outage, cfguard-deck, each the core
# DetectorEngine with its own detectors enabled, wired to the telemetry and fault topics.
cfguard_add_service(detector ADAPTER_DEPS cfguard::core_detect cfguard::core_config)

foreach(kind residual outage deck)
  string(SUBSTRING ${kind} 0 1 first)
  string(TOUPPER ${first} first)
  string(SUBSTRING ${kind} 1 -1 rest)
  add_executable(cfguard-${kind} main.cpp)
  target_compile_definitions(cfguard-${kind} PRIVATE CFGUARD_DETECTOR=k${first}${rest})
  target_link_libraries(cfguard-${kind} PRIVATE cfguard::detector_node cfguard::runtime
                                                cfguard::warnings cfguard::sanitize)
endforeach()
