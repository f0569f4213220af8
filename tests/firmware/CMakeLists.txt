# SPDX-License-Identifier: Apache-2.0
# Against the real Crazyflie firmware, built as a Linux program from ../shared/tools/
# crazyflie-sitl into the build tree (never shipped in it). Skipped without the tool unless
# CFGUARD_REQUIRE_SITL=1. The firmware's POSIX port keeps half a core busy even idle and its
# timers fall behind when it is starved (log periods of 0.9 s measured with both cores busy):
# one vehicle per test, and each test runs alone.
set(CFGUARD_SITL_DIR ${PROJECT_SOURCE_DIR}/../shared/tools/crazyflie-sitl)
add_test(NAME firmware.gateway
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/gateway_sitl_test.sh ${PROJECT_BINARY_DIR}/bin
          ${CFGUARD_SITL_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(firmware.gateway PROPERTIES LABELS firmware TIMEOUT 300 SKIP_RETURN_CODE 77
                     RUN_SERIAL TRUE ENVIRONMENT "CFGUARD_DOMAIN=80")

add_executable(stock_override_sitl_test stock_override_sitl_test.cpp)
target_link_libraries(stock_override_sitl_test PRIVATE cfguard::session cfguard::core_detect
                      GTest::gtest_main)
set_target_properties(stock_override_sitl_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                      ${PROJECT_BINARY_DIR}/tests)
add_test(NAME firmware.stock_overrides
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stock_override_sitl_test.sh
          $<TARGET_FILE:stock_override_sitl_test> ${CFGUARD_SITL_DIR} ${PROJECT_BINARY_DIR}
          ${PROJECT_SOURCE_DIR}/../shared/tools/cflib)
set_tests_properties(firmware.stock_overrides PROPERTIES LABELS firmware TIMEOUT 400
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# The official client through the gateway's relay (skipped without cflib).
add_test(NAME firmware.relay
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/relay_sitl_test.sh ${PROJECT_BINARY_DIR}/bin
          ${CFGUARD_SITL_DIR} ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/../shared/tools/cflib)
set_tests_properties(firmware.relay PROPERTIES LABELS firmware TIMEOUT 360 SKIP_RETURN_CODE 77
                     RUN_SERIAL TRUE ENVIRONMENT "CFGUARD_DOMAIN=85")

# Two firmwares behind one gateway (two SITLs: about a core between them).
add_test(NAME firmware.two_vehicles
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/two_vehicles_sitl_test.sh ${PROJECT_BINARY_DIR}/bin
          ${CFGUARD_SITL_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(firmware.two_vehicles PROPERTIES LABELS firmware TIMEOUT 240
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE ENVIRONMENT "CFGUARD_DOMAIN=89")
