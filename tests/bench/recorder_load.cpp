// SPDX-License-Identifier: Apache-2.0
// The telemetry of N vehicles at the gateway's real rates, published on DDS for a recorder to
// record: per vehicle and second 100 states, 25 IMU batches of 20 samples (500 Hz), 90
// innovation batches of 5 updates (450 updates/s), 2 deck counts and 2 link statuses (the
// rates of a recorded simulated flight). Prints what it published.
//   recorder_load VEHICLES SECONDS [DOMAIN]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "cfguard/dds/dds.hpp"

using namespace cfguard;
using Clock = std::chrono::steady_clock;

namespace {

template <class T>
std::unique_ptr<dds::Writer<T>> writer(dds::Participant& p, const char* topic,
                                       const char* profile) {
    auto w = p.writer<T>(topic, profile);
    if (auto* e = std::get_if<std::string>(&w)) {
        std::fprintf(stderr, "recorder_load: %s\n", e->c_str());
        std::exit(1);
    }
    return std::move(std::get<std::unique_ptr<dds::Writer<T>>>(w));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: recorder_load VEHICLES SECONDS [DOMAIN]\n");
        return 2;
    }
    const int n = std::atoi(argv[1]);
    const double seconds = std::atof(argv[2]);
    dds::ParticipantOptions o;
    o.service = "recorder_load";
    if (argc > 3) {
        o.domain = std::atoi(argv[3]);
    }
    auto created = dds::Participant::create(o);
    if (auto* e = std::get_if<std::string>(&created)) {
        std::fprintf(stderr, "recorder_load: %s\n", e->c_str());
        return 1;
    }
    auto& p = *std::get<std::unique_ptr<dds::Participant>>(created);
    auto states = writer<msg::State>(p, dds::topic::kState, "state_writer");
    auto imus = writer<msg::ImuBatch>(p, dds::topic::kImu, "imu_writer");
    auto innovations =
        writer<msg::InnovationBatch>(p, dds::topic::kInnovation, "innovation_writer");
    auto decks = writer<msg::Decks>(p, dds::topic::kDecks, "decks_writer");
    auto links = writer<msg::LinkStatus>(p, dds::topic::kLink, "link_writer");
    // Wait for the recorder to match every writer (at most 5 s).
    const auto wait_until = Clock::now() + std::chrono::seconds(5);
    while (Clock::now() < wait_until &&
           (states->matched() == 0 || imus->matched() == 0 || innovations->matched() == 0 ||
            decks->matched() == 0 || links->matched() == 0)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // A writer can match a reader before that reader has matched the writer: give discovery
    // half a second more, or the first best-effort samples go nowhere.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::printf("recorder_load: publishing\n");
    std::fflush(stdout);
    std::vector<std::string> names;
    for (int v = 0; v < n; ++v) {
        std::string name = "v";  // (not "v" + ...: GCC 12 warns falsely on that)
        name += std::to_string(v);
        names.push_back(std::move(name));
    }
    // One tick per 10 ms: a state per vehicle, an IMU batch every 4th; innovations on 9 ticks of
    // 10, decks and link status every 50 ticks.
    std::uint64_t published = 0;
    const auto start = Clock::now();
    const auto ticks = static_cast<long>(seconds * 100.0);
    for (long tick = 0; tick < ticks; ++tick) {
        std::this_thread::sleep_until(start + std::chrono::milliseconds(10 * tick));
        const std::int64_t t_us = tick * 10000;
        for (int v = 0; v < n; ++v) {
            msg::State s;
            s.vehicle(names[static_cast<std::size_t>(v)]);
            s.t_us(t_us);
            s.pos_m({0.1F * static_cast<float>(v), 0.2F, 1.0F});
            s.flying(true);
            s.received_ns(dds::now_ns());
            states->write(s);
            ++published;
            if (tick % 4 == 3) {  // the IMU samples of the last 40 ms
                msg::ImuBatch b;
                b.vehicle(s.vehicle());
                for (int i = 0; i < 20; ++i) {
                    msg::ImuSample x;
                    x.t_us(t_us - 30000 + 2000 * i);
                    x.acc_mps2({0.1F, -0.2F, 9.81F});
                    x.pwm({48000, 48100, 47900, 48050});
                    b.samples().push_back(x);
                }
                imus->write(b);
                ++published;
            }
            if (tick % 10 != 9) {
                msg::InnovationBatch ib;
                ib.vehicle(s.vehicle());
                for (int i = 0; i < 5; ++i) {
                    msg::Innovation u;
                    u.t_us(t_us + 2000 * i);
                    u.nis(1.0F);
                    ib.updates().push_back(u);
                }
                innovations->write(ib);
                ++published;
            }
            if (tick % 50 == 0) {
                msg::Decks d;
                d.vehicle(s.vehicle());
                d.t_us(t_us);
                d.count(2);
                decks->write(d);
                msg::LinkStatus l;
                l.vehicle(s.vehicle());
                l.connected(true);
                links->write(l);
                published += 2;
            }
        }
    }
    const double took = std::chrono::duration<double>(Clock::now() - start).count();
    // The last samples may still be on their way: do not tear the writers down under them.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::printf("recorder_load: %d vehicles, %llu samples in %.1f s (%.0f/s)\n", n,
                static_cast<unsigned long long>(published), took,
                static_cast<double>(published) / took);
    return 0;
}
