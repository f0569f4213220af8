# SPDX-License-Identifier: Apache-2.0
# What every cfguard program shares. Added before gateway/: the simulator's program uses it too.

# The stop flag, the stall watch and the config file, without DDS (runtime.hpp).
cfguard_add_library(runtime
  SOURCES runtime.cpp
  PUBLIC_DEPS cfguard::core_config)
target_include_directories(runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# Where the shipped files are, installed or in the trees (layout.hpp): the install paths are
# the top-level GNUInstallDirs ones, which deploy/package.sh packages.
set(CFGUARD_DASHBOARD_WEB_ROOT ${PROJECT_BINARY_DIR}/share/dashboard CACHE PATH
    "Where the built dashboard page goes (cfguard-dashboard --web-root's default in the build tree)")
cfguard_add_library(layout SOURCES layout.cpp)
target_include_directories(layout PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(layout PRIVATE
  CFGUARD_INSTALL_BINDIR="${CMAKE_INSTALL_FULL_BINDIR}"
  CFGUARD_INSTALL_SYSCONFDIR="${CMAKE_INSTALL_FULL_SYSCONFDIR}/cfguard"
  CFGUARD_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/cfguard"
  CFGUARD_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  CFGUARD_BUILD_WEB_ROOT="${CFGUARD_DASHBOARD_WEB_ROOT}")

if(CFGUARD_BUILD_SERVICES)
  # The DDS command-line options of every program on the domain.
  cfguard_add_library(dds_options
    SOURCES dds_options.cpp
    PUBLIC_DEPS cfguard::dds
    PRIVATE_DEPS CLI11::CLI11)
  target_include_directories(dds_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

  # A DDS service's start-up (options, config, participant), its heartbeat's vehicle list and
  # the unwrapping of its readers and writers (service.hpp).
  cfguard_add_library(service_runtime
    SOURCES service.cpp
    PUBLIC_DEPS cfguard::runtime cfguard::dds cfguard::dds_options cfguard::core_config
    PRIVATE_DEPS cfguard::wire CLI11::CLI11 spdlog::spdlog Threads::Threads)
endif()
