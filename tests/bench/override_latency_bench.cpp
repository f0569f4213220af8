// SPDX-License-Identifier: Apache-2.0
// Detection-to-override latency through the real services: this program plays the gateway (it
// publishes state and innovation batches, and reads override commands), with cfguard-residual
// and cfguard-arbiter running as processes. Each trial is a fresh vehicle whose second outlier
// completes the sweep run test (2 violations within 150 ms: outlier, normal, outlier); the latency
// is from publishing that batch to receiving the arbiter's override. Beside it, in the same run and
// with the same QoS, the bare one-hop latency: a ping to a child process that sends it back (half
// the round trip). Target (docs/dds.md): pipeline p99 <= 3 x one-hop p99 + 1 ms.
//
// Each trial pings first, then runs the pipeline, so both see the same minutes of the machine and
// the same pacing: every measured sample follows a few milliseconds of idleness, as a fault does
// in flight, and on a virtual machine waking an idle CPU costs more than the hop itself. The
// pings sent back to back (the first figure this bench reported) are printed beside it.
//
//   build/bench/override_latency_bench [--trials N] [--domain D] [--sched batch|normal]
//                                      [--profile cfguard_participant_udp|cfguard_participant]
//                                      [--security DIR]
// (--sched: the services' scheduling policy, their --sched; default theirs, normal. --profile:
// the participant profile of every process; default UDP on loopback only, cfguard_participant
// is the shipped default with shared memory. --security: DDS-Security from the directory
// cfguard security init made, for the services and the gateway side of this process)
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cfguard/dds/dds.hpp"

extern char** environ;

namespace {

using namespace cfguard;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr const char* kPing = "cfguard/bench/ping";
constexpr const char* kPong = "cfguard/bench/pong";

std::unique_ptr<dds::Participant> participant(const char* name, int domain,
                                              const std::string& security_dir = {},
                                              const std::string& identity = {}) {
    dds::ParticipantOptions o;
    o.service = name;
    o.domain = domain;
    o.security_dir = security_dir;
    o.identity = identity;
    // Set by main before the children start, so the pong child inherits it.
    const char* profile = std::getenv("CFGUARD_PARTICIPANT_PROFILE");
    o.participant_profile = profile != nullptr ? profile : "cfguard_participant_udp";
    auto p = dds::Participant::create(o);
    if (auto* e = std::get_if<std::string>(&p)) {
        std::fprintf(stderr, "override_latency_bench: %s\n", e->c_str());
        std::exit(1);
    }
    return std::move(std::get<std::unique_ptr<dds::Participant>>(p));
}

template <class T>
std::unique_ptr<T> must(std::variant<std::unique_ptr<T>, std::string> v) {
    if (auto* e = std::get_if<std::string>(&v)) {
        std::fprintf(stderr, "override_latency_bench: %s\n", e->c_str());
        std::exit(1);
    }
    return std::move(std::get<std::unique_ptr<T>>(v));
}

pid_t spawn(const std::string& path, std::vector<std::string> args) {
    args.insert(args.begin(), path);
    std::vector<char*> argv;
    for (auto& a : args) {
        argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    if (std::getenv("CFGUARD_BENCH_VERBOSE") == nullptr) {  // the services' logs, when asked for
        posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
        posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
    }
    pid_t pid = -1;
    if (posix_spawn(&pid, path.c_str(), &fa, nullptr, argv.data(), environ) != 0) {
        std::fprintf(stderr, "override_latency_bench: cannot start %s\n", path.c_str());
        std::exit(1);
    }
    posix_spawn_file_actions_destroy(&fa);
    return pid;
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) {
        return 0.0;
    }
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
}

/// The child: sends every ping back on the pong topic.
int pong(int domain) {
    auto p = participant("bench-pong", domain);
    auto w = must(p->writer<msg::InnovationBatch>(kPong, "innovation_writer"));
    std::atomic<bool> done{false};
    auto r = must(p->reader<msg::InnovationBatch>(
        kPing, "innovation_reader", [&](msg::InnovationBatch&& b, const dds::SampleMeta&) {
            if (std::string(b.vehicle().c_str()) == "stop") {
                done = true;
                return;
            }
            w->write(b);
        }));
    while (!done.load()) {
        std::this_thread::sleep_for(10ms);
    }
    r.reset();
    w.reset();
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int trials = 1000;
    int domain = 90;
    std::string security;  // DDS-Security's directory (cfguard security init); empty: off
    std::string sched = "normal";
    std::string profile = "cfguard_participant_udp";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--trials" && i + 1 < argc) {
            trials = std::atoi(argv[++i]);
        } else if (a == "--domain" && i + 1 < argc) {
            domain = std::atoi(argv[++i]);
        } else if (a == "--sched" && i + 1 < argc) {
            sched = argv[++i];
        } else if (a == "--profile" && i + 1 < argc) {
            profile = argv[++i];
        } else if (a == "--security" && i + 1 < argc) {
            security = argv[++i];
        } else if (a == "--pong" && i + 1 < argc) {
            return pong(std::atoi(argv[++i]));
        } else {
            std::fprintf(stderr,
                         "usage: override_latency_bench [--trials N] [--domain D] "
                         "[--sched batch|normal] [--profile PARTICIPANT_PROFILE] "
                         "[--security DIR]\n");
            return 2;
        }
    }
    if (trials < 1 || domain < 0 || domain > 100) {
        std::fprintf(stderr, "override_latency_bench: trials >= 1, domain 0..100\n");
        return 2;
    }
    ::setenv("CFGUARD_DOMAIN", std::to_string(domain).c_str(), 1);
    ::setenv("CFGUARD_PARTICIPANT_PROFILE", profile.c_str(), 1);
    const std::string bin = CFGUARD_BIN_DIR;
    // Secured, the services take their own identities (residual, arbiter) and this process the
    // gateway's; the ping and its echo stay unsecured between two participants of their own,
    // the one-hop reference of an unsecured lab (no role publishes the bench's topics).
    if (!security.empty()) {
        ::setenv("CFGUARD_SECURITY_DIR", security.c_str(), 1);
    }
    std::vector<pid_t> children{
        spawn(bin + "/cfguard-residual", {"--sched", sched}),
        spawn(bin + "/cfguard-arbiter", {"--warmup-ms", "0", "--sched", sched})};
    ::unsetenv("CFGUARD_SECURITY_DIR");
    children.push_back(spawn("/proc/self/exe", {"--pong", std::to_string(domain)}));
    auto p = participant("bench-gateway", domain, security, security.empty() ? "" : "gateway");
    auto ping_participant = security.empty() ? nullptr : participant("bench-ping", domain);
    dds::Participant& pinger = ping_participant ? *ping_participant : *p;
    auto states = must(p->writer<msg::State>(dds::topic::kState, "state_writer"));
    auto innovations =
        must(p->writer<msg::InnovationBatch>(dds::topic::kInnovation, "innovation_writer"));
    auto pings = must(pinger.writer<msg::InnovationBatch>(kPing, "innovation_writer"));

    std::mutex m;
    std::condition_variable cv;
    std::map<std::string, Clock::time_point> overridden;
    // Per hop, from the command's cause chain (host clock, one machine): gateway publish to
    // detection, detection to arbitration, arbitration to receipt here.
    std::vector<double> to_detect_us, to_arbitrate_us, to_gateway_us;
    Clock::time_point pong_at{};
    std::uint64_t pong_seq = 0;
    auto commands = must(p->reader<msg::OverrideCommand>(
        dds::topic::kOverride, "override_reader",
        [&](msg::OverrideCommand&& c, const dds::SampleMeta&) {
            const auto now = Clock::now();
            const std::uint64_t now_ns = dds::now_ns();
            std::lock_guard lock(m);
            if (overridden.try_emplace(c.vehicle().c_str(), now).second) {
                const auto& h = c.hops();
                to_detect_us.push_back(
                    static_cast<double>(h.detected_ns() - h.telemetry_published_ns()) / 1e3);
                to_arbitrate_us.push_back(static_cast<double>(h.arbitrated_ns() - h.detected_ns()) /
                                          1e3);
                to_gateway_us.push_back(static_cast<double>(now_ns - h.arbitrated_ns()) / 1e3);
            }
            cv.notify_all();
        }));
    auto pongs = must(pinger.reader<msg::InnovationBatch>(
        kPong, "innovation_reader", [&](msg::InnovationBatch&& b, const dds::SampleMeta&) {
            const auto now = Clock::now();
            std::lock_guard lock(m);
            pong_seq = b.received_ns();
            pong_at = now;
            cv.notify_all();
        }));
    // Wait for discovery: every reader of ours matched and the services' readers too.
    const auto deadline = Clock::now() + 10s;
    while ((states->matched() < 2 || innovations->matched() < 1 || pings->matched() < 1 ||
            commands->matched() < 1 || pongs->matched() < 1) &&
           Clock::now() < deadline) {
        std::this_thread::sleep_for(20ms);
    }
    std::this_thread::sleep_for(500ms);

    // One ping and the wait for its echo; the half round trip in microseconds, or < 0 if lost.
    std::uint64_t ping_seq = 0;
    const auto ping = [&]() -> double {
        msg::InnovationBatch b;
        b.vehicle("ping");
        b.received_ns(++ping_seq);
        msg::Innovation u;
        u.nis(1.0f);
        b.updates().push_back(u);
        const auto sent = Clock::now();
        pings->write(b);
        std::unique_lock lock(m);
        if (!cv.wait_for(lock, 1s, [&] { return pong_seq == ping_seq; })) {
            return -1.0;
        }
        return std::chrono::duration<double, std::micro>(pong_at - sent).count() / 2.0;
    };
    std::vector<double> back_to_back_us;
    for (int i = 0; i < trials; ++i) {
        if (const double us = ping(); us >= 0.0) {
            back_to_back_us.push_back(us);
        }
    }

    std::vector<double> one_hop_us;
    std::vector<double> pipeline_us;
    int missed = 0;
    for (int i = 0; i < trials; ++i) {
        if (const double us = ping(); us >= 0.0) {  // after the previous trial's 5 ms pause
            one_hop_us.push_back(us);
        }
        std::string v = "b";
        v += std::to_string(i);
        const auto state = [&](std::int64_t t) {
            msg::State s;
            s.vehicle(v);
            s.t_us(t);
            s.pos_m({0.0f, 0.0f, 1.0f});
            s.flying(true);
            states->write(s);
        };
        const auto update = [&](std::int64_t t, float nis) {
            msg::InnovationBatch b;
            b.vehicle(v);
            msg::Innovation u;
            u.t_us(t);
            u.channel(msg::CHANNEL_SWEEP);
            u.nis(nis);
            b.updates().push_back(u);
            innovations->write(b);
        };
        state(0);
        update(1000, 1.0f);
        state(10000);
        // CUSUM-RLS (Algorithm 3): after a violation theta is the outlier itself, so the second
        // outlier counts only after a normal update in between.
        update(11000, 1e4f);  // the first violation
        update(16000, 1.0f);
        std::this_thread::sleep_for(3ms);
        const auto sent = Clock::now();
        update(21000, 1e4f);  // the second, within 150 ms: the run test fires
        std::unique_lock lock(m);
        if (cv.wait_for(lock, 1s, [&] { return overridden.count(v) > 0; })) {
            pipeline_us.push_back(
                std::chrono::duration<double, std::micro>(overridden[v] - sent).count());
        } else {
            ++missed;
        }
        lock.unlock();
        std::this_thread::sleep_for(5ms);
    }
    msg::InnovationBatch stop;
    stop.vehicle("stop");
    pings->write(stop);
    commands.reset();
    pongs.reset();
    // The pong child ends on "stop" and must be let to: it has no SIGTERM handler, and killed
    // it would leave its shared-memory port files in /dev/shm. The services stop on SIGTERM.
    const pid_t pong_child = children.back();
    bool pong_ended = false;
    for (int i = 0; i < 200 && !pong_ended; ++i) {
        int status = 0;
        pong_ended = ::waitpid(pong_child, &status, WNOHANG) == pong_child;
        if (!pong_ended) {
            std::this_thread::sleep_for(10ms);
        }
    }
    for (const pid_t c : children) {
        if (c != pong_child || !pong_ended) {
            ::kill(c, SIGTERM);
        }
    }
    for (const pid_t c : children) {
        if (c != pong_child || !pong_ended) {
            int status = 0;
            ::waitpid(c, &status, 0);
        }
    }
    const double b2b_p50 = percentile(back_to_back_us, 0.5) / 1000.0;
    const double b2b_p99 = percentile(back_to_back_us, 0.99) / 1000.0;
    const double hop_p50 = percentile(one_hop_us, 0.5) / 1000.0;
    const double hop_p99 = percentile(one_hop_us, 0.99) / 1000.0;
    const double p50 = percentile(pipeline_us, 0.5) / 1000.0;
    const double p99 = percentile(pipeline_us, 0.99) / 1000.0;
    const double target = 3.0 * hop_p99 + 1.0;
    std::printf(
        "{\"trials\":%d,\"one_hop_ms\":{\"p50\":%.3f,\"p99\":%.3f,\"n\":%zu},"
        "\"one_hop_back_to_back_ms\":{\"p50\":%.3f,\"p99\":%.3f,\"n\":%zu},"
        "\"detection_to_override_ms\":{\"p50\":%.3f,\"p99\":%.3f,\"n\":%zu,\"missed\":%d},"
        "\"hops_p50_ms\":{\"to_detected\":%.3f,\"to_arbitrated\":%.3f,\"to_gateway\":%.3f},"
        "\"target_p99_ms\":%.3f,\"met\":%s}\n",
        trials, hop_p50, hop_p99, one_hop_us.size(), b2b_p50, b2b_p99, back_to_back_us.size(), p50,
        p99, pipeline_us.size(), missed, percentile(to_detect_us, 0.5) / 1000.0,
        percentile(to_arbitrate_us, 0.5) / 1000.0, percentile(to_gateway_us, 0.5) / 1000.0, target,
        p99 <= target && missed == 0 ? "true" : "false");
    return missed == 0 ? 0 : 1;
}
