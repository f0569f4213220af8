// SPDX-License-Identifier: Apache-2.0
// How old a setpoint is when it goes on the air under load (docs/benchmarks.md, "Crazyradio"):
// the Crazyradio driver against the firmware-faithful fake dongle (tests/unit/link/
// fake_radio.hpp) at 1 ms per exchange, a stream of setpoints at 50 Hz while a TOC download's
// worth of requests (1000 queued, then 200/s) competes for the air.
//   radio_setpoint_bench [SECONDS]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "../unit/link/fake_radio.hpp"

int main(int argc, char** argv) {
    using namespace cfguard::gateway;
    using namespace std::chrono;
    const double seconds = argc > 1 ? std::atof(argv[1]) : 5.0;
    auto air = std::make_shared<link::fake::Air>();
    air->exchange_time = microseconds(1000);
    auto started = link::RadioLink::start(
        std::make_unique<link::Crazyradio>(std::make_unique<link::fake::Dongle>(air)),
        link::LinkUri::Safelink::kAuto);
    if (auto* e = std::get_if<std::string>(&started)) {
        std::fprintf(stderr, "radio_setpoint_bench: %s\n", e->c_str());
        return 1;
    }
    auto& radio = *std::get<std::unique_ptr<link::RadioLink>>(started);
    const auto param_read = [](int id) {
        const std::uint8_t b[] = {static_cast<std::uint8_t>(id),
                                  static_cast<std::uint8_t>(id >> 8)};
        return std::get<crtp::Packet>(crtp::Packet::make(crtp::Port::kParam, 1, b));
    };
    for (int i = 0; i < 1000; ++i) {
        radio.send(param_read(i));
    }
    std::vector<double> ages_ms;
    const auto end = steady_clock::now() + duration<double>(seconds);
    auto next_setpoint = steady_clock::now();
    auto next_bulk = steady_clock::now();
    int n = 0;
    while (steady_clock::now() < end) {
        const auto now = steady_clock::now();
        if (now >= next_setpoint) {
            const std::uint8_t hover[] = {10, 0, 0, 0, 0, static_cast<std::uint8_t>(n++)};
            radio.send(
                std::get<crtp::Packet>(crtp::Packet::make(crtp::Port::kGenericSetpoint, 0, hover)));
            next_setpoint += milliseconds(20);
            // The previous setpoint's age when it was sent (sampled once per period).
            ages_ms.push_back(static_cast<double>(radio.radio_stats().setpoint_age_us) / 1000.0);
        }
        if (now >= next_bulk) {
            radio.send(param_read(n));
            next_bulk += milliseconds(5);
        }
        std::this_thread::sleep_for(microseconds(200));
    }
    const auto s = radio.radio_stats();
    std::sort(ages_ms.begin(), ages_ms.end());
    const auto at = [&](double q) {
        return ages_ms.empty()
                   ? 0.0
                   : ages_ms[static_cast<std::size_t>(q * static_cast<double>(ages_ms.size() - 1))];
    };
    std::printf(
        "setpoint age on the air, 50 Hz stream beside 1000 + 200/s requests, 1 ms per exchange, "
        "%.0f s:\n  p50 %.2f ms  p99 %.2f ms  max %.2f ms  (%zu samples; %llu exchanges, %llu "
        "setpoints replaced)\n",
        seconds, at(0.5), at(0.99), static_cast<double>(s.setpoint_age_max_us) / 1000.0,
        ages_ms.size(), static_cast<unsigned long long>(s.exchanges),
        static_cast<unsigned long long>(s.setpoints_replaced));
    // A setpoint that waited for the 1000 requests ahead of it would be a second old.
    return s.setpoint_age_max_us < 100000 ? 0 : 1;
}
