# SPDX-License-Identifier: Apache-2.0
# cmake -DCMD="exe;args" [-DPRODUCER="exe;args"] -DACTUAL=out -DEXPECTED=golden
#       -P run_and_compare.cmake
# Runs CMD (fed by PRODUCER's stdout, when given) with stdout to ACTUAL, fails on a non-zero
# exit or any difference from EXPECTED (printed as a unified diff: a numeric change shows in
# review, not as silence).
if(PRODUCER)
  execute_process(COMMAND ${PRODUCER} COMMAND ${CMD} OUTPUT_FILE ${ACTUAL} ERROR_VARIABLE err
                  RESULTS_VARIABLE rcs)
else()
  execute_process(COMMAND ${CMD} OUTPUT_FILE ${ACTUAL} ERROR_VARIABLE err RESULTS_VARIABLE rcs)
endif()
foreach(rc IN LISTS rcs)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rcs}): ${PRODUCER} | ${CMD}\n${err}")
  endif()
endforeach()
message(STATUS "${err}")
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${ACTUAL} ${EXPECTED} RESULT_VARIABLE same)
if(NOT same EQUAL 0)
  execute_process(COMMAND diff -u ${EXPECTED} ${ACTUAL} OUTPUT_VARIABLE d)
  string(SUBSTRING "${d}" 0 6000 d)
  message(FATAL_ERROR "output differs from ${EXPECTED}:\n${d}\n"
                      "If the change is intended, copy ${ACTUAL} over the golden file.")
endif()
