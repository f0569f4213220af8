# SPDX-License-Identifier: Apache-2.0
# The `cfguard` umbrella CLI. Its commands are libraries so tests drive them directly:
# cli_commands the ones on files and processes (detect, arbitrate, unbalance, import, up and
# their readers and writers); cli_estimate, cli_link, cli_evaluate, cli_dds those that need
# more.
cfguard_add_library(cli_commands
  SOURCES jsonl_input.cpp event_output.cpp command_io.cpp detect_command.cpp
          arbitrate_command.cpp unbalance_command.cpp lab_file.cpp up_command.cpp
          import_command.cpp security_command.cpp
  PUBLIC_DEPS cfguard::runtime cfguard::core_config cfguard::core_usdlog
  PRIVATE_DEPS nlohmann_json::nlohmann_json fmt::fmt cfguard::security)
target_include_directories(cli_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# `cfguard estimate`: the on-board EKF on a real flight's sensors, geometry from YAML.
find_package(yaml-cpp REQUIRED)
cfguard_add_library(cli_estimate SOURCES estimate_command.cpp geometry_yaml.cpp truth_command.cpp
  PUBLIC_DEPS cfguard::cli_commands cfguard::core_estimate cfguard::core_arbiter
  PRIVATE_DEPS yaml-cpp fmt::fmt)
target_include_directories(cli_estimate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(cfguard main.cpp)
target_link_libraries(cfguard PRIVATE cfguard::cli_commands cfguard::cli_estimate CLI11::CLI11 spdlog::spdlog cfguard::warnings
                                      cfguard::sanitize)
target_compile_definitions(cfguard PRIVATE CFGUARD_VERSION="${PROJECT_VERSION}")

# `cfguard link` needs the gateway's session (built with the gateway).
if(TARGET cfguard::session)
  cfguard_add_library(cli_link SOURCES link_command.cpp PUBLIC_DEPS cfguard::session)
  target_include_directories(cli_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(cfguard PRIVATE cfguard::cli_link)
  target_compile_definitions(cfguard PRIVATE CFGUARD_HAVE_LINK=1)
endif()

# `cfguard evaluate` flies the simulator in the loop.
if(TARGET cfguard::evaluate)
  cfguard_add_library(cli_evaluate SOURCES evaluate_command.cpp tune_command.cpp
    PUBLIC_DEPS cfguard::evaluate PRIVATE_DEPS cfguard::cli_commands)
  target_include_directories(cli_evaluate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(cfguard PRIVATE cfguard::cli_evaluate)
  target_compile_definitions(cfguard PRIVATE CFGUARD_HAVE_EVALUATE=1)
  if(TARGET cfguard::cli_dds)  # cfguard tune --recording reads recordings
    target_link_libraries(cli_evaluate PRIVATE cfguard::cli_dds)
    target_compile_definitions(cli_evaluate PRIVATE CFGUARD_HAVE_DDS=1)
  endif()
endif()

# `cfguard echo` and `cfguard watch` speak DDS.
if(TARGET cfguard::cli_dds)
  target_link_libraries(cfguard PRIVATE cfguard::cli_dds cfguard::dds_options)
  target_compile_definitions(cfguard PRIVATE CFGUARD_HAVE_DDS=1)
endif()
