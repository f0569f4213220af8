// SPDX-License-Identifier: Apache-2.0
#include "recorder_service.hpp"

int main(int argc, char** argv) { return cfguard::svc::run_recorder_service(argc, argv); }
