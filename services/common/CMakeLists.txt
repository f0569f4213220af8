# SPDX-License-Identifier: Apache-2.0
# What every DDS service shares: its command-line options, start-up (config and participant),
# stop handling and the heartbeat's vehicle list.
# The DDS command-line options of every program on the domain.
cfguard_add_library(dds_options
  SOURCES dds_options.cpp
  PUBLIC_DEPS cfguard::dds
  PRIVATE_DEPS CLI11::CLI11)
target_include_directories(dds_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(service_common
  SOURCES service.cpp
  PUBLIC_DEPS cfguard::dds cfguard::dds_options cfguard::core_config
  PRIVATE_DEPS cfguard::cli_detect CLI11::CLI11 spdlog::spdlog)
target_include_directories(service_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
