# SPDX-License-Identifier: Apache-2.0
# Conversions between core's vocabulary and the IDL types, and the IDL's names: pure functions,
# no participant. The one place an action, an axis mode or a status meets its wire code.
cfguard_add_library(wire
  SOURCES src/wire.cpp
  PUBLIC_DEPS cfguard::idl cfguard::core_plan)
target_include_directories(wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
