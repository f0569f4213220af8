# SPDX-License-Identifier: Apache-2.0
# What every DDS service shares: its command-line options, start-up (config and participant),
# stop handling and the heartbeat's vehicle list.
cfguard_add_library(service_common
  SOURCES service.cpp
  PUBLIC_DEPS cfguard::dds cfguard::core_config
  PRIVATE_DEPS cfguard::cli_detect CLI11::CLI11 spdlog::spdlog)
target_include_directories(service_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
