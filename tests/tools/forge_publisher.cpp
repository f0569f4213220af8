// SPDX-License-Identifier: Apache-2.0
// The security test's intruder (tests/integration/security_test.sh): publishes forged samples on
// the lab's domain, with whatever DDS-Security identity its environment gives it
// (CFGUARD_SECURITY_DIR, CFGUARD_SECURITY_IDENTITY) or none.
//   forge_publisher override VEHICLE SECONDS: a freefall override at 10 Hz
//   forge_publisher fault VEHICLE SECONDS: an active run_test fault event at 10 Hz
// Exit 0 after SECONDS, 3 when the participant may not create the writer (access control), 1
// when there is no participant at all, 2 for bad arguments.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "cfguard/dds/dds.hpp"

namespace {

using namespace cfguard;

template <typename T>
int publish(dds::Participant& p, const char* topic, const char* profile, T sample, double seconds,
            auto&& next) {
    auto w = p.writer<T>(topic, profile);
    if (const auto* e = std::get_if<std::string>(&w)) {
        std::printf("refused: %s\n", e->c_str());
        return 3;
    }
    auto& writer = *std::get<std::unique_ptr<dds::Writer<T>>>(w);
    std::printf("publishing on %s\n", topic);
    std::fflush(stdout);
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
        next(sample);
        writer.write(sample);
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 4) {
        std::fprintf(stderr, "usage: forge_publisher override|fault VEHICLE SECONDS\n");
        return 2;
    }
    const std::string what = argv[1];
    const std::string vehicle = argv[2];
    const double seconds = std::atof(argv[3]);
    dds::ParticipantOptions o;
    o.service = "forge";
    auto created = dds::Participant::create(o);
    if (const auto* e = std::get_if<std::string>(&created)) {
        std::printf("no participant: %s\n", e->c_str());
        return 1;
    }
    auto& p = *std::get<std::unique_ptr<dds::Participant>>(created);
    if (what == "override") {
        msg::OverrideCommand c;
        c.vehicle(vehicle);
        c.action(msg::ACTION_FREEFALL);
        c.reason("run_test");
        c.phase("freefall");
        c.seq(4000000000u);
        return publish(p, dds::topic::kOverride, "override_writer", c, seconds,
                       [](msg::OverrideCommand& s) { s.seq(s.seq() + 1); });
    }
    if (what == "fault") {
        msg::FaultEvent f;
        f.vehicle(vehicle);
        f.kind("run_test");
        f.detector("residual");
        f.channel("sweep");
        f.source("forge@intruder");
        f.active(true);
        f.statistic(1000.0);
        f.threshold(1.0);
        return publish(p, dds::topic::kFault, "fault_writer", f, seconds,
                       [](msg::FaultEvent& s) { s.seq(s.seq() + 1); });
    }
    std::fprintf(stderr, "forge_publisher: override or fault, not %s\n", what.c_str());
    return 2;
}
