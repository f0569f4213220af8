# SPDX-License-Identifier: Apache-2.0
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(unit)
add_subdirectory(tools)
if(CFGUARD_BUILD_SERVICES)
  add_subdirectory(replay)
  add_subdirectory(real)
endif()
if(CFGUARD_BUILD_SERVICES AND CFGUARD_BUILD_GATEWAY)
  add_subdirectory(firmware)
endif()
add_subdirectory(build)

# The libFuzzer targets (tests/fuzz/targets.cmake): built with clang in a tree of its own, each
# run briefly here; `deploy/test.sh --fuzz SECONDS` runs them longer. One tree, built once:
# RESOURCE_LOCK.
find_program(CFGUARD_CLANGXX NAMES clang++ clang++-14)
if(CFGUARD_BUILD_GATEWAY AND CFGUARD_CLANGXX)
  set(FUZZ_SRC ${PROJECT_SOURCE_DIR})
  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/targets.cmake)
  foreach(target IN LISTS CFGUARD_FUZZ_TARGETS)
    string(REGEX REPLACE "_fuzz$" "" short ${target})
    string(REPLACE "usd_log" "usdlog" short ${short})
    add_test(NAME integration.${short}_fuzz_short_run
      COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DBIN=${CMAKE_CURRENT_BINARY_DIR}/fuzz
              -DCLANGXX=${CFGUARD_CLANGXX} -DRUNS=${${target}_RUNS} -DTARGET=${target}
              -DMAX_LEN=${${target}_MAX_LEN} "-DSEEDS=${${target}_SEEDS}"
              -P ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.cmake)
    # PROCESSORS 2: its clang build runs on both cores (run_fuzz.cmake, --parallel 2), and a
    # loop test beside it (chaos, the browser, security) starved and failed in CI.
    set_tests_properties(integration.${short}_fuzz_short_run PROPERTIES LABELS integration
                         TIMEOUT 900 RESOURCE_LOCK fuzz_tree PROCESSORS 2)
  endforeach()
elseif(CFGUARD_BUILD_GATEWAY)
  message(STATUS "cfguard: clang++ not found; the fuzz targets are not built")
endif()
if(CFGUARD_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# `cfguard link` against `cfguard-sim serve`: two processes on loopback.
if(CFGUARD_BUILD_GATEWAY AND CFGUARD_BUILD_SERVICES)
  add_test(NAME integration.link_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/link_cli_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios/hover.json)
  set_tests_properties(integration.link_cli PROPERTIES LABELS integration TIMEOUT 60)
endif()

# The whole loop over DDS: simulator, gateway, detectors and arbiter as separate processes, on
# a DDS domain of their own (tests that use DDS take domains 40-99, one each).
if(CFGUARD_BUILD_GATEWAY AND CFGUARD_BUILD_SERVICES)
  # The tests that run real-time loops of several processes take the lock "realtime_loop":
  # they never overlap one another (on 2 cores two such loops starve each other), while the
  # rest of the suite runs beside them.
  add_test(NAME integration.dds_loop
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_loop_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.dds_loop PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS "integration;tsan" TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=61")
  # Under --tsan the whole loop runs as instrumented processes: the gateway's bridges and
  # ticker, the detectors' and the arbiter's DDS callbacks.
  set_property(GLOBAL APPEND PROPERTY CFGUARD_TSAN_TARGETS cfguard-sim cfguard-gateway
                                                         cfguard-residual cfguard-outage
                                                         cfguard-arbiter)
  add_test(NAME integration.dds_restart
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_restart_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.dds_restart PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration TIMEOUT 120
                       ENVIRONMENT "CFGUARD_DOMAIN=62")
  add_test(NAME integration.velocity_observer
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/velocity_observer_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.velocity_observer PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration TIMEOUT 120
                       ENVIRONMENT "CFGUARD_DOMAIN=75")
  add_test(NAME integration.dds_stock
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_stock_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.dds_stock PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration TIMEOUT 120
                       ENVIRONMENT "CFGUARD_DOMAIN=68")
  add_test(NAME integration.dds_stock_outage
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_stock_outage_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.dds_stock_outage PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration
                       TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=81")
  add_test(NAME integration.fleet_station
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/fleet_station_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios stock)
  set_tests_properties(integration.fleet_station PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=76")
  add_test(NAME integration.fleet_station_extension
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/fleet_station_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios extension)
  set_tests_properties(integration.fleet_station_extension PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=79")
  add_test(NAME integration.fleet_noise
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/fleet_noise_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios extension)
  set_tests_properties(integration.fleet_noise PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=50")
  add_test(NAME integration.fleet_noise_stock
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/fleet_noise_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios stock)
  set_tests_properties(integration.fleet_noise_stock PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=51")
  add_test(NAME integration.fleet_radio
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/fleet_radio_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.fleet_radio PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=78")
  # Neighbours that make room: two vehicles flying at a descending one hold 0.8 m or more away.
  add_test(NAME integration.fleet_room
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/fleet_room_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config)
  set_tests_properties(integration.fleet_room PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=70")
  add_test(NAME integration.dds_stock_residual
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_stock_residual_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.dds_stock_residual PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=77")
  add_test(NAME integration.dds_stock_rules
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_stock_rules_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios ${PROJECT_SOURCE_DIR}/config)
  set_tests_properties(integration.dds_stock_rules PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=96")
  # No false silences (issue of Fast DDS 2.9's reader deadline): the demo lab and ten vehicles.
  add_test(NAME integration.silence
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/silence_test.sh ${PROJECT_BINARY_DIR}/bin
            ${PROJECT_SOURCE_DIR}/config 2 30)
  set_tests_properties(integration.silence PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration
                       TIMEOUT 400 ENVIRONMENT "CFGUARD_DOMAIN=87")
  # Chaos: kills, a stopped detector and a lossy, corrupting link around a 3-vehicle lab.
  add_test(NAME integration.chaos
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/chaos_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR}/config)
  set_tests_properties(integration.chaos PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS "integration;chaos" TIMEOUT 180 ENVIRONMENT "CFGUARD_DOMAIN=97")
  add_test(NAME integration.detector_deaf
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/detector_deaf_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.detector_deaf PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=88")
  add_test(NAME integration.readme
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/readme_test.sh ${PROJECT_SOURCE_DIR}
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/../shared/data/real-flights)
  set_tests_properties(integration.readme PROPERTIES LABELS integration TIMEOUT 180)
  # The demo as a user runs it (domain 0 and the lab file's ports, as shipped).
  add_test(NAME integration.demo
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/demo_test.sh ${PROJECT_SOURCE_DIR}
            ${PROJECT_BINARY_DIR})
  set_tests_properties(integration.demo PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration
                       TIMEOUT 300)
  add_test(NAME integration.help
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/help_test.sh ${PROJECT_BINARY_DIR}/bin)
  set_tests_properties(integration.help PROPERTIES LABELS integration TIMEOUT 120)
  add_test(NAME integration.gateway_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/gateway_cli_test.sh ${PROJECT_BINARY_DIR}/bin)
  set_tests_properties(integration.gateway_cli PROPERTIES LABELS integration TIMEOUT 120
                       ENVIRONMENT "CFGUARD_DOMAIN=86")
  # The official Python client through the gateway's relay (skipped without cflib), with the
  # extension and on stock firmware.
  foreach(mode IN ITEMS extension stock)
    if(mode STREQUAL "stock")
      set(suffix _stock)
      set(port 29881)
      set(domain 83)
    else()
      set(suffix "")
      set(port 29880)
      set(domain 82)
    endif()
    add_test(NAME integration.relay_cflib${suffix}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/relay_cflib_test.sh
              ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios
              ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/../shared/tools/cflib ${mode}
              ${port})
    set_tests_properties(integration.relay_cflib${suffix} PROPERTIES RESOURCE_LOCK realtime_loop
                         LABELS integration TIMEOUT 150 SKIP_RETURN_CODE 77
                         ENVIRONMENT "CFGUARD_DOMAIN=${domain}")
  endforeach()
  # The Lighthouse memory fixture of the crtp unit tests is what cflib packs (no network).
  add_test(NAME interop.lighthouse_memory_cflib
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/lighthouse_memory/check_cflib.sh
            ${PROJECT_SOURCE_DIR}/../shared/tools/cflib)
  set_tests_properties(interop.lighthouse_memory_cflib PROPERTIES LABELS unit TIMEOUT 60
                       SKIP_RETURN_CODE 77)
  # Two hosts in network namespaces the test creates (needs root; skipped without).
  add_test(NAME integration.multihost
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/multihost_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios
            ${PROJECT_SOURCE_DIR}/config/qos/cfguard.xml)
  set_tests_properties(integration.multihost PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration
                       TIMEOUT 120 SKIP_RETURN_CODE 77 ENVIRONMENT "CFGUARD_DOMAIN=69")
  # Discovery through a discovery server the lab runs as one of its services.
  add_test(NAME integration.discovery_server
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/discovery_server_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.discovery_server PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS integration TIMEOUT 120 ENVIRONMENT "CFGUARD_DOMAIN=71")
  # Same-host telemetry over shared memory with the shipped default profile.
  add_test(NAME integration.shared_memory
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/shared_memory_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.shared_memory PROPERTIES LABELS integration TIMEOUT 60
                       ENVIRONMENT "CFGUARD_DOMAIN=73")
  # A detector stopped for 0.3 s at 50 vehicles catches up again (the profile's queue sizes).
  add_test(NAME integration.stall_recovery
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/stall_recovery_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_BINARY_DIR}/bench)
  set_tests_properties(integration.stall_recovery PROPERTIES RUN_SERIAL TRUE LABELS integration
                       TIMEOUT 90 ENVIRONMENT "CFGUARD_DOMAIN=74")
  add_test(NAME integration.recorder
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/recorder_test.sh
            ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/config/scenarios)
  set_tests_properties(integration.recorder PROPERTIES RESOURCE_LOCK realtime_loop LABELS integration TIMEOUT 120
                       ENVIRONMENT "CFGUARD_DOMAIN=65;REPLAY_DOMAIN=67")
endif()

# The dashboard in headless Chromium (Debian's) driven by playwright-core from the page's own
# npm lock file, against the demo lab on a test domain and ports. Screenshots go to
# tests/artefacts/browser in the build tree.
if(TARGET dashboard_web AND TARGET cfguard-gateway)
  add_test(NAME browser.dashboard
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/dashboard_test.sh ${PROJECT_BINARY_DIR}/bin
            ${PROJECT_SOURCE_DIR}/config ${CFGUARD_DASHBOARD_NODE_MODULES}
            ${CMAKE_CURRENT_BINARY_DIR}/artefacts/browser 29580 29590)
  set_tests_properties(browser.dashboard PROPERTIES RESOURCE_LOCK realtime_loop
                       LABELS "browser;integration" TIMEOUT 180 ENVIRONMENT "CFGUARD_DOMAIN=92")
endif()

# cfguard up as a process supervisor (no DDS involved).
if(CFGUARD_BUILD_SERVICES)
  add_test(NAME integration.up
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/up_test.sh ${PROJECT_BINARY_DIR}/bin)
  set_tests_properties(integration.up PROPERTIES LABELS integration TIMEOUT 60)
  # The Debian package: built, installed with dpkg, its units' commands run, removed and purged
  # (as root; it installs into /usr, /etc and /var/lib, and takes them away again).
  if(CFGUARD_BUILD_GATEWAY)
    # DDS-Security: a secured lab against forged overrides and faults, an intruding detector
    # identity, an unauthenticated reader and a loopback capture (as root).
    add_test(NAME integration.security
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/security_test.sh
              ${PROJECT_BINARY_DIR}/bin ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR}/config)
    set_tests_properties(integration.security PROPERTIES LABELS integration TIMEOUT 180
                         RESOURCE_LOCK realtime_loop ENVIRONMENT "CFGUARD_DOMAIN=99")
    add_test(NAME deploy.package
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/package_test.sh ${PROJECT_BINARY_DIR})
    set_tests_properties(deploy.package PROPERTIES LABELS deploy TIMEOUT 300
                         RESOURCE_LOCK realtime_loop ENVIRONMENT "CFGUARD_DOMAIN=98")
  endif()
endif()

# Interop: an Eclipse Cyclone DDS peer, from the same .idl files, against the cfguard services.
if(CFGUARD_BUILD_SERVICES)
  find_package(CycloneDDS QUIET)
  if(CycloneDDS_FOUND)
    add_subdirectory(interop)
    add_test(NAME integration.cyclone_interop
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/cyclone_interop_test.sh
              ${PROJECT_BINARY_DIR}/bin ${PROJECT_BINARY_DIR}/tests/cyclone_peer
              ${CMAKE_CURRENT_SOURCE_DIR}/interop/cyclone_lo.xml)
    set_tests_properties(integration.cyclone_interop PROPERTIES LABELS integration TIMEOUT 60
                         ENVIRONMENT "CFGUARD_DOMAIN=64")
  else()
    message(STATUS "cfguard: Cyclone DDS not found; the interop test is not built")
  endif()
endif()

# What `deploy/test.sh --tsan` builds: the binaries of the tests labelled tsan.
get_property(tsan_targets GLOBAL PROPERTY CFGUARD_TSAN_TARGETS)
add_custom_target(tsan_tests)
if(tsan_targets)
  add_dependencies(tsan_tests ${tsan_targets})
endif()
