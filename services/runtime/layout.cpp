// SPDX-License-Identifier: Apache-2.0
#include "layout.hpp"

#include <filesystem>
#include <system_error>

namespace cfguard::svc::layout {

bool installed() {
    static const bool value = [] {
        std::error_code ec;
        const auto self = std::filesystem::canonical("/proc/self/exe", ec);
        if (ec) {
            return false;
        }
        const auto bin = std::filesystem::weakly_canonical(CFGUARD_INSTALL_BINDIR, ec);
        return !ec && self.parent_path() == bin;
    }();
    return value;
}

std::string qos_file() {
    return installed() ? CFGUARD_INSTALL_SYSCONFDIR "/qos/cfguard.xml"
                       : CFGUARD_SOURCE_CONFIG_DIR "/qos/cfguard.xml";
}

std::string dashboard_web_root() {
    return installed() ? CFGUARD_INSTALL_DATADIR "/dashboard" : CFGUARD_BUILD_WEB_ROOT;
}

}  // namespace cfguard::svc::layout
