# SPDX-License-Identifier: Apache-2.0
# What `cmake --install` puts where, and the Debian package of it (deploy/package.sh runs
# `cpack -G DEB`): the programs in /usr/bin, the editable configs in /etc/cfguard (conffiles),
# the shipped data in /usr/share/cfguard, the docs in /usr/share/doc/cfguard, the systemd units
# (one template per program, from deploy/systemd/) and the Crazyradio's udev rule.
set(cfguard_programs cfguard cfguard-gateway cfguard-residual cfguard-outage cfguard-deck
    cfguard-unbalance cfguard-arbiter cfguard-recorder cfguard-dashboard cfguard-sim)
install(TARGETS ${cfguard_programs} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

set(etc ${CMAKE_INSTALL_FULL_SYSCONFDIR}/cfguard)
set(share ${CMAKE_INSTALL_DATADIR}/cfguard)
install(FILES config/detectors.json DESTINATION ${etc})
install(DIRECTORY config/qos/ DESTINATION ${etc}/qos)
install(FILES config/detectors.schema.json config/lab.schema.json config/scenario.schema.json
              config/suite.schema.json DESTINATION ${share})
# The demo lab as in the tree, beside its scenarios: cfguard up --config
# /usr/share/cfguard/lab-sim.json runs it from the installed files.
install(FILES config/lab-sim.json config/lab-sim-station.json config/lab-sim-room.json
              config/arbiter-sim.json config/arbiter-sim-room.json DESTINATION ${share})
install(DIRECTORY config/scenarios config/suites config/examples DESTINATION ${share})
if(TARGET dashboard_web)
  install(DIRECTORY ${CFGUARD_DASHBOARD_WEB_ROOT}/ DESTINATION ${share}/dashboard)
endif()
install(FILES README.md deploy/debian/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES deploy/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME deploy.md)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
install(FILES deploy/udev/60-cfguard-crazyradio.rules DESTINATION lib/udev/rules.d)

# One unit per program from one template: NAME, the lab process it runs (--exec), what it is,
# its supplementary groups.
set(units_dir ${PROJECT_BINARY_DIR}/systemd)
function(cfguard_unit name exec what groups)
  set(NAME ${name})
  set(EXEC ${exec})
  set(WHAT ${what})
  set(GROUPS ${groups})
  configure_file(deploy/systemd/cfguard-service@.service.in
                 ${units_dir}/cfguard-${name}@.service @ONLY)
endfunction()
cfguard_unit(gateway cfguard-gateway "gateway: the vehicles' radio links on DDS" plugdev)
cfguard_unit(residual cfguard-residual "residual detector (NIS, CUSUM-RLS run test)" "")
cfguard_unit(outage cfguard-outage "measurement outage detector" "")
cfguard_unit(deck cfguard-deck "deck and user-rule detector" "")
cfguard_unit(unbalance cfguard-unbalance "propeller unbalance health" "")
cfguard_unit(arbiter cfguard-arbiter "arbiter: faults to overrides" "")
cfguard_unit(recorder cfguard-recorder "recorder" "")
cfguard_unit(dashboard cfguard-dashboard "dashboard" "")
cfguard_unit(discovery-server discovery-server "Fast DDS discovery server" "")
install(DIRECTORY ${units_dir}/ DESTINATION lib/systemd/system)
install(FILES deploy/systemd/cfguard.target DESTINATION lib/systemd/system)

# The package. Every file under /etc is a conffile: dpkg keeps a lab's edits on upgrade.
if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(STATUS "cfguard: the Debian package needs CMAKE_INSTALL_PREFIX=/usr (it is "
                 "${CMAKE_INSTALL_PREFIX}); deploy/package.sh refuses this build")
endif()
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME cfguard)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "cfguard maintainers <cfguard@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Fault monitoring for Crazyflie fleets over DDS")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
    "cfguard watches Crazyflie 2.1 quadcopters through a radio gateway that publishes their "
    "telemetry on DDS (Fast DDS); detector services publish fault events and an arbiter sends "
    "severity-ordered overrides back, so that a vehicle whose positioning degrades lands instead "
    "of crashing. systemd units run each process of a lab file (/etc/cfguard/LAB.json).")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, systemd")
set(maint ${PROJECT_BINARY_DIR}/debian)
file(GLOB_RECURSE etc_files RELATIVE ${PROJECT_SOURCE_DIR}/config/qos ${PROJECT_SOURCE_DIR}/config/qos/*)
set(conffiles "${etc}/detectors.json\n")
foreach(f IN LISTS etc_files)
  string(APPEND conffiles "${etc}/qos/${f}\n")
endforeach()
file(WRITE ${maint}/conffiles ${conffiles})
foreach(script postinst prerm postrm)
  configure_file(deploy/debian/${script} ${maint}/${script} @ONLY FILE_PERMISSIONS OWNER_READ
                 OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${maint}/conffiles ${maint}/postinst ${maint}/prerm
    ${maint}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
