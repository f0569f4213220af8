# SPDX-License-Identifier: Apache-2.0
# cfguard-unbalance: the core UnbalanceBank on the IMU topic.
cfguard_add_service(unbalance ADAPTER_DEPS cfguard::core_unbalance cfguard::core_config)

add_executable(cfguard-unbalance main.cpp)
target_link_libraries(cfguard-unbalance PRIVATE cfguard::unbalance_node cfguard::runtime
                                                cfguard::warnings cfguard::sanitize)
