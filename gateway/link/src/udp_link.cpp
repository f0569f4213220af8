// SPDX-License-Identifier: Apache-2.0
// udp://HOST:PORT: one CRTP packet per datagram, no checksum, as the current official client and
// the software-in-the-loop firmware use (reference §13-§14).
#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>

#include "cfguard/link/crazyradio.hpp"
#include "cfguard/link/link.hpp"

namespace cfguard::gateway::link {

namespace {

constexpr std::size_t kMaxDatagram = 64;  // larger than any CRTP packet, so oversize is seen

std::string last_error() { return std::strerror(errno); }

/// Owns a socket descriptor.
class Socket {
public:
    explicit Socket(int fd) : fd_(fd) {}
    Socket(const Socket&) = delete;
    Socket& operator=(const Socket&) = delete;
    ~Socket() {
        if (fd_ >= 0) {
            ::close(fd_);
        }
    }
    [[nodiscard]] int fd() const { return fd_; }

private:
    int fd_;
};

std::variant<sockaddr_storage, std::string> resolve(const std::string& host, std::uint16_t port,
                                                    socklen_t& len, bool passive) {
    addrinfo hints{};
    hints.ai_family = AF_INET;  // the project's loopback-first defaults are IPv4
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = passive ? AI_PASSIVE : 0;
    addrinfo* res = nullptr;
    const std::string service = std::to_string(port);
    const int rc =
        ::getaddrinfo(host.empty() ? nullptr : host.c_str(), service.c_str(), &hints, &res);
    if (rc != 0 || res == nullptr) {
        return "cannot resolve '" + host + "': " + ::gai_strerror(rc);
    }
    sockaddr_storage addr{};
    std::memcpy(&addr, res->ai_addr, res->ai_addrlen);
    len = static_cast<socklen_t>(res->ai_addrlen);
    ::freeaddrinfo(res);
    return addr;
}

/// Shared by both ends: datagram in, packet out, with the counters.
class UdpEnd {
public:
    explicit UdpEnd(int fd) : socket_(fd) {}

    std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout, sockaddr_storage* from,
                                        socklen_t* from_len) {
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        const bool wait = timeout.count() > 0;
        for (;;) {
            if (next_ == count_) {
                if (wait) {
                    // Rounded up: truncating 0.9 ms to 0 would turn every short wait into a
                    // busy poll.
                    const auto left = std::chrono::ceil<std::chrono::milliseconds>(
                        deadline - std::chrono::steady_clock::now());
                    pollfd pfd{socket_.fd(), POLLIN, 0};
                    const int ready =
                        ::poll(&pfd, 1, static_cast<int>(std::max<long long>(0, left.count())));
                    if (ready <= 0) {
                        return std::nullopt;
                    }
                }
                // Whatever has queued up, in one call: a paced drain (the gateway's tick) takes
                // a vehicle's 8 or so packets of 10 ms in one system call instead of one each.
                if (!fill()) {
                    return std::nullopt;
                }
            }
            const Datagram& d = batch_[next_++];
            auto parsed = crtp::Packet::parse(std::span<const std::uint8_t>(d.data.data(), d.size));
            if (const auto* p = std::get_if<crtp::Packet>(&parsed)) {
                const std::lock_guard lock(mutex_);
                ++stats_.received;
                if (from != nullptr) {
                    *from = d.from;
                    *from_len = d.from_len;
                }
                return *p;
            }
            const std::lock_guard lock(mutex_);
            ++stats_.malformed;  // and wait on for a good one
        }
    }

    bool send_to(const crtp::Packet& p, const sockaddr* to, socklen_t to_len) {
        std::array<std::uint8_t, crtp::Packet::kMaxPayload + 1> buf{};
        const std::size_t n = p.serialize(buf);
        const ssize_t sent = to == nullptr ? ::send(socket_.fd(), buf.data(), n, 0)
                                           : ::sendto(socket_.fd(), buf.data(), n, 0, to, to_len);
        const std::lock_guard lock(mutex_);
        if (sent != static_cast<ssize_t>(n)) {
            ++stats_.send_errors;
            return false;
        }
        ++stats_.sent;
        return true;
    }

    [[nodiscard]] LinkStats stats() const {
        const std::lock_guard lock(mutex_);
        return stats_;
    }
    [[nodiscard]] int fd() const { return socket_.fd(); }

private:
    static constexpr std::size_t kBatch = 16;
    struct Datagram {
        std::array<std::uint8_t, kMaxDatagram> data{};
        std::size_t size = 0;
        sockaddr_storage from{};
        socklen_t from_len = 0;
    };

    /// Reads up to kBatch queued datagrams without waiting; false when there was none.
    bool fill() {
        std::array<mmsghdr, kBatch> msgs{};
        std::array<iovec, kBatch> iov{};
        for (std::size_t i = 0; i < kBatch; ++i) {
            iov[i] = {batch_[i].data.data(), batch_[i].data.size()};
            msgs[i].msg_hdr.msg_name = &batch_[i].from;
            msgs[i].msg_hdr.msg_namelen = sizeof batch_[i].from;
            msgs[i].msg_hdr.msg_iov = &iov[i];
            msgs[i].msg_hdr.msg_iovlen = 1;
        }
        const int n = ::recvmmsg(socket_.fd(), msgs.data(), kBatch, MSG_DONTWAIT, nullptr);
        if (n <= 0) {
            next_ = count_ = 0;
            return false;
        }
        for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
            // A datagram longer than the buffer arrives truncated to it, and then fails to
            // parse: more than any CRTP packet.
            batch_[i].size = msgs[i].msg_len;
            batch_[i].from_len = msgs[i].msg_hdr.msg_namelen;
        }
        next_ = 0;
        count_ = static_cast<std::size_t>(n);
        return true;
    }

    Socket socket_;
    // Touched by the receiving thread only (one receiver, link.hpp).
    std::array<Datagram, kBatch> batch_{};
    std::size_t next_ = 0;
    std::size_t count_ = 0;
    mutable std::mutex mutex_;
    LinkStats stats_;
};

class UdpClient final : public Link {
public:
    explicit UdpClient(int fd) : end_(fd) {}
    bool send(const crtp::Packet& p) override { return end_.send_to(p, nullptr, 0); }
    std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout) override {
        return end_.receive(timeout, nullptr, nullptr);
    }
    [[nodiscard]] LinkStats stats() const override { return end_.stats(); }

private:
    UdpEnd end_;
};

class UdpServerImpl final : public UdpServer {
public:
    UdpServerImpl(int fd, std::uint16_t port) : end_(fd), port_(port) {}
    bool send(const crtp::Packet& p) override {
        sockaddr_storage peer{};
        socklen_t len = 0;
        {
            const std::lock_guard lock(peer_mutex_);
            if (peer_len_ == 0) {
                return false;  // nobody has spoken yet
            }
            peer = peer_;
            len = peer_len_;
        }
        return end_.send_to(p, reinterpret_cast<const sockaddr*>(&peer), len);
    }
    std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout) override {
        sockaddr_storage from{};
        socklen_t len = 0;
        auto p = end_.receive(timeout, &from, &len);
        if (p) {
            const std::lock_guard lock(peer_mutex_);
            peer_ = from;
            peer_len_ = len;
        }
        return p;
    }
    [[nodiscard]] LinkStats stats() const override { return end_.stats(); }
    [[nodiscard]] std::uint16_t port() const override { return port_; }

private:
    UdpEnd end_;
    std::uint16_t port_;
    std::mutex peer_mutex_;
    sockaddr_storage peer_{};
    socklen_t peer_len_ = 0;
};

}  // namespace

std::variant<std::unique_ptr<Link>, std::string> open_udp(const std::string& host,
                                                          std::uint16_t port) {
    socklen_t len = 0;
    auto addr = resolve(host, port, len, false);
    if (const auto* e = std::get_if<std::string>(&addr)) {
        return *e;
    }
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        return "cannot create a UDP socket: " + last_error();
    }
    auto link = std::make_unique<UdpClient>(fd);
    const auto& a = std::get<sockaddr_storage>(addr);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), len) != 0) {
        return "cannot reach udp://" + host + ":" + std::to_string(port) + ": " + last_error();
    }
    return std::unique_ptr<Link>(std::move(link));
}

std::variant<std::unique_ptr<UdpServer>, std::string> UdpServer::bind(
    const std::string& bind_address, std::uint16_t port) {
    socklen_t len = 0;
    auto addr = resolve(bind_address, port, len, true);
    if (const auto* e = std::get_if<std::string>(&addr)) {
        return *e;
    }
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        return "cannot create a UDP socket: " + last_error();
    }
    const auto& a = std::get<sockaddr_storage>(addr);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&a), len) != 0) {
        const std::string why = last_error();
        ::close(fd);
        return "cannot bind " + bind_address + ":" + std::to_string(port) + ": " + why;
    }
    sockaddr_in bound{};
    socklen_t bound_len = sizeof bound;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &bound_len);
    return std::unique_ptr<UdpServer>(std::make_unique<UdpServerImpl>(fd, ntohs(bound.sin_port)));
}

std::variant<std::unique_ptr<Link>, std::string> open_link(std::string_view uri) {
    auto parsed = parse_uri(uri);
    if (const auto* e = std::get_if<std::string>(&parsed)) {
        return *e;
    }
    const auto& u = std::get<LinkUri>(parsed);
    if (u.scheme == LinkUri::Scheme::kRadio) {
        return open_radio(u);
    }
    return open_udp(u.host, u.port);
}

}  // namespace cfguard::gateway::link
