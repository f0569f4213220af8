// SPDX-License-Identifier: Apache-2.0
// What cfguard-gateway's relay costs a client (docs/benchmarks.md, "Relay"; run by
// relay_bench.sh):
//   relay_bench latency DIRECT_URI RELAY_URI COUNT
//     link echoes, one at a time, alternately to a simulated vehicle directly and to another
//     through the relay: round-trip percentiles of each and what the relay adds.
//   relay_bench load SECONDS RELAY_URI...
//     one client per relay as cflib holds one: the log TOC from the relay, a 100 Hz block of
//     stateEstimate.x/y/z, an echo every 100 ms; prints the samples each received.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/log.hpp"
#include "cfguard/link/link.hpp"

namespace {

using namespace cfguard::gateway;
using Clock = std::chrono::steady_clock;

std::unique_ptr<link::Link> open(const std::string& uri) {
    auto parsed = link::parse_uri(uri);
    if (auto* e = std::get_if<std::string>(&parsed)) {
        std::fprintf(stderr, "relay_bench: %s: %s\n", uri.c_str(), e->c_str());
        std::exit(2);
    }
    const auto& u = std::get<link::LinkUri>(parsed);
    auto l = link::open_udp(u.host, u.port);
    if (auto* e = std::get_if<std::string>(&l)) {
        std::fprintf(stderr, "relay_bench: %s: %s\n", uri.c_str(), e->c_str());
        std::exit(2);
    }
    return std::move(std::get<std::unique_ptr<link::Link>>(l));
}

/// Sends `req`, waits up to `timeout` for a packet `match` accepts; the round trip or -1.
template <class Match>
double round_trip_us(link::Link& l, const crtp::Packet& req, Match match,
                     std::chrono::milliseconds timeout = std::chrono::milliseconds(500)) {
    const auto t0 = Clock::now();
    l.send(req.with_link_bits(3));
    while (Clock::now() - t0 < timeout) {
        if (auto p = l.receive(std::chrono::milliseconds(50)); p && match(*p)) {
            return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
        }
    }
    return -1.0;
}

double percentile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

int latency(const std::string& direct_uri, const std::string& relay_uri, int count) {
    auto direct = open(direct_uri);
    auto relay = open(relay_uri);
    std::vector<double> d;
    std::vector<double> r;
    int lost = 0;
    for (int i = 0; i < count; ++i) {
        for (auto* l : {direct.get(), relay.get()}) {
            const auto ping =
                crtp::link_ping(static_cast<double>(i) + (l == relay.get() ? 0.5 : 0));
            const double us = round_trip_us(*l, ping, [&](const crtp::Packet& p) {
                return p.port() == 15 && p.channel() == 0 &&
                       std::equal(p.payload().begin(), p.payload().end(), ping.payload().begin(),
                                  ping.payload().end());
            });
            if (us < 0) {
                ++lost;
            } else {
                (l == relay.get() ? r : d).push_back(us);
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    std::printf(
        "echo round trip, %d each (lost %d):\n"
        "  direct  p50 %7.0f us  p99 %7.0f us  max %7.0f us\n"
        "  relay   p50 %7.0f us  p99 %7.0f us  max %7.0f us\n"
        "  added   p50 %7.0f us  p99 %7.0f us\n",
        count, lost, percentile(d, 0.5), percentile(d, 0.99), percentile(d, 1.0),
        percentile(r, 0.5), percentile(r, 0.99), percentile(r, 1.0),
        percentile(r, 0.5) - percentile(d, 0.5), percentile(r, 0.99) - percentile(d, 0.99));
    return lost > count / 100 ? 1 : 0;
}

/// The log TOC's ids of `names`, asked of the relay item by item (as cflib without a cache).
std::vector<std::uint16_t> toc_ids(link::Link& l, const std::vector<std::string>& names) {
    const auto info_reply = [](const crtp::Packet& p) {
        return p.port() == 5 && p.channel() == 0 && !p.payload().empty() && p.payload()[0] == 3;
    };
    std::optional<crtp::Packet> info;
    l.send(crtp::toc_info_request().with_link_bits(3));
    for (auto t0 = Clock::now(); !info && Clock::now() - t0 < std::chrono::seconds(2);) {
        if (auto p = l.receive(std::chrono::milliseconds(50)); p && info_reply(*p)) {
            info = p;
        }
    }
    std::vector<std::uint16_t> ids(names.size(), 0xFFFF);
    if (!info) {
        return ids;
    }
    const auto count = std::get<crtp::TocInfo>(crtp::decode_toc_info(*info)).count;
    for (std::uint16_t id = 0; id < count; ++id) {
        l.send(crtp::toc_item_request(id).with_link_bits(3));
        for (auto t0 = Clock::now(); Clock::now() - t0 < std::chrono::milliseconds(500);) {
            auto p = l.receive(std::chrono::milliseconds(50));
            if (!p || p->port() != 5 || p->channel() != 0) {
                continue;
            }
            const auto item = crtp::decode_toc_item(*p);
            if (const auto* i = std::get_if<std::optional<crtp::TocItem>>(&item); i && *i) {
                for (std::size_t k = 0; k < names.size(); ++k) {
                    if ((*i)->group + "." + (*i)->name == names[k]) {
                        ids[k] = id;
                    }
                }
                break;
            }
        }
    }
    return ids;
}

int load(double seconds, const std::vector<std::string>& uris) {
    std::vector<std::thread> clients;
    std::vector<long> received(uris.size(), 0);
    for (std::size_t c = 0; c < uris.size(); ++c) {
        clients.emplace_back([&, c] {
            auto l = open(uris[c]);
            const auto ids = toc_ids(*l, {"stateEstimate.x", "stateEstimate.y", "stateEstimate.z"});
            std::vector<crtp::LogVariable> vars;
            for (const auto id : ids) {
                vars.push_back({crtp::LogType::kFloat, crtp::LogType::kFloat, id});
            }
            l->send(std::get<crtp::Packet>(crtp::create_block(1, vars)).with_link_bits(3));
            l->send(std::get<crtp::Packet>(crtp::start_block(1, 10)).with_link_bits(3));
            const auto end = Clock::now() + std::chrono::duration<double>(seconds);
            auto next_echo = Clock::now();
            while (Clock::now() < end) {
                if (Clock::now() >= next_echo) {
                    l->send(crtp::link_ping(1.0).with_link_bits(3));
                    next_echo += std::chrono::milliseconds(100);
                }
                if (auto p = l->receive(std::chrono::milliseconds(10));
                    p && p->port() == 5 && p->channel() == 2 && p->payload()[0] == 1) {
                    ++received[c];
                }
            }
        });
    }
    for (auto& t : clients) {
        t.join();
    }
    long total = 0;
    for (std::size_t c = 0; c < uris.size(); ++c) {
        std::printf("client %zu: %ld samples of its 100 Hz block in %.0f s\n", c, received[c],
                    seconds);
        total += received[c];
    }
    return total > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    const std::vector<std::string> a(argv + 1, argv + argc);
    if (a.size() == 4 && a[0] == "latency") {
        return latency(a[1], a[2], std::atoi(a[3].c_str()));
    }
    if (a.size() >= 3 && a[0] == "load") {
        return load(std::atof(a[1].c_str()), {a.begin() + 2, a.end()});
    }
    std::fprintf(stderr,
                 "usage: relay_bench latency DIRECT_URI RELAY_URI COUNT\n"
                 "       relay_bench load SECONDS RELAY_URI...\n");
    return 2;
}
