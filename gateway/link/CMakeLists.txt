# SPDX-License-Identifier: Apache-2.0
# Links that carry CRTP: UDP (datagrams), an in-memory pair for tests.
find_package(Threads REQUIRED)
cfguard_add_library(link
  SOURCES src/uri.cpp src/memory_link.cpp src/udp_link.cpp
  PUBLIC_DEPS cfguard::crtp Threads::Threads)
target_include_directories(link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
