// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <iosfwd>
#include <string>

namespace cfguard::svc {

struct SecurityInitOptions {
    std::string dir;
    std::string lab;  // a lab file: an identity per service; empty: the default set
    int days = 365;
};

/// `cfguard security init DIR`: the lab's CA, its signed governance, and an identity per
/// process (docs/security.md). Exit code 0, 1 when a file cannot be made, 2 for a bad lab file.
int run_security_init(const SecurityInitOptions& o, std::ostream& out, std::ostream& err);

}  // namespace cfguard::svc
