// SPDX-License-Identifier: Apache-2.0
// A lossy link for the chaos test: UDP on loopback between a client (the gateway) and a server
// (a simulated vehicle), each datagram in either direction dropped with probability --drop, and
// each toward the client corrupted with probability --corrupt (half a flipped bit, half a
// truncation), reproducibly for a seed. Replies go to the client that sent last, so a restarted
// gateway is served too. Corruption is what cfguard reads; toward the vehicle a flipped bit is
// the firmware's to obey (the gateway's link ping, port 15, becomes a stop setpoint, port 7
// type 0, with one bit of its header), and a real radio's CRC keeps such packets off the air.
//
//   lossy_udp_proxy --pair LISTEN=TARGET [--pair ...] [--drop P] [--corrupt P] [--seed N]
//
// Prints "proxy LISTEN -> TARGET" per pair once it listens, and on SIGINT or SIGTERM one JSON
// line of counts. Loopback only.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

sockaddr_in loopback(std::uint16_t port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return a;
}

int bound_socket(std::uint16_t port) {
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) {
        return -1;
    }
    const sockaddr_in a = loopback(port);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

struct Pair {
    std::uint16_t listen_port = 0;
    std::uint16_t target_port = 0;
    int client_side = -1;  // bound to listen_port: the gateway sends here
    int server_side = -1;  // an ephemeral port: what the vehicle answers
    std::optional<sockaddr_in> client;
};

struct Counts {
    std::uint64_t forwarded = 0;
    std::uint64_t dropped = 0;
    std::uint64_t flipped = 0;
    std::uint64_t truncated = 0;
};

class Chaos {
public:
    Chaos(double drop, double corrupt, std::uint64_t seed)
        : drop_(drop), corrupt_(corrupt), rng_(seed) {}

    /// False when the datagram is dropped; else it may come out changed, where `corruptible`.
    bool pass(std::vector<std::uint8_t>& d, Counts& c, bool corruptible) {
        if (uniform_(rng_) < drop_) {
            ++c.dropped;
            return false;
        }
        if (corruptible && !d.empty() && uniform_(rng_) < corrupt_) {
            if (uniform_(rng_) < 0.5) {
                const auto byte = static_cast<std::size_t>(rng_() % d.size());
                d[byte] = static_cast<std::uint8_t>(d[byte] ^ (1u << (rng_() % 8)));
                ++c.flipped;
            } else {
                d.resize(static_cast<std::size_t>(rng_() % d.size()));
                ++c.truncated;
            }
        }
        ++c.forwarded;
        return true;
    }

private:
    double drop_;
    double corrupt_;
    std::mt19937_64 rng_;
    std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

bool parse_port(const std::string& s, std::uint16_t& out) {
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0' || v < 1 || v > 65535) {
        return false;
    }
    out = static_cast<std::uint16_t>(v);
    return true;
}

int usage(const char* why) {
    std::fprintf(stderr,
                 "lossy_udp_proxy: %s\nusage: lossy_udp_proxy --pair LISTEN=TARGET [--pair ...] "
                 "[--drop P] [--corrupt P] [--seed N]\n",
                 why);
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<Pair> pairs;
    double drop = 0.0;
    double corrupt = 0.0;
    std::uint64_t seed = 1;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (i + 1 >= argc) {
            return usage(("missing a value after " + a).c_str());
        }
        const std::string v = argv[++i];
        if (a == "--pair") {
            const auto eq = v.find('=');
            Pair p;
            if (eq == std::string::npos || !parse_port(v.substr(0, eq), p.listen_port) ||
                !parse_port(v.substr(eq + 1), p.target_port)) {
                return usage(("--pair " + v + ": expected LISTEN=TARGET ports").c_str());
            }
            pairs.push_back(p);
        } else if (a == "--drop" || a == "--corrupt") {
            char* end = nullptr;
            const double p = std::strtod(v.c_str(), &end);
            if (end == v.c_str() || *end != '\0' || !(p >= 0.0 && p <= 1.0)) {
                return usage((a + " " + v + ": expected a probability 0..1").c_str());
            }
            (a == "--drop" ? drop : corrupt) = p;
        } else if (a == "--seed") {
            seed = std::strtoull(v.c_str(), nullptr, 10);
        } else {
            return usage(("unknown option " + a).c_str());
        }
    }
    if (pairs.empty()) {
        return usage("no --pair");
    }
    for (auto& p : pairs) {
        p.client_side = bound_socket(p.listen_port);
        p.server_side = bound_socket(0);
        if (p.client_side < 0 || p.server_side < 0) {
            std::fprintf(stderr, "lossy_udp_proxy: cannot bind 127.0.0.1:%u: %s\n",
                         static_cast<unsigned>(p.listen_port), std::strerror(errno));
            return 1;
        }
        std::printf("proxy %u -> %u\n", static_cast<unsigned>(p.listen_port),
                    static_cast<unsigned>(p.target_port));
    }
    std::fflush(stdout);
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);

    Chaos chaos(drop, corrupt, seed);
    Counts up;    // gateway to vehicle
    Counts down;  // vehicle to gateway
    std::vector<pollfd> fds;
    for (const auto& p : pairs) {
        fds.push_back({p.client_side, POLLIN, 0});
        fds.push_back({p.server_side, POLLIN, 0});
    }
    std::array<std::uint8_t, 2048> buf{};
    while (!g_stop.load()) {
        if (::poll(fds.data(), fds.size(), 100) <= 0) {
            continue;  // a timeout, or a signal
        }
        for (std::size_t i = 0; i < fds.size(); ++i) {
            if ((fds[i].revents & POLLIN) == 0) {
                continue;
            }
            Pair& p = pairs[i / 2];
            const bool from_client = i % 2 == 0;
            sockaddr_in from{};
            socklen_t len = sizeof from;
            const ssize_t n = ::recvfrom(fds[i].fd, buf.data(), buf.size(), 0,
                                         reinterpret_cast<sockaddr*>(&from), &len);
            if (n < 0) {
                continue;
            }
            std::vector<std::uint8_t> d(buf.begin(), buf.begin() + n);
            if (from_client) {
                p.client = from;
            }
            if (!chaos.pass(d, from_client ? up : down, !from_client)) {
                continue;
            }
            if (from_client) {
                const sockaddr_in to = loopback(p.target_port);
                ::sendto(p.server_side, d.data(), d.size(), 0,
                         reinterpret_cast<const sockaddr*>(&to), sizeof to);
            } else if (p.client) {
                ::sendto(p.client_side, d.data(), d.size(), 0,
                         reinterpret_cast<const sockaddr*>(&*p.client), sizeof *p.client);
            }
        }
    }
    const auto json = [](const Counts& c) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "{\"forwarded\": %llu, \"dropped\": %llu, \"flipped\": %llu, "
                      "\"truncated\": %llu}",
                      static_cast<unsigned long long>(c.forwarded),
                      static_cast<unsigned long long>(c.dropped),
                      static_cast<unsigned long long>(c.flipped),
                      static_cast<unsigned long long>(c.truncated));
        return std::string(text);
    };
    std::printf("{\"to_vehicle\": %s, \"to_gateway\": %s}\n", json(up).c_str(), json(down).c_str());
    return 0;
}
