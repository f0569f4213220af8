# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
project(cfguard VERSION 0.1.0 LANGUAGES CXX)

option(CFGUARD_BUILD_SERVICES "Build services/ (needs Fast DDS for the DDS services)" ON)
option(CFGUARD_BUILD_GATEWAY "Build gateway/ (the simulator; needs CLI11)" ON)
option(CFGUARD_BUILD_TESTS "Build the test suite" ON)
option(CFGUARD_BUILD_BENCH "Build the Google Benchmark programs in tests/bench" ON)
set(CFGUARD_SANITIZE "" CACHE STRING "Comma-separated sanitizers, e.g. address,undefined")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# The package's layout (deploy/package.sh): /usr/bin, /etc/cfguard, /usr/share/cfguard. The
# programs compare where they run with these paths to find their shipped files (layout.hpp).
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()
include(GNUInstallDirs)

include(cmake/cfguard_helpers.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)

if(CFGUARD_BUILD_SERVICES OR CFGUARD_BUILD_GATEWAY)
  find_package(CLI11 2.1 REQUIRED)
endif()
if(CFGUARD_BUILD_SERVICES)
  find_package(spdlog 1.10 REQUIRED)
  # Target names as in Fast DDS 2.9: plain `fastrtps` and `fastcdr`.
  find_package(fastcdr REQUIRED)
  find_package(fastrtps 2.9 REQUIRED)
  message(STATUS "cfguard: Fast DDS ${fastrtps_VERSION}, Fast CDR ${fastcdr_VERSION}")
  # Asio and Beast (header-only) for the dashboard's HTTP and WebSocket server.
  find_package(Boost 1.74 REQUIRED)
  find_package(Threads REQUIRED)
  # DDS-Security's PKI (services/security): keys, certificates, signed documents.
  find_package(OpenSSL 3 REQUIRED)
endif()

add_subdirectory(core)
add_subdirectory(services/runtime)  # every program's stop flag and config file, DDS or not
if(CFGUARD_BUILD_GATEWAY)
  add_subdirectory(gateway)
endif()
if(CFGUARD_BUILD_SERVICES)
  add_subdirectory(idl)
  add_subdirectory(services)
endif()
if(CFGUARD_BUILD_SERVICES AND CFGUARD_BUILD_GATEWAY)
  add_subdirectory(gateway/app)  # cfguard-gateway: the vehicle session on DDS
  include(cmake/cfguard_package.cmake)  # cmake --install, and the Debian package
endif()
if(CFGUARD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
