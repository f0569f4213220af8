# SPDX-License-Identifier: Apache-2.0
# Interop with Eclipse Cyclone DDS (Debian's cyclonedds-dev, C API): a peer built from the same
# .idl files by Cyclone's idlc.
enable_language(C)
idlc_generate(TARGET cfguard_idl_cyclone
  FILES ${PROJECT_SOURCE_DIR}/idl/common.idl ${PROJECT_SOURCE_DIR}/idl/telemetry.idl
        ${PROJECT_SOURCE_DIR}/idl/fault.idl ${PROJECT_SOURCE_DIR}/idl/override.idl
  INCLUDES ${PROJECT_SOURCE_DIR}/idl
  DEFAULT_EXTENSIBILITY final)
add_executable(cyclone_peer cyclone_peer.c)
target_link_libraries(cyclone_peer PRIVATE cfguard_idl_cyclone CycloneDDS::ddsc)
set_target_properties(cyclone_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
