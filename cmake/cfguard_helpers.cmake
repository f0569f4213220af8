# SPDX-License-Identifier: Apache-2.0
# Warning and sanitizer flags as INTERFACE targets linked PRIVATE, and the test helper.

add_library(cfguard_warnings INTERFACE)
add_library(cfguard::warnings ALIAS cfguard_warnings)
target_compile_options(cfguard_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                  -Wno-sign-conversion)

add_library(cfguard_sanitize INTERFACE)
add_library(cfguard::sanitize ALIAS cfguard_sanitize)
if(CFGUARD_SANITIZE)
  string(REPLACE "," ";" _cfguard_san_list "${CFGUARD_SANITIZE}")
  foreach(_san IN LISTS _cfguard_san_list)
    if(NOT _san MATCHES "^(address|undefined|leak|thread)$")
      message(FATAL_ERROR "CFGUARD_SANITIZE: unknown sanitizer '${_san}'")
    endif()
  endforeach()
  target_compile_options(cfguard_sanitize INTERFACE -fsanitize=${CFGUARD_SANITIZE}
                                                    -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(cfguard_sanitize INTERFACE -fsanitize=${CFGUARD_SANITIZE})
endif()

# cfguard_add_library(NAME SOURCES ... DEPS ...): a static library with the project flags.
function(cfguard_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  add_library(cfguard::${name} ALIAS ${name})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS}
                        PRIVATE ${ARG_PRIVATE_DEPS} cfguard::warnings cfguard::sanitize)
endfunction()

# cfguard_add_service(NAME ADAPTER_DEPS ...): a DDS service's two libraries from the files of
# its folder: NAME_adapter (NAME_adapter.cpp: its core on the DDS messages, no participant; what
# the tests link) and NAME_node (NAME_node.cpp: options, participant, readers, writers, timer on
# the runtime; what its main.cpp calls).
function(cfguard_add_service name)
  cmake_parse_arguments(ARG "" "" "ADAPTER_DEPS" ${ARGN})
  cfguard_add_library(${name}_adapter
    SOURCES ${name}_adapter.cpp
    PUBLIC_DEPS cfguard::dds ${ARG_ADAPTER_DEPS}
    PRIVATE_DEPS cfguard::wire)
  target_include_directories(${name}_adapter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  cfguard_add_library(${name}_node
    SOURCES ${name}_node.cpp
    PUBLIC_DEPS cfguard::${name}_adapter
    PRIVATE_DEPS cfguard::wire cfguard::service_runtime CLI11::CLI11 spdlog::spdlog)
endfunction()

# cfguard_add_test(NAME SOURCES ... LIBS ... LABELS ... [TIMEOUT s]): one GoogleTest binary,
# each test discovered into CTest with the labels and a timeout.
function(cfguard_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 60)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock
                                        cfguard::warnings cfguard::sanitize)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gtest_discover_tests(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} DISCOVERY_TIMEOUT 30
                       TEST_LIST ${name}_TESTS)
  # The labels after discovery, by a file CTest includes after the discovered tests: through
  # gtest_discover_tests' PROPERTIES a list of labels would reach only its first.
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${labels_file}
       "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${ARG_LABELS}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
  # Label tsan: the multi-threaded parts' tests, which `deploy/test.sh --tsan` builds (target
  # tsan_tests) and runs under ThreadSanitizer.
  if("tsan" IN_LIST ARG_LABELS)
    set_property(GLOBAL APPEND PROPERTY CFGUARD_TSAN_TARGETS ${name})
  endif()
endfunction()
