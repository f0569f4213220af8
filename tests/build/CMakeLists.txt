# SPDX-License-Identifier: Apache-2.0
# core/ must build and pass its tests with services off and Fast DDS, CLI11 and spdlog made
# unfindable (CMAKE_DISABLE_FIND_PACKAGE_*): any find_package of them would fail the configure.
add_test(NAME integration.core_builds_without_fast_dds
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DBIN=${CMAKE_CURRENT_BINARY_DIR}/core_only
          -DGENERATOR=${CMAKE_GENERATOR} -P ${CMAKE_CURRENT_SOURCE_DIR}/core_only.cmake)
# PROCESSORS 2: Ninja builds on every core; a loop test beside it would starve.
set_tests_properties(integration.core_builds_without_fast_dds PROPERTIES
                     LABELS integration TIMEOUT 900 PROCESSORS 2)
