# SPDX-License-Identifier: Apache-2.0
# The simulated Crazyflie: a library (physics, IMU, firmware controller, scenarios) and the
# cfguard-sim executable.
cfguard_add_library(sim
  SOURCES src/quadrotor.cpp src/imu.cpp src/controller.cpp src/complementary.cpp src/hl_planner.cpp
          src/scenario.cpp src/simulator.cpp src/simulator_supervision.cpp src/simulator_faults.cpp
          src/simulator_output.cpp src/supervisor.cpp
  PUBLIC_DEPS cfguard::core_config cfguard::core_estimate Eigen3::Eigen
  PRIVATE_DEPS cfguard::crtp nlohmann_json::nlohmann_json)
target_include_directories(sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The firmware side of CRTP over a simulated vehicle (what `cfguard-sim serve` puts on UDP).
cfguard_add_library(sim_crtp
  SOURCES src/crtp_vehicle.cpp src/crtp_vehicle_tables.cpp src/crtp_vehicle_log.cpp
          src/crtp_vehicle_params.cpp src/crtp_vehicle_memory.cpp src/crtp_vehicle_setpoints.cpp
          src/serve.cpp
  PUBLIC_DEPS cfguard::sim cfguard::crtp cfguard::link)

add_executable(cfguard-sim src/main.cpp)
target_link_libraries(cfguard-sim PRIVATE cfguard::sim cfguard::sim_crtp cfguard::runtime CLI11::CLI11
                                          cfguard::warnings cfguard::sanitize)
