// SPDX-License-Identifier: Apache-2.0
#include "unbalance_service.hpp"

int main(int argc, char** argv) { return cfguard::svc::run_unbalance_service(argc, argv); }
