# SPDX-License-Identifier: Apache-2.0
add_executable(make_detect_fixture make_detect_fixture.cpp)
target_link_libraries(make_detect_fixture PRIVATE cfguard::warnings)
set_target_properties(make_detect_fixture PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                     ${PROJECT_BINARY_DIR}/tests)

add_executable(make_imu_flight make_imu_flight.cpp)
target_link_libraries(make_imu_flight PRIVATE cfguard::core_unbalance cfguard::warnings)
target_include_directories(make_imu_flight PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
set_target_properties(make_imu_flight PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

# The chaos test's lossy link between the simulator and the gateway (loopback only).
add_executable(lossy_udp_proxy lossy_udp_proxy.cpp)
target_link_libraries(lossy_udp_proxy PRIVATE cfguard::warnings)
set_target_properties(lossy_udp_proxy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

# The security test's intruder: forged overrides and fault events, with or without an identity.
if(TARGET cfguard::dds)
  add_executable(forge_publisher forge_publisher.cpp)
  target_link_libraries(forge_publisher PRIVATE cfguard::dds cfguard::warnings)
  set_target_properties(forge_publisher PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                   ${PROJECT_BINARY_DIR}/tests)
endif()
