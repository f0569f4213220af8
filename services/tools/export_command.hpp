// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace cfguard::svc {

struct ExportOptions {
    std::string recording;
    std::string vehicle;               // empty: all
    std::string output = "-";          // JSON lines; "-": stdout
    std::vector<std::string> types{};  // state, update, imu, decks, var, fault; empty: all
    bool info = false;                 // print the recording's meta and counts instead
};

/// `cfguard export`: a recording as the JSON lines of `cfguard detect` / `arbitrate` /
/// `unbalance`, in vehicle-time order per vehicle. Exit 0; 1 when the recording cannot be read
/// or the output written; 2 for bad arguments.
int run_export(const ExportOptions& o, std::ostream& out, std::ostream& err);

}  // namespace cfguard::svc
