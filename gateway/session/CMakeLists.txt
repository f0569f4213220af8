# SPDX-License-Identifier: Apache-2.0
# The gateway's vehicle session: the official client's conversation with a Crazyflie over a link.
cfguard_add_library(session
  SOURCES src/clock.cpp src/session.cpp src/session_log.cpp src/session_params.cpp
          src/session_memory.cpp src/toc_cache.cpp src/profile.cpp src/stock_override.cpp src/relay.cpp
  PUBLIC_DEPS cfguard::crtp cfguard::link
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
target_include_directories(session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
