# SPDX-License-Identifier: Apache-2.0
# cmake -DPRODUCER="exe;args" -DCONSUMER="exe;args" -DMATCH=regex -P pipe_and_match.cmake
# Runs PRODUCER | CONSUMER; fails on a non-zero exit or when stdout does not match MATCH.
execute_process(COMMAND ${PRODUCER} COMMAND ${CONSUMER}
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULTS_VARIABLE rcs)
foreach(rc IN LISTS rcs)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pipeline failed (${rcs}):\n${err}")
  endif()
endforeach()
message(STATUS "${out}${err}")
if(NOT out MATCHES "${MATCH}")
  message(FATAL_ERROR "output does not match '${MATCH}':\n${out}")
endif()
