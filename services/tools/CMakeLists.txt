# SPDX-License-Identifier: Apache-2.0
# The DDS tools of the cfguard CLI: echo (one JSON line per sample) and watch (live status and
# a timeline per vehicle).
# Every wire type as JSON: what `cfguard echo` prints and what the dashboard sends.
cfguard_add_library(msg_json
  SOURCES msg_json.cpp
  PUBLIC_DEPS cfguard::dds cfguard::wire nlohmann_json::nlohmann_json)
target_include_directories(msg_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(cli_dds
  SOURCES dds_tools.cpp recording_input.cpp export_command.cpp replay_command.cpp
          whatif_command.cpp
  PUBLIC_DEPS cfguard::msg_json cfguard::dds cfguard::wire cfguard::recording cfguard::cli_commands nlohmann_json::nlohmann_json
  PRIVATE_DEPS spdlog::spdlog)
target_include_directories(cli_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
