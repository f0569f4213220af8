# SPDX-License-Identifier: Apache-2.0
# cfguard-unbalance: the core UnbalanceBank on the IMU topic.
cfguard_add_library(unbalance_service
  SOURCES unbalance_service.cpp
  PUBLIC_DEPS cfguard::dds cfguard::core_health cfguard::core_config
  PRIVATE_DEPS cfguard::wire cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)
target_include_directories(unbalance_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(cfguard-unbalance main.cpp)
target_link_libraries(cfguard-unbalance PRIVATE cfguard::unbalance_service cfguard::warnings
                                                cfguard::sanitize)
