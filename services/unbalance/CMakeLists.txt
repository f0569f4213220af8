# SPDX-License-Identifier: Apache-2.0
# cfguard-unbalance: the core UnbalanceBank on the IMU topic.
# The adapter (DDS messages in and out, no participant) is a library of its own, for the tests.
cfguard_add_library(unbalance_adapter
  SOURCES unbalance_adapter.cpp
  PUBLIC_DEPS cfguard::dds cfguard::core_unbalance cfguard::core_config
  PRIVATE_DEPS cfguard::wire)
target_include_directories(unbalance_adapter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(unbalance_node
  SOURCES unbalance_node.cpp
  PUBLIC_DEPS cfguard::unbalance_adapter
  PRIVATE_DEPS cfguard::wire cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)

add_executable(cfguard-unbalance main.cpp)
target_link_libraries(cfguard-unbalance PRIVATE cfguard::unbalance_node cfguard::warnings
                                                cfguard::sanitize)
