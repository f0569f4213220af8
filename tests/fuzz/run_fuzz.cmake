# SPDX-License-Identifier: Apache-2.0
# cmake -DSRC=<repo> -DBIN=<dir> -DCLANGXX=<clang++> -DRUNS=<n> [-DTARGET=crtp_fuzz]
#       [-DMAX_LEN=31] [-DSEEDS=file;file] -P run_fuzz.cmake
# Builds the libFuzzer targets with clang, then fuzzes TARGET for RUNS inputs of at most MAX_LEN
# bytes (a short, bounded run), from a corpus of its own.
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
if(NOT TARGET)
  set(TARGET crtp_fuzz)
endif()
if(NOT MAX_LEN)
  set(MAX_LEN 31)
endif()
file(MAKE_DIRECTORY ${BIN}/corpus-${TARGET})
# Seeds (a ;-list of files) join the corpus: a JSON reader is reached from real documents.
foreach(seed IN LISTS SEEDS)
  file(COPY ${seed} DESTINATION ${BIN}/corpus-${TARGET})
endforeach()
run(${BIN}/${TARGET} -runs=${RUNS} -max_len=${MAX_LEN} -seed=1 ${BIN}/corpus-${TARGET})
