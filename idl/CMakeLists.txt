# SPDX-License-Identifier: Apache-2.0
# The wire types of every cfguard topic, compiled by fastddsgen at build time.
include(${PROJECT_SOURCE_DIR}/cmake/fastdds_generate.cmake)
fastdds_generate(cfguard_idl
  IDLS common.idl telemetry.idl fault.idl override.idl
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR})
add_library(cfguard::idl ALIAS cfguard_idl)
