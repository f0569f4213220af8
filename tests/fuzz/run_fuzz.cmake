# SPDX-License-Identifier: Apache-2.0
# cmake -DSRC=<repo> -DBIN=<dir> -DCLANGXX=<clang++> -DRUNS=<n> | -DSECONDS=<n>
#       [-DTARGET=crtp_fuzz] [-DMAX_LEN=31] [-DSEEDS=file;file] -P run_fuzz.cmake
# Builds the libFuzzer target with clang, then fuzzes TARGET for RUNS inputs (or SECONDS) of at
# most MAX_LEN bytes, from a corpus of its own, and prints libFuzzer's last status line (inputs
# run, edges covered).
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
  set(last_err "${err}" PARENT_SCOPE)
endfunction()
run(${CMAKE_COMMAND} -S ${SRC}/tests/fuzz -B ${BIN} -DCMAKE_CXX_COMPILER=${CLANGXX}
    -DCFGUARD_SOURCE_DIR=${SRC} -DCMAKE_BUILD_TYPE=RelWithDebInfo)
if(NOT TARGET)
  set(TARGET crtp_fuzz)
endif()
# Only the target run: each short run in the suite builds what it needs, and no run waits for
# the others' (the recording target alone compiles the IDL types and the DDS layer).
run(${CMAKE_COMMAND} --build ${BIN} --target ${TARGET} --parallel 2)
if(NOT MAX_LEN)
  set(MAX_LEN 31)
endif()
file(MAKE_DIRECTORY ${BIN}/corpus-${TARGET})
# Seeds (a ;-list of files) join the corpus: a JSON reader is reached from real documents.
foreach(seed IN LISTS SEEDS)
  file(COPY ${seed} DESTINATION ${BIN}/corpus-${TARGET})
endforeach()
if(SECONDS)
  set(bound -max_total_time=${SECONDS})
else()
  set(bound -runs=${RUNS})
endif()
run(${BIN}/${TARGET} ${bound} -max_len=${MAX_LEN} -seed=1 -artifact_prefix=${BIN}/
    ${BIN}/corpus-${TARGET})
# libFuzzer's closing line (inputs run, edges, corpus), whether it stopped on runs or time.
string(REGEX MATCH "#[0-9]+[ \t]+DONE[^\n]*" done "${last_err}")
if(done)
  message(STATUS "${TARGET}: ${done}")
endif()
