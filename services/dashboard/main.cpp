// SPDX-License-Identifier: Apache-2.0
#include "dashboard_node.hpp"

int main(int argc, char** argv) { return cfguard::dash::run_dashboard_node(argc, argv); }
