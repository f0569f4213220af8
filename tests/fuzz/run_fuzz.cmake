# SPDX-License-Identifier: Apache-2.0
# cmake -DSRC=<repo> -DBIN=<dir> -DCLANGXX=<clang++> -DRUNS=<n> -P run_fuzz.cmake
# Builds the libFuzzer target with clang, then fuzzes for RUNS inputs (a short, bounded run).
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(LENGTH "${err}" n)
    if(n GREATER 6000)
      math(EXPR start "${n} - 6000")
      string(SUBSTRING "${err}" ${start} 6000 err)
    endif()
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()
run(${CMAKE_COMMAND} -S ${SRC}/tests/fuzz -B ${BIN} -DCMAKE_CXX_COMPILER=${CLANGXX}
    -DCFGUARD_SOURCE_DIR=${SRC} -DCMAKE_BUILD_TYPE=RelWithDebInfo)
run(${CMAKE_COMMAND} --build ${BIN})
file(MAKE_DIRECTORY ${BIN}/corpus)
run(${BIN}/crtp_fuzz -runs=${RUNS} -max_len=31 -seed=1 ${BIN}/corpus)
