# SPDX-License-Identifier: Apache-2.0
# Recordings (SQLite, no DDS) and cfguard-recorder, the DDS service that writes them.
find_package(SQLite3 REQUIRED)
cfguard_add_library(recording
  SOURCES src/recording.cpp
  PRIVATE_DEPS SQLite::SQLite3)
target_include_directories(recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

cfguard_add_library(recorder_node
  SOURCES recorder_node.cpp
  PUBLIC_DEPS cfguard::dds cfguard::recording
  PRIVATE_DEPS cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)
target_include_directories(recorder_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(recorder_node PRIVATE CFGUARD_VERSION="${PROJECT_VERSION}")

add_executable(cfguard-recorder main.cpp)
target_link_libraries(cfguard-recorder PRIVATE cfguard::recorder_node cfguard::runtime
                                               cfguard::warnings cfguard::sanitize)
