# SPDX-License-Identifier: Apache-2.0
# cfguard-arbiter: the core ArbiterBank on the fault, state and heartbeat topics. The adapter
# (DDS messages in and out, no participant) is a library of its own, for the tests.
cfguard_add_library(arbiter_adapter
  SOURCES arbiter_adapter.cpp
  PUBLIC_DEPS cfguard::dds cfguard::core_arbiter cfguard::core_config
  PRIVATE_DEPS cfguard::wire)
target_include_directories(arbiter_adapter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(arbiter_node
  SOURCES arbiter_node.cpp
  PUBLIC_DEPS cfguard::arbiter_adapter
  PRIVATE_DEPS cfguard::wire cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)

add_executable(cfguard-arbiter main.cpp)
target_link_libraries(cfguard-arbiter PRIVATE cfguard::arbiter_node cfguard::warnings
                                              cfguard::sanitize)
