# SPDX-License-Identifier: Apache-2.0
# What every DDS service shares: its command-line options and stop handling.
cfguard_add_library(service_common
  SOURCES service.cpp
  PUBLIC_DEPS cfguard::dds
  PRIVATE_DEPS CLI11::CLI11 spdlog::spdlog)
target_include_directories(service_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
