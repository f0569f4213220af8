// SPDX-License-Identifier: Apache-2.0
#pragma once

// Where a cfguard program finds the files shipped beside it. The same binaries run from the
// build tree and, packaged (deploy/package.sh), from /usr/bin: a program that runs from the
// installed bin directory reads the installed files, any other the source and build trees it
// was built from. The paths are fixed at configure time, so nothing is searched for.

#include <string>

namespace cfguard::svc::layout {

/// True when this program runs from the bin directory it is installed to (CMake's
/// CMAKE_INSTALL_FULL_BINDIR, /usr/bin for the package).
bool installed();

/// The DDS profiles every program loads unless FASTRTPS_DEFAULT_PROFILES_FILE names others:
/// /etc/cfguard/qos/cfguard.xml installed, config/qos/cfguard.xml in the source tree.
std::string qos_file();

/// The dashboard's built page: /usr/share/cfguard/dashboard installed, share/dashboard in the
/// build tree.
std::string dashboard_web_root();

}  // namespace cfguard::svc::layout
