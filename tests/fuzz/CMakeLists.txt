# SPDX-License-Identifier: Apache-2.0
# A standalone tree so the fuzzer can be built with clang whatever compiler the project uses:
# cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCFGUARD_SOURCE_DIR=<repo>
cmake_minimum_required(VERSION 3.25)
project(cfguard_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer)")
endif()
set(src ${CFGUARD_SOURCE_DIR}/gateway/crtp/src)
add_executable(crtp_fuzz crtp_fuzz.cpp ${src}/packet.cpp ${src}/log.cpp ${src}/setpoint.cpp
                         ${src}/app.cpp ${src}/commands.cpp)
target_include_directories(crtp_fuzz PRIVATE ${CFGUARD_SOURCE_DIR}/gateway/crtp/include
                                             ${CFGUARD_SOURCE_DIR}/core/include)
target_compile_options(crtp_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(crtp_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

add_executable(usd_log_fuzz usd_log_fuzz.cpp ${CFGUARD_SOURCE_DIR}/core/src/usd_log.cpp)
target_include_directories(usd_log_fuzz PRIVATE ${CFGUARD_SOURCE_DIR}/core/include)
target_compile_options(usd_log_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(usd_log_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# The JSON that users write: the detectors config and the JSON lines of detect/arbitrate/unbalance.
file(GLOB core_sources ${CFGUARD_SOURCE_DIR}/core/src/*.cpp)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
add_executable(json_fuzz json_fuzz.cpp ${core_sources}
                         ${CFGUARD_SOURCE_DIR}/services/cli/jsonl_input.cpp)
target_include_directories(json_fuzz PRIVATE ${CFGUARD_SOURCE_DIR}/core/include
                                             ${CFGUARD_SOURCE_DIR}/services/cli)
target_link_libraries(json_fuzz PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_options(json_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(json_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# The scenario, suite and lab loaders, fed from the shipped files (seeds) and reaching them (the
# suites' scenarios, the labs' scenario paths) under this tree's config/.
add_executable(loaders_fuzz loaders_fuzz.cpp ${core_sources}
                            ${CFGUARD_SOURCE_DIR}/gateway/sim/src/scenario.cpp
                            ${CFGUARD_SOURCE_DIR}/services/evaluate/src/suite.cpp
                            ${CFGUARD_SOURCE_DIR}/services/cli/lab_file.cpp)
target_include_directories(loaders_fuzz PRIVATE ${CFGUARD_SOURCE_DIR}/core/include
                                                ${CFGUARD_SOURCE_DIR}/gateway/sim/include
                                                ${CFGUARD_SOURCE_DIR}/services/evaluate/include
                                                ${CFGUARD_SOURCE_DIR}/services/cli)
target_compile_definitions(loaders_fuzz PRIVATE CFGUARD_SOURCE_DIR="${CFGUARD_SOURCE_DIR}")
target_link_libraries(loaders_fuzz PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_options(loaders_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(loaders_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# What `cfguard export` makes of a recording: the SQLite reader, the CDR decoding of every topic
# and the JSON lines, on the shipped IDL types (generated here by fastddsgen, as in the build).
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
include(${CFGUARD_SOURCE_DIR}/cmake/fastdds_generate.cmake)
fastdds_generate(fuzz_idl
  IDLS ${CFGUARD_SOURCE_DIR}/idl/common.idl ${CFGUARD_SOURCE_DIR}/idl/telemetry.idl
       ${CFGUARD_SOURCE_DIR}/idl/fault.idl ${CFGUARD_SOURCE_DIR}/idl/override.idl
  INCLUDE_DIRS ${CFGUARD_SOURCE_DIR}/idl)
add_executable(recording_fuzz recording_fuzz.cpp ${core_sources}
                              ${CFGUARD_SOURCE_DIR}/services/tools/export_command.cpp
                              ${CFGUARD_SOURCE_DIR}/services/tools/recording_input.cpp
                              ${CFGUARD_SOURCE_DIR}/services/cli/jsonl_input.cpp
                              ${CFGUARD_SOURCE_DIR}/services/recorder/src/recording.cpp
                              ${CFGUARD_SOURCE_DIR}/services/dds/src/participant.cpp
                              ${CFGUARD_SOURCE_DIR}/services/dds/src/writer.cpp
                              ${CFGUARD_SOURCE_DIR}/services/dds/src/reader.cpp
                              ${CFGUARD_SOURCE_DIR}/services/dds/src/cdr.cpp
                              ${CFGUARD_SOURCE_DIR}/services/runtime/layout.cpp
                              ${CFGUARD_SOURCE_DIR}/services/security/security.cpp
                              ${CFGUARD_SOURCE_DIR}/services/wire/src/wire.cpp)
target_include_directories(recording_fuzz PRIVATE ${CFGUARD_SOURCE_DIR}/core/include
                                                  ${CFGUARD_SOURCE_DIR}/services/tools
                                                  ${CFGUARD_SOURCE_DIR}/services/cli
                                                  ${CFGUARD_SOURCE_DIR}/services/recorder/include
                                                  ${CFGUARD_SOURCE_DIR}/services/dds/include
                                                  ${CFGUARD_SOURCE_DIR}/services/runtime
                                                  ${CFGUARD_SOURCE_DIR}/services/security
                                                  ${CFGUARD_SOURCE_DIR}/services/wire/include)
# The participant's shipped files (services/runtime/layout.hpp): the source tree's, as in a build.
target_compile_definitions(recording_fuzz PRIVATE
  CFGUARD_INSTALL_BINDIR="/usr/bin" CFGUARD_INSTALL_SYSCONFDIR="/etc/cfguard"
  CFGUARD_INSTALL_DATADIR="/usr/share/cfguard"
  CFGUARD_SOURCE_CONFIG_DIR="${CFGUARD_SOURCE_DIR}/config" CFGUARD_BUILD_WEB_ROOT="")
find_package(OpenSSL 3 REQUIRED)
target_link_libraries(recording_fuzz PRIVATE fuzz_idl SQLite::SQLite3 spdlog::spdlog
                                             Eigen3::Eigen nlohmann_json::nlohmann_json
                                             OpenSSL::Crypto)
target_compile_options(recording_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(recording_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
