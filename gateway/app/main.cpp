// SPDX-License-Identifier: Apache-2.0
#include "gateway_node.hpp"

int main(int argc, char** argv) { return cfguard::gateway::app::run_gateway_node(argc, argv); }
