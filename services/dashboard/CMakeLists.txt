# SPDX-License-Identifier: Apache-2.0
# cfguard-dashboard: the lab in a browser. The view and the pages' queues (no DDS participant,
# no server: what the unit tests link), the Beast server, and the page (web/), bundled at build
# time from the npm packages of web/package-lock.json.
cfguard_add_library(dashboard_view
  SOURCES fleet_view.cpp client_queue.cpp hub.cpp operator_request.cpp foxglove.cpp request_guard.cpp reply.cpp
  PUBLIC_DEPS cfguard::dds cfguard::msg_json nlohmann_json::nlohmann_json
  PRIVATE_DEPS cfguard::crtp cfguard::wire cfguard::core_config)
target_include_directories(dashboard_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

cfguard_add_library(dashboard_server
  SOURCES web_server.cpp
  PUBLIC_DEPS cfguard::dashboard_view
  PRIVATE_DEPS Boost::headers Threads::Threads spdlog::spdlog)

# The page: `npm ci` into the build tree when the lock file changes, then esbuild bundles
# web/src into share/dashboard (what the server serves; nothing is fetched at run time).
find_program(CFGUARD_NPM npm)
find_program(CFGUARD_NODE node)
set(web ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(npm_dir ${PROJECT_BINARY_DIR}/dashboard-npm)
if(CFGUARD_NPM AND CFGUARD_NODE)
  file(GLOB_RECURSE web_sources CONFIGURE_DEPENDS ${web}/src/*)
  add_custom_command(
    OUTPUT ${npm_dir}/node_modules/.cfguard-stamp
    COMMAND ${CMAKE_COMMAND} -E make_directory ${npm_dir}
    COMMAND ${CMAKE_COMMAND} -E copy ${web}/package.json ${web}/package-lock.json ${npm_dir}/
    COMMAND ${CFGUARD_NPM} ci --prefix ${npm_dir} --no-audit --no-fund --loglevel=error
    COMMAND ${CMAKE_COMMAND} -E touch ${npm_dir}/node_modules/.cfguard-stamp
    DEPENDS ${web}/package.json ${web}/package-lock.json
    COMMENT "dashboard: npm ci (web/package-lock.json)")
  add_custom_command(
    OUTPUT ${CFGUARD_DASHBOARD_WEB_ROOT}/index.html
    COMMAND ${CFGUARD_NODE} ${web}/build.mjs ${web}/src ${CFGUARD_DASHBOARD_WEB_ROOT}
            ${npm_dir}/node_modules
    DEPENDS ${npm_dir}/node_modules/.cfguard-stamp ${web}/build.mjs ${web_sources}
    COMMENT "dashboard: bundling the page into ${CFGUARD_DASHBOARD_WEB_ROOT}")
  add_custom_target(dashboard_web ALL DEPENDS ${CFGUARD_DASHBOARD_WEB_ROOT}/index.html)
  set(CFGUARD_DASHBOARD_NODE_MODULES ${npm_dir}/node_modules CACHE INTERNAL "")
else()
  message(WARNING "npm or node not found: the dashboard's page is not built "
                  "(deploy/bootstrap.sh installs them)")
endif()

add_library(dashboard_node STATIC dashboard_node.cpp)
add_library(cfguard::dashboard_node ALIAS dashboard_node)
target_link_libraries(dashboard_node PUBLIC cfguard::dashboard_server
                      PRIVATE cfguard::service_runtime cfguard::layout cfguard::wire CLI11::CLI11
                              spdlog::spdlog cfguard::warnings cfguard::sanitize)

add_executable(cfguard-dashboard main.cpp)
target_link_libraries(cfguard-dashboard PRIVATE cfguard::dashboard_node cfguard::runtime
                                                cfguard::warnings cfguard::sanitize)
if(TARGET dashboard_web)
  add_dependencies(cfguard-dashboard dashboard_web)
endif()
