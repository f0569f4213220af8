# SPDX-License-Identifier: Apache-2.0
# cmake -DCFGUARD=exe -DSUITE=name -DSOURCE=repo -DOUT=dir -DMATCH="re;re" -P evaluate_twice.cmake
# Runs `cfguard evaluate` of a suite twice with the same seed (on 1 and on 2 jobs): the JSON
# must be byte-identical, contain every MATCH regex, and the report and its plots must exist.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
foreach(jobs 1 2)
  execute_process(
    COMMAND ${CFGUARD} evaluate --suite ${SUITE} --suites-dir ${SOURCE}/config/suites --runs 2
            --seed 5 --jobs ${jobs} --json ${OUT}/jobs${jobs}.json --report ${OUT}/report.md
            --no-progress
    OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cfguard evaluate failed (${rc}):\n${out}\n${err}")
  endif()
endforeach()
message(STATUS "${out}${err}")
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT}/jobs1.json ${OUT}/jobs2.json
                RESULT_VARIABLE same)
if(NOT same EQUAL 0)
  message(FATAL_ERROR "the same seed gave different results on 1 and 2 jobs")
endif()
file(READ ${OUT}/jobs1.json json)
foreach(re ${MATCH})
  if(NOT json MATCHES "${re}")
    message(FATAL_ERROR "the JSON lacks /${re}/:\n${json}")
  endif()
endforeach()
file(READ ${OUT}/report.md md)
if(NOT md MATCHES "\\| cell \\| runs \\|")
  message(FATAL_ERROR "the report has no table:\n${md}")
endif()
file(GLOB svgs ${OUT}/report-*.svg)
list(LENGTH svgs n)
if(PLOTS AND NOT n EQUAL PLOTS)
  message(FATAL_ERROR "expected ${PLOTS} plots beside the report, found ${n}")
endif()
