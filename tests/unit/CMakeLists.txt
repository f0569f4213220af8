# SPDX-License-Identifier: Apache-2.0
cfguard_add_test(core_signal_test
  SOURCES core/biquad_test.cpp core/nis_test.cpp core/cusum_test.cpp core/nis_statistics_test.cpp
  LIBS cfguard::core_signal
  LABELS unit)

cfguard_add_test(core_detect_test
  SOURCES core/run_test_test.cpp core/residual_detector_test.cpp core/outage_monitor_test.cpp
          core/deck_user_test.cpp core/detector_engine_test.cpp core/evaluation_clock_test.cpp
          core/station_monitor_test.cpp core/fault_kind_test.cpp
          core/default_tuning_test.cpp
  LIBS cfguard::core_detect
  LABELS unit)

cfguard_add_test(core_arbiter_test
  SOURCES core/arbiter_test.cpp core/arbiter_phases_test.cpp core/emergency_strategy_test.cpp
          core/pid_test.cpp core/drag_observer_test.cpp core/fleet_correlator_test.cpp
          core/room_maker_test.cpp core/vehicle_table_test.cpp
  LIBS cfguard::core_arbiter
  LABELS unit)

cfguard_add_test(core_health_test
  SOURCES core/unbalance_ekf_test.cpp
  LIBS cfguard::core_unbalance
  LABELS unit)
target_include_directories(core_health_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)

cfguard_add_test(core_usdlog_test
  SOURCES core/usd_log_test.cpp
  LIBS cfguard::core_usdlog
  LABELS unit)
target_include_directories(core_usdlog_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)

cfguard_add_test(core_estimate_test
  SOURCES core/lighthouse_model_test.cpp core/host_estimator_test.cpp
          core/mocap_alignment_test.cpp core/host_residual_test.cpp
  LIBS cfguard::core_estimate
  LABELS unit)
target_include_directories(core_estimate_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)

cfguard_add_test(core_config_test
  SOURCES core/config_json_test.cpp
  LIBS cfguard::core_config
  LABELS unit)

if(CFGUARD_BUILD_SERVICES)
  cfguard_add_test(cli_detect_test
    SOURCES cli/jsonl_input_test.cpp cli/event_output_test.cpp cli/detect_command_test.cpp
            cli/arbitrate_unbalance_test.cpp cli/up_lab_test.cpp cli/import_command_test.cpp
    LIBS cfguard::cli_commands nlohmann_json::nlohmann_json
    LABELS unit)
  target_include_directories(cli_detect_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  cfguard_add_test(cli_estimate_test
    SOURCES cli/estimate_command_test.cpp cli/truth_command_test.cpp
    LIBS cfguard::cli_estimate nlohmann_json::nlohmann_json
    LABELS unit)
  target_compile_definitions(cli_detect_test PRIVATE
    CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(TARGET cfguard::evaluate)
  cfguard_add_test(evaluate_test
    SOURCES evaluate/evaluate_test.cpp evaluate/tune_test.cpp
    LIBS cfguard::evaluate nlohmann_json::nlohmann_json
    LABELS unit
    TIMEOUT 120)
  target_compile_definitions(evaluate_test PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(CFGUARD_BUILD_GATEWAY)
  cfguard_add_test(sim_test
    SOURCES sim/quadrotor_test.cpp sim/simulator_test.cpp sim/lighthouse_ekf_test.cpp
            sim/override_test.cpp sim/supervisor_test.cpp sim/thesis51_test.cpp
            sim/firmware_estimation_test.cpp sim/hl_commander_test.cpp
    LIBS cfguard::sim
    LABELS unit
    TIMEOUT 120)
  target_compile_definitions(sim_test PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(sim_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  cfguard_add_test(sim_crtp_test
    SOURCES sim/crtp_vehicle_test.cpp
    LIBS cfguard::sim_crtp
    LABELS unit)
endif()

if(CFGUARD_BUILD_GATEWAY)
  cfguard_add_test(crtp_test
    SOURCES crtp/crtp_test.cpp crtp/commands_test.cpp
    LIBS cfguard::crtp cfguard::core_arbiter
    LABELS unit)
  target_compile_definitions(crtp_test PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(CFGUARD_BUILD_GATEWAY)
  cfguard_add_test(link_test
    SOURCES link/uri_memory_test.cpp link/crazyradio_test.cpp
    LIBS cfguard::link
    LABELS unit)
  cfguard_add_test(profile_test
    SOURCES session/profile_test.cpp
    LIBS cfguard::session
    LABELS unit)
  cfguard_add_test(request_timer_test
    SOURCES session/request_timer_test.cpp
    LIBS cfguard::session
    LABELS unit)
  cfguard_add_test(relay_test
    SOURCES session/relay_test.cpp
    LIBS cfguard::session
    LABELS unit)
  cfguard_add_test(stock_override_test
    SOURCES session/stock_override_test.cpp
    LIBS cfguard::session
    LABELS unit)
  cfguard_add_test(session_test
    SOURCES ../integration/session_test.cpp
    LIBS cfguard::session cfguard::sim_crtp
    LABELS integration tsan
    TIMEOUT 120)
  cfguard_add_test(udp_link_test
    SOURCES ../integration/udp_link_test.cpp
    LIBS cfguard::link
    LABELS integration)
endif()

if(CFGUARD_BUILD_SERVICES)
  cfguard_add_test(dds_test
    SOURCES ../integration/dds_test.cpp
    LIBS cfguard::dds
    LABELS integration tsan
    TIMEOUT 60)
endif()

if(CFGUARD_BUILD_SERVICES)
  find_package(SQLite3 REQUIRED)
  cfguard_add_test(recording_test
    SOURCES services/recording_test.cpp
    LIBS cfguard::recorder_node SQLite::SQLite3
    LABELS unit tsan)
  cfguard_add_test(whatif_test
    SOURCES services/whatif_test.cpp
    LIBS cfguard::cli_dds
    LABELS unit)
  cfguard_add_test(wire_test
    SOURCES services/wire_test.cpp
    LIBS cfguard::wire
    LABELS unit)
  cfguard_add_test(stall_watch_test
    SOURCES services/stall_watch_test.cpp
    LIBS cfguard::runtime
    LABELS unit)
  cfguard_add_test(freshness_test
    SOURCES services/freshness_test.cpp
    LIBS cfguard::dds
    LABELS unit)
  cfguard_add_test(watch_line_test
    SOURCES services/watch_line_test.cpp
    LIBS cfguard::cli_dds
    LABELS unit)
  cfguard_add_test(security_test
    SOURCES services/security_test.cpp
    LIBS cfguard::security
    LABELS unit)
  cfguard_add_test(dashboard_test
    SOURCES services/dashboard_test.cpp
    LIBS cfguard::dashboard_view
    LABELS unit)
  cfguard_add_test(dashboard_server_test
    SOURCES services/dashboard_server_test.cpp
    LIBS cfguard::dashboard_server Boost::headers
    LABELS unit)
  cfguard_add_test(topics_test
    SOURCES services/topics_test.cpp
    LIBS cfguard::cli_dds
    LABELS integration)
  if(TARGET cfguard::cli_evaluate)
    cfguard_add_test(tune_command_test
      SOURCES cli/tune_command_test.cpp
      LIBS cfguard::cli_evaluate cfguard::cli_dds
      LABELS unit
      TIMEOUT 120)
  endif()
endif()

if(CFGUARD_BUILD_SERVICES AND CFGUARD_BUILD_GATEWAY)
  cfguard_add_test(reception_watch_test
    SOURCES services/reception_watch_test.cpp
    LIBS cfguard::arbiter_adapter
    LABELS unit)
  cfguard_add_test(service_adapter_test
    SOURCES services/service_adapter_test.cpp
    LIBS cfguard::detector_adapter cfguard::arbiter_adapter cfguard::gateway_bridge
         cfguard::unbalance_adapter
    LABELS unit)
  target_include_directories(service_adapter_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  cfguard_add_test(ticker_test
    SOURCES gateway/ticker_test.cpp
    LIBS cfguard::gateway_bridge
    LABELS unit tsan)
  cfguard_add_test(vehicle_bridge_test
    SOURCES gateway/vehicle_bridge_test.cpp
    LIBS cfguard::gateway_bridge cfguard::sim_crtp
    LABELS unit)
  target_compile_definitions(vehicle_bridge_test PRIVATE CFGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
