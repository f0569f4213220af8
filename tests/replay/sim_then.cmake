# SPDX-License-Identifier: Apache-2.0
# cmake -DSIM=cfguard-sim -DSCENARIO=f.json -DDURATION=s -DOUT=dir -DCFGUARD=cfguard
#       -DSUBCOMMAND=unbalance -DMATCH=regex [-DARGS=a;b] -P sim_then.cmake
# Flies a scenario with cfguard-sim, then runs `cfguard SUBCOMMAND [ARGS]` on its telemetry and
# matches the output.
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${SIM} run --scenario ${SCENARIO} --duration ${DURATION} --out ${OUT}
                OUTPUT_VARIABLE summary ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cfguard-sim failed (${rc}):\n${err}")
endif()
if(NOT summary MATCHES "\"crashed\":false")
  message(FATAL_ERROR "unexpected summary: ${summary}")
endif()
foreach(f telemetry.jsonl truth.csv)
  if(NOT EXISTS ${OUT}/${f})
    message(FATAL_ERROR "cfguard-sim wrote no ${OUT}/${f}")
  endif()
endforeach()
execute_process(COMMAND ${CFGUARD} ${SUBCOMMAND} --input ${OUT}/telemetry.jsonl ${ARGS}
                OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cfguard ${SUBCOMMAND} failed (${rc}):\n${err}")
endif()
message(STATUS "${summary}${out}${err}")
if(NOT out MATCHES "${MATCH}")
  message(FATAL_ERROR "output does not match '${MATCH}':\n${out}")
endif()
