# SPDX-License-Identifier: Apache-2.0
# cfguard-arbiter: the core ArbiterBank on the fault, state and heartbeat topics.
# The gateway's link URIs (cfguard::link) name the radio a fleet's lost links share.
cfguard_add_service(arbiter ADAPTER_DEPS cfguard::core_arbiter cfguard::core_config cfguard::link)

add_executable(cfguard-arbiter main.cpp)
target_link_libraries(cfguard-arbiter PRIVATE cfguard::arbiter_node cfguard::runtime
                                              cfguard::warnings cfguard::sanitize)
