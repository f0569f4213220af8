# SPDX-License-Identifier: Apache-2.0
# The only code that includes Fast DDS (beside the generated types): participants, typed
# writers and readers, QoS profiles from config/qos/, status counters.
cfguard_add_library(dds
  SOURCES src/participant.cpp src/writer.cpp src/reader.cpp src/cdr.cpp
  PUBLIC_DEPS cfguard::idl
  PRIVATE_DEPS spdlog::spdlog cfguard::layout cfguard::security)
target_include_directories(dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
