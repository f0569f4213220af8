# SPDX-License-Identifier: Apache-2.0
add_subdirectory(security)
add_subdirectory(dds)
add_subdirectory(wire)
add_subdirectory(recorder)
add_subdirectory(tools)
if(TARGET cfguard::sim)
  add_subdirectory(evaluate)  # needs the simulator
endif()
add_subdirectory(cli)
add_subdirectory(detectors)
add_subdirectory(arbiter)
add_subdirectory(unbalance)
add_subdirectory(dashboard)
