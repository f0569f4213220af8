# SPDX-License-Identifier: Apache-2.0
# cfguard-gateway: the vehicle sessions (gateway/session) on DDS (services/dds); a stock
# vehicle's host residual (core_estimate's sweep model).
cfguard_add_library(gateway_bridge
  SOURCES vehicle_bridge.cpp bridge_telemetry.cpp bridge_overrides.cpp ticker.cpp
          relay_endpoint.cpp
  PUBLIC_DEPS cfguard::session cfguard::dds cfguard::wire cfguard::core_arbiter cfguard::core_estimate
  PRIVATE_DEPS spdlog::spdlog)
target_include_directories(gateway_bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(gateway_node
  SOURCES gateway_node.cpp
  PUBLIC_DEPS cfguard::gateway_bridge
  PRIVATE_DEPS cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)

add_executable(cfguard-gateway main.cpp)
target_link_libraries(cfguard-gateway PRIVATE cfguard::gateway_node cfguard::runtime
                                              cfguard::warnings cfguard::sanitize)
