# SPDX-License-Identifier: Apache-2.0
# Pure algorithms: no DDS, no I/O, no clocks. One library per concern.

# The vocabulary of a fault action (plan.hpp): header only, so the CRTP codec and the plan's
# executors carry actions and setpoints without linking the arbiter.
add_library(core_plan INTERFACE)
add_library(cfguard::core_plan ALIAS core_plan)
target_include_directories(core_plan INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# Signal processing of thesis 2.6, 4.1, 4.2: filters, NIS, CUSUM.
cfguard_add_library(core_signal
  SOURCES src/biquad.cpp src/nis.cpp src/cusum.cpp
  PUBLIC_DEPS Eigen3::Eigen)
target_include_directories(core_signal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

# Detectors of thesis 4.2 and 4.4 and the multi-vehicle engine that runs them.
cfguard_add_library(core_detect
  SOURCES src/run_test.cpp src/residual_detector.cpp src/outage_monitor.cpp src/user_rules.cpp
          src/deck_monitor.cpp src/station_monitor.cpp
          src/detector_config.cpp src/detector_engine.cpp
  PUBLIC_DEPS cfguard::core_signal)

# Decisions of thesis 4.3, 4.4 and Algorithm 4: strategies, PID, arbiter.
cfguard_add_library(core_arbiter
  SOURCES src/pid.cpp src/emergency_strategy.cpp src/arbiter_phases.cpp src/arbiter.cpp
          src/drag_observer.cpp src/fleet_correlator.cpp src/room_maker.cpp
  PUBLIC_DEPS cfguard::core_signal)

# The propeller-unbalance EKF of thesis 4.5 and its per-vehicle bank.
cfguard_add_library(core_unbalance
  SOURCES src/unbalance_ekf.cpp
  PUBLIC_DEPS cfguard::core_signal)

# config/detectors.json -> DetectorConfig, with JSON-pointer errors.
cfguard_add_library(core_config
  SOURCES src/config_json.cpp
  PUBLIC_DEPS cfguard::core_detect cfguard::core_arbiter cfguard::core_unbalance
              nlohmann_json::nlohmann_json)

# The Crazyflie uSD-card event log: bytes in, records out.
cfguard_add_library(core_usdlog SOURCES src/usd_log.cpp)
target_include_directories(core_usdlog PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The Crazyflie's on-board estimator (thesis 2.7, reference §9-10): the error-state EKF, the
# Lighthouse V2 sweep model and outlier filter. The simulator flies it on board; `cfguard
# estimate` runs it on a real flight's IMU and sweeps; the gateway predicts a stock vehicle's
# logged angles with its model (host_residual).
cfguard_add_library(core_estimate
  SOURCES src/onboard_ekf.cpp src/lighthouse_model.cpp src/host_estimator.cpp
          src/mocap_alignment.cpp src/host_residual.cpp
  PUBLIC_DEPS Eigen3::Eigen)
target_include_directories(core_estimate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
