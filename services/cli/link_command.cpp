// SPDX-License-Identifier: Apache-2.0
#include "link_command.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ostream>

#include "cfguard/session/session.hpp"

namespace cfguard::svc {

namespace {

namespace session = gateway::session;

std::string number(double v) {
    if (!std::isfinite(v)) {
        return "null";
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

std::optional<std::string> default_cache() {
    if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != '\0') {
        return std::string(x) + "/cfguard/toc";
    }
    if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0') {
        return std::string(h) + "/.cache/cfguard/toc";
    }
    return std::nullopt;
}

const char* channel_name(gateway::crtp::WireChannel c) {
    switch (c) {
        case gateway::crtp::WireChannel::kSweep:
            return "sweep";
        case gateway::crtp::WireChannel::kHeading:
            return "heading";
        case gateway::crtp::WireChannel::kPosition:
            return "position";
        case gateway::crtp::WireChannel::kOther:
            break;
    }
    return "other";
}

int params(session::Session& s, const LinkOptions& o, std::ostream& out, std::ostream& err) {
    for (const auto& p : o.params) {
        const auto eq = p.find('=');
        const std::string name = p.substr(0, eq);
        std::variant<double, std::string> result;
        if (eq == std::string::npos) {
            result = s.read_param(name);
        } else {
            const std::string text = p.substr(eq + 1);
            double value = 0.0;
            const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
            if (ec != std::errc() || end != text.data() + text.size()) {
                err << "cfguard link: not a number for " << name << ": '" << text << "'\n";
                return 2;
            }
            result = s.write_param(name, value);
        }
        if (const auto* e = std::get_if<std::string>(&result)) {
            err << "cfguard link: " << *e << '\n';
            return s.param_toc().find(name) == nullptr ? 2 : 1;
        }
        out << name << " = " << number(std::get<double>(result)) << '\n';
    }
    return 0;
}

}  // namespace

int run_link(const LinkOptions& o, std::ostream& out, std::ostream& err,
             const std::atomic<bool>& stop) {
    auto opened = gateway::link::open_link(o.uri);
    if (const auto* e = std::get_if<std::string>(&opened)) {
        err << "cfguard link: " << *e << '\n';
        return 2;
    }
    session::SessionOptions so;
    if (!o.no_cache) {
        if (const auto dir = o.toc_cache ? o.toc_cache : default_cache()) {
            so.toc_cache = *dir;
        }
    }
    session::Session s(std::move(std::get<std::unique_ptr<gateway::link::Link>>(opened)), so);
    if (const auto e = s.connect()) {
        err << "cfguard link: " << o.uri << ": " << *e << '\n';
        return 1;
    }
    const auto& info = s.info();
    err << "cfguard link: " << o.uri << ": " << (info.device.empty() ? "?" : info.device)
        << " firmware " << (info.firmware.empty() ? "?" : info.firmware) << ", protocol "
        << info.protocol_version << ", " << s.log_toc().entries.size() << " log variables, "
        << s.param_toc().entries.size() << " params"
        << (s.stats().toc_cache_hits > 0 ? " (TOC from cache)" : "")
        << (info.extension > 0 ? ", cfguard extension v" + std::to_string(info.extension) : "")
        << '\n';
    if (o.list) {
        for (const auto* toc : {&s.log_toc(), &s.param_toc()}) {
            const bool log = toc == &s.log_toc();
            for (const auto& e : toc->entries) {
                out << (log ? "log   " : "param ") << e.full_name() << " type 0x" << std::hex
                    << static_cast<int>(e.type) << std::dec
                    << (!log && (e.type & 0x40) != 0 ? " read-only" : "") << '\n';
            }
        }
    }
    if (const int rc = params(s, o, out, err); rc != 0) {
        return rc;
    }
    if (o.log.empty() && !o.innovations) {
        return 0;
    }
    if (!o.log.empty()) {
        const auto added = s.add_block({"cli", o.log, o.period_ms, {}});
        if (const auto* e = std::get_if<std::string>(&added)) {
            err << "cfguard link: " << *e << '\n';
            return 2;
        }
    }
    if (o.innovations) {
        if (const auto e = s.subscribe_innovations()) {
            err << "cfguard link: " << *e << '\n';
            return 1;
        }
    }
    if (const auto w = s.budget_warning()) {
        err << "cfguard link: warning: " << *w << '\n';
    }
    s.on_log = [&out](const session::LogSample& sample) {
        out << "{\"vehicle_ms\":" << sample.vehicle_ms;
        for (std::size_t i = 0; i < sample.values.size(); ++i) {
            out << ",\"" << (*sample.variables)[i] << "\":" << number(sample.values[i]);
        }
        out << "}\n";
    };
    s.on_innovations = [&out](const gateway::crtp::InnovationBatch& b) {
        for (const auto& u : b.samples) {
            out << "{\"vehicle_ms\":" << u.t_ms << ",\"channel\":\"" << channel_name(u.channel)
                << "\",\"sensor\":" << int{u.sensor} << ",\"basestation\":" << int{u.basestation}
                << ",\"nis\":" << number(u.nis) << "}\n";
        }
    };
    const auto start = std::chrono::steady_clock::now();
    while (!stop.load()) {
        if (o.duration_s > 0.0 &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >=
                o.duration_s) {
            break;
        }
        if (!s.poll(std::chrono::milliseconds(50))) {
            err << "cfguard link: " << o.uri << ": link lost (nothing received for 500 ms)\n";
            return 1;
        }
        out.flush();
    }
    const auto& st = s.stats();
    err << "cfguard link: " << st.log_samples << " samples, " << st.innovation_batches
        << " innovation batches, " << st.log_gaps << " gaps, " << st.malformed
        << " malformed packets\n";
    return 0;
}

}  // namespace cfguard::svc
