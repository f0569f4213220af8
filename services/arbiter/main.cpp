// SPDX-License-Identifier: Apache-2.0
#include "arbiter_node.hpp"

int main(int argc, char** argv) { return cfguard::svc::run_arbiter_node(argc, argv); }
