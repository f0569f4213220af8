# SPDX-License-Identifier: Apache-2.0
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(unit)
add_subdirectory(tools)
if(CFGUARD_BUILD_SERVICES)
  add_subdirectory(replay)
endif()
add_subdirectory(build)
if(CFGUARD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
