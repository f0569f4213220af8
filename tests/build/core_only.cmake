# SPDX-License-Identifier: Apache-2.0
# cmake -DSRC=<source> -DBIN=<build dir> -DGENERATOR=<gen> -P core_only.cmake
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run(${CMAKE_COMMAND} -S ${SRC} -B ${BIN} -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
    -DCFGUARD_BUILD_SERVICES=OFF -DCFGUARD_BUILD_GATEWAY=OFF -DCFGUARD_BUILD_BENCH=OFF
    -DCMAKE_DISABLE_FIND_PACKAGE_fastrtps=ON -DCMAKE_DISABLE_FIND_PACKAGE_fastcdr=ON
    -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON -DCMAKE_DISABLE_FIND_PACKAGE_spdlog=ON)
run(${CMAKE_COMMAND} --build ${BIN} --target core_signal_test core_detect_test core_config_test)
run(${CMAKE_CTEST_COMMAND} --test-dir ${BIN} -L unit --output-on-failure)
