# SPDX-License-Identifier: Apache-2.0
# The CRTP codec: bytes in, structs out; no I/O.
cfguard_add_library(crtp
  SOURCES src/packet.cpp src/log.cpp src/setpoint.cpp src/app.cpp src/commands.cpp
  PUBLIC_DEPS cfguard::core_plan)
target_include_directories(crtp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
