// SPDX-License-Identifier: Apache-2.0
#pragma once

// Who may talk to the dashboard's HTTP port from a browser. A JSON POST cannot come from
// another site's page without a preflight the server never answers; these two cover what that
// leaves: a site whose name was re-pointed at this machine (DNS rebinding: same origin to the
// browser), and another site's page opening the page's WebSocket (no same-origin rule there).

#include <string_view>

namespace cfguard::dash {

/// Whether a request's Host header names this server as it listens. Bound to a loopback address
/// (127.x.x.x, ::1), only the loopback names (localhost, 127.0.0.1, [::1], any port) are; bound
/// to another address, any name is (the lab's own names for the PC are not known here).
bool host_allowed(std::string_view host, std::string_view bind);

/// Whether a browser page of `origin` may open the page's WebSocket: no Origin (not a browser),
/// or the scheme-less origin equal to the Host header (a page this server served).
bool origin_allowed(std::string_view origin, std::string_view host);

}  // namespace cfguard::dash
