# SPDX-License-Identifier: Apache-2.0
# cfguard-arbiter: the core ArbiterBank on the fault, state and heartbeat topics.
cfguard_add_library(arbiter_service
  SOURCES arbiter_service.cpp
  PUBLIC_DEPS cfguard::dds cfguard::core_arbiter cfguard::core_config
  PRIVATE_DEPS cfguard::wire cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)
target_include_directories(arbiter_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(cfguard-arbiter main.cpp)
target_link_libraries(cfguard-arbiter PRIVATE cfguard::arbiter_service cfguard::warnings
                                              cfguard::sanitize)
