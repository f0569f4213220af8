# SPDX-License-Identifier: Apache-2.0
# cmake -DSRC=<repo> -DBIN=<dir> -DCLANGXX=<clang++> -DSECONDS=<n> -P fuzz_all.cmake
# Every target of targets.cmake for SECONDS each, one after the other, from the corpora the
# suite's short runs left in BIN (they grow: what one run found, the next starts from).
set(FUZZ_SRC ${SRC})
include(${CMAKE_CURRENT_LIST_DIR}/targets.cmake)
foreach(target IN LISTS CFGUARD_FUZZ_TARGETS)
  message(STATUS "fuzzing ${target} for ${SECONDS} s")
  execute_process(
    COMMAND ${CMAKE_COMMAND} -DSRC=${SRC} -DBIN=${BIN} -DCLANGXX=${CLANGXX} -DTARGET=${target}
            -DSECONDS=${SECONDS} -DMAX_LEN=${${target}_MAX_LEN} "-DSEEDS=${${target}_SEEDS}"
            -P ${CMAKE_CURRENT_LIST_DIR}/run_fuzz.cmake
    RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${target} failed: the crash input is in ${BIN} (crash-*); keep it in "
                        "tests/fuzz/regressions/ with the fix")
  endif()
endforeach()
