// SPDX-License-Identifier: Apache-2.0
// One gateway process keeping N simulated vehicles at the full telemetry profile over UDP on
// loopback: every vehicle served in real time by a SimServer (as `cfguard-sim serve`), one
// Session per vehicle, each in its own thread as the gateway runs them. Counts samples, gaps
// (a block's timestamps further apart than 1.5 periods) and malformed packets, and the CPU the
// whole process used. Target (issue: CRTP and links): 10 vehicles, no sample lost.
//
//   build/bench/fleet_link_bench [--vehicles N] [--seconds S] [--check]
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "cfguard/session/profile.hpp"
#include "cfguard/session/session.hpp"
#include "cfguard/sim/serve.hpp"

namespace {

using namespace cfguard::gateway;
using namespace std::chrono_literals;

double cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

struct Result {
    std::uint64_t samples = 0;
    std::uint64_t gaps = 0;
    std::uint64_t malformed = 0;
    std::uint64_t innovations = 0;
    std::string error;
};

}  // namespace

int main(int argc, char** argv) {
    int vehicles = 10;
    double seconds = 10.0;
    bool check = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--vehicles" && i + 1 < argc) {
            vehicles = std::atoi(argv[++i]);
        } else if (a == "--seconds" && i + 1 < argc) {
            seconds = std::atof(argv[++i]);
        } else if (a == "--check") {
            check = true;
        } else {
            std::fprintf(stderr,
                         "usage: fleet_link_bench [--vehicles N] [--seconds S] [--check]\n");
            return 2;
        }
    }
    if (vehicles < 1 || vehicles > 64 || !(seconds > 0.0)) {
        std::fprintf(stderr, "fleet_link_bench: 1..64 vehicles and a positive duration\n");
        return 2;
    }
    std::vector<sim::Scenario> scenarios(static_cast<std::size_t>(vehicles));
    for (int i = 0; i < vehicles; ++i) {
        scenarios[static_cast<std::size_t>(i)].vehicle = "cf" + std::to_string(i + 1);
        scenarios[static_cast<std::size_t>(i)].seed = static_cast<std::uint64_t>(i + 1);
        scenarios[static_cast<std::size_t>(i)].duration_s = 3600.0;
    }
    sim::ServeOptions options;
    options.base_port = 0;
    auto opened = sim::SimServer::open(scenarios, options);
    if (const auto* why = std::get_if<std::string>(&opened)) {
        std::fprintf(stderr, "fleet_link_bench: %s\n", why->c_str());
        return 1;
    }
    auto server = std::move(std::get<std::unique_ptr<sim::SimServer>>(opened));
    std::atomic<bool> stop_server{false};
    std::thread served([&] { server->run(stop_server, 0.0); });

    const double cpu0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<Result> results(static_cast<std::size_t>(vehicles));
    std::vector<std::thread> sessions;
    for (int i = 0; i < vehicles; ++i) {
        sessions.emplace_back([&, i] {
            Result& r = results[static_cast<std::size_t>(i)];
            const auto port = server->vehicles()[static_cast<std::size_t>(i)]->socket->port();
            auto l = link::open_udp("127.0.0.1", port);
            if (auto* e = std::get_if<std::string>(&l)) {
                r.error = *e;
                return;
            }
            session::Session s(std::move(std::get<std::unique_ptr<link::Link>>(l)));
            if (auto e = s.connect()) {
                r.error = *e;
                return;
            }
            for (const auto& block :
                 session::telemetry_profile(s.log_toc(), s.info().extension > 0).blocks) {
                const auto& spec = block.spec;
                const auto added = s.add_block(spec);
                if (const auto* e = std::get_if<std::string>(&added)) {
                    r.error = *e;
                    return;
                }
            }
            if (auto e = s.subscribe_innovations()) {
                r.error = *e;
                return;
            }
            const auto end = std::chrono::steady_clock::now() +
                             std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(seconds));
            while (std::chrono::steady_clock::now() < end) {
                if (!s.poll(50ms)) {
                    r.error = "link lost";
                    return;
                }
            }
            r.samples = s.stats().log_samples;
            r.gaps = s.stats().log_gaps;
            r.malformed = s.stats().malformed;
            r.innovations = s.stats().innovation_batches;
        });
    }
    for (auto& t : sessions) {
        t.join();
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds() - cpu0;
    stop_server = true;
    served.join();

    Result total;
    int failed = 0;
    for (int i = 0; i < vehicles; ++i) {
        const Result& r = results[static_cast<std::size_t>(i)];
        if (!r.error.empty()) {
            std::fprintf(stderr, "fleet_link_bench: cf%d: %s\n", i + 1, r.error.c_str());
            ++failed;
        }
        total.samples += r.samples;
        total.gaps += r.gaps;
        total.malformed += r.malformed;
        total.innovations += r.innovations;
    }
    std::printf(
        "{\"vehicles\":%d,\"seconds\":%.1f,\"log_samples\":%llu,\"samples_per_s\":%.0f,"
        "\"innovation_packets\":%llu,\"gaps\":%llu,\"malformed\":%llu,\"failed\":%d,"
        "\"cpu_s\":%.2f,\"cpu_share\":%.3f}\n",
        vehicles, seconds, static_cast<unsigned long long>(total.samples),
        static_cast<double>(total.samples) / wall,
        static_cast<unsigned long long>(total.innovations),
        static_cast<unsigned long long>(total.gaps),
        static_cast<unsigned long long>(total.malformed), failed, cpu, cpu / wall);
    if (check && (failed > 0 || total.gaps > 0 || total.malformed > 0)) {
        std::fprintf(stderr, "fleet_link_bench: target missed: samples were lost\n");
        return 1;
    }
    return failed > 0 ? 1 : 0;
}
