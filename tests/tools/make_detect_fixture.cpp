// SPDX-License-Identifier: Apache-2.0
// Writes the recorded-style `cfguard detect` input of tests/fixtures/detect (see its README):
// two vehicles whose EKF innovations are synthetic but shaped like Lighthouse flights, with the
// faults the detectors exist for. Deterministic: the same binary writes the same bytes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace {

constexpr double kSigmaR = 1e-3;  // sweep-angle noise the EKF is tuned for [rad]
constexpr double kPi = 3.14159265358979323846;

struct Line {
    std::int64_t host_us;  // arrival order at the ground station
    std::string text;
};

std::string fmt(const char* f, auto... args) {
    char buf[256];
    std::snprintf(buf, sizeof buf, f, args...);
    return buf;
}

struct Flight {
    std::string id;
    std::mt19937_64 rng;
    std::vector<Line>* out;
    std::normal_distribution<double> unit{0.0, 1.0};

    // Innovation variance s = H P H' + R: R = sigma_R^2 plus a P term that breathes slowly.
    double variance(double t) const { return kSigmaR * kSigmaR * (1.3 + 0.2 * std::sin(t)); }

    void add(std::int64_t host_us, std::string text) { out->push_back({host_us, std::move(text)}); }

    void update(std::int64_t host_us, std::int64_t t_us, const char* channel, double extra_sigma) {
        const double t = static_cast<double>(t_us) * 1e-6;
        const double s = variance(t);
        const double eps = unit(rng) * std::sqrt(s + extra_sigma * extra_sigma);
        add(host_us, fmt(R"({"t_us":%lld,"vehicle":"%s","type":"update","channel":"%s",)"
                         R"("innovation":%.9g,"variance":%.9g})",
                         static_cast<long long>(t_us), id.c_str(), channel, eps, s));
    }

    void state(std::int64_t host_us, std::int64_t t_us, double speed, bool flying) {
        const double t = static_cast<double>(t_us) * 1e-6;
        const double w = speed;  // a 1 m radius circle: angular rate = speed
        const double vx = -speed * std::sin(w * t);
        const double vy = speed * std::cos(w * t);
        add(host_us, fmt(R"({"t_us":%lld,"vehicle":"%s","type":"state","vel":[%.4f,%.4f,%.4f],)"
                         R"("pos":[%.4f,%.4f,%.4f],"flying":%s})",
                         static_cast<long long>(t_us), id.c_str(), vx, vy, 0.0, std::cos(w * t),
                         std::sin(w * t), flying ? 1.0 : 0.0, flying ? "true" : "false"));
    }
};

}  // namespace

int main() {
    std::vector<Line> lines;

    // cf1: 12 s on a 1 m circle at 0.7 m/s. 8 sigma_R sweep noise 4.0-5.0 s, sweep outage
    // 7.0-8.5 s, lands at 11.5 s. A few malformed samples at 2 s.
    Flight cf1{"cf1", std::mt19937_64(2024), &lines};
    for (std::int64_t t = 0; t <= 12000000; t += 2500) {
        const bool flying = t >= 200000 && t < 11500000;
        if (t % 10000 == 0) {
            cf1.state(t, t, flying ? 0.7 : 0.0, flying);
        }
        if (t % 500000 == 0) {
            cf1.add(t, fmt(R"({"t_us":%lld,"vehicle":"cf1","type":"decks","count":2})",
                           static_cast<long long>(t)));
        }
        const bool outage = t >= 7000000 && t < 8500000;
        const double noise = (t >= 4000000 && t < 5000000) ? 8.0 * kSigmaR : 0.0;
        if (!outage) {
            cf1.update(t, t, "sweep", noise);
        }
        if (t % 20000 == 0) {
            cf1.update(t, t, "heading", 0.0);
        }
        if (t == 2000000) {
            cf1.add(t, R"({"t_us":2000100,"vehicle":"cf1","type":"update","channel":"sweep",)"
                       R"("innovation":null,"variance":1.2e-6})");
            cf1.add(t, R"({"t_us":2000200,"vehicle":"cf1","type":"update","channel":"sweep",)"
                       R"("innovation":0.001,"variance":0})");
            cf1.add(t, R"({"t_us":2000300,"vehicle":"cf1","type":"upda)");
            cf1.add(t, R"({"t_us":1995000,"vehicle":"cf1","type":"update","channel":"sweep",)"
                       R"("innovation":0.001,"variance":1.2e-6})");
        }
    }

    // cf2: hovers. Its deck count drops from 2 to 1 at 3 s (a deck came loose), its deck's
    // temperature rises past 60 C, and it reboots at host time 6 s (vehicle time restarts).
    Flight cf2{"cf2", std::mt19937_64(7), &lines};
    for (std::int64_t host = 0; host <= 10000000; host += 2500) {
        const bool rebooted = host >= 6000000;
        const std::int64_t t = rebooted ? host - 6000000 : host;
        const bool flying = rebooted ? t >= 1000000 : host >= 300000;
        if (t % 10000 == 0) {
            cf2.state(host, t, 0.0, flying);
        }
        if (t % 500000 == 0) {
            const int count = (!rebooted && host >= 3000000) || rebooted ? 1 : 2;
            cf2.add(host, fmt(R"({"t_us":%lld,"vehicle":"cf2","type":"decks","count":%d})",
                              static_cast<long long>(t), count));
            const double temp = 40.0 + 4.0 * static_cast<double>(host) * 1e-6;
            cf2.add(host, fmt(R"({"t_us":%lld,"vehicle":"cf2","type":"var",)"
                              R"("name":"myDeck.temp","value":%.2f})",
                              static_cast<long long>(t), temp));
        }
        cf2.update(host, t, "sweep", 0.0);
        if (t % 20000 == 0) {
            cf2.update(host, t, "heading", 0.0);
        }
    }

    std::stable_sort(lines.begin(), lines.end(),
                     [](const Line& a, const Line& b) { return a.host_us < b.host_us; });
    for (const auto& l : lines) {
        std::fputs(l.text.c_str(), stdout);
        std::fputc('\n', stdout);
    }
    return 0;
}
