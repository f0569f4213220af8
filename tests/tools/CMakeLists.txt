# SPDX-License-Identifier: Apache-2.0
add_executable(make_detect_fixture make_detect_fixture.cpp)
target_link_libraries(make_detect_fixture PRIVATE cfguard::warnings)
set_target_properties(make_detect_fixture PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                     ${PROJECT_BINARY_DIR}/tests)
