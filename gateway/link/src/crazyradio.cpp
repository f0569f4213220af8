// SPDX-License-Identifier: Apache-2.0
#include "cfguard/link/crazyradio.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>

namespace cfguard::gateway::link {

namespace {
constexpr std::chrono::milliseconds kUsbTimeout{100};
constexpr std::size_t kQueueLimit = 1000;     // uplink packets waiting for the air
constexpr std::size_t kDeliveryLimit = 4096;  // downlink packets waiting for receive()
constexpr std::size_t kQualityWindow = 100;   // exchanges the quality averages over
constexpr std::array<std::uint8_t, 3> kSafelinkHello{0xFF, 0x05, 0x01};
constexpr int kMaxRetries = 3;  // ARC as configured: the dongle's own retransmissions

std::uint16_t rate_code(LinkUri::DataRate r) {
    switch (r) {
        case LinkUri::DataRate::k250K:
            return 0;
        case LinkUri::DataRate::k1M:
            return 1;
        case LinkUri::DataRate::k2M:
            break;
    }
    return 2;
}

// The 40-bit address as the dongle wants it: most significant byte first.
std::array<std::uint8_t, 5> address_bytes(std::uint64_t address) {
    std::array<std::uint8_t, 5> b{};
    for (int i = 0; i < 5; ++i) {
        b[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(address >> (8 * (4 - i)));
    }
    return b;
}

bool is_null_header(std::uint8_t header) { return (header & 0xF3) == 0xF3; }
}  // namespace

std::optional<std::string> Crazyradio::setting(std::uint8_t request, std::uint16_t value,
                                               std::span<const std::uint8_t> data) {
    if (auto e = usb_->control_out(request, value, 0, data)) {
        tuned_.reset();  // unknown now: everything is sent again next time
        return "configuring the Crazyradio failed: " + *e;
    }
    return std::nullopt;
}

std::optional<std::string> Crazyradio::configure(const LinkUri& uri) {
    namespace rq = radio_request;
    // cflib's defaults first (reference §1.4), one request at a time, stopping at a failure...
    const auto default_address = address_bytes(0xE7E7E7E7E7ull);
    const std::tuple<std::uint8_t, std::uint16_t, std::span<const std::uint8_t>> defaults[] = {
        {rq::kSetDataRate, 2, {}},
        {rq::kSetChannel, 2, {}},
        {rq::kSetAddress, 0, default_address},
        {rq::kSetPower, 3, {}},
        {rq::kSetArc, kMaxRetries, {}},
        {rq::kSetArd, 0x80 | 32, {}},
        {rq::kAckEnable, 1, {}}};
    for (const auto& [request, value, data] : defaults) {
        if (auto e = setting(request, value, data)) {
            return e;
        }
    }
    // ... then what the URI asks for, all three sent.
    tuned_.reset();
    return tune(RadioTarget{uri.channel, uri.rate, uri.address});
}

std::optional<std::string> Crazyradio::tune(const RadioTarget& target) {
    namespace rq = radio_request;
    const bool all = !tuned_;
    if (all || tuned_->channel != target.channel) {
        if (auto e = setting(rq::kSetChannel, static_cast<std::uint16_t>(target.channel))) {
            return e;
        }
    }
    if (all || tuned_->rate != target.rate) {
        if (auto e = setting(rq::kSetDataRate, rate_code(target.rate))) {
            return e;
        }
    }
    if (all || tuned_->address != target.address) {
        const auto address = address_bytes(target.address);
        if (auto e = setting(rq::kSetAddress, 0, address)) {
            return e;
        }
    }
    tuned_ = target;
    return std::nullopt;
}

std::variant<RadioAck, std::string> Crazyradio::exchange(std::span<const std::uint8_t> packet) {
    if (packet.empty() || packet.size() > 32) {
        return std::string("a radio packet is 1 to 32 bytes");
    }
    if (auto e = usb_->bulk_out(packet, kUsbTimeout)) {
        return "sending to the Crazyradio failed: " + *e;
    }
    std::array<std::uint8_t, 64> in{};
    auto r = usb_->bulk_in(in, kUsbTimeout);
    if (const auto* e = std::get_if<std::string>(&r)) {
        return "reading the Crazyradio's answer failed: " + *e;
    }
    const std::size_t n = std::get<std::size_t>(r);
    RadioAck ack;
    if (n == 0) {
        return ack;  // no status byte: nothing acknowledged
    }
    ack.acked = (in[0] & 0x01) != 0;
    ack.power_detector = (in[0] & 0x02) != 0;
    ack.retries = in[0] >> 4;
    if (ack.acked) {
        ack.payload.assign(in.begin() + 1, in.begin() + static_cast<std::ptrdiff_t>(n));
    }
    return ack;
}

struct RadioLink::Peer {
    RadioTarget target;
    bool safelink = false;
    // Shared with the link's users, under Hub::mutex.
    std::deque<std::vector<std::uint8_t>> uplink;
    std::deque<crtp::Packet> downlink;
    std::condition_variable delivered;
    LinkStats stats;
    RadioStats radio_stats;
    std::deque<double> quality;
    double quality_sum = 0.0;
    bool detached = false;
    // The hub thread's own.
    std::optional<std::vector<std::uint8_t>> current;  // resent until acknowledged
    bool current_is_data = false;
    int empty_acks = 0;
    int lost_in_a_row = 0;
    bool up = false;
    bool down = false;

    void score(double v) {
        quality.push_back(v);
        quality_sum += v;
        if (quality.size() > kQualityWindow) {
            quality_sum -= quality.front();
            quality.pop_front();
        }
        radio_stats.quality = quality_sum / static_cast<double>(quality.size());
    }
    void fail(std::string why) {
        radio_stats.failed = true;
        radio_stats.failure = std::move(why);
        delivered.notify_all();
    }
};

struct RadioLink::Hub {
    Hub(std::unique_ptr<Crazyradio> r, RadioLinkOptions o) : radio(std::move(r)), options(o) {
        thread = std::thread([this] { run(); });
    }
    ~Hub() {
        {
            const std::lock_guard lock(mutex);
            stop = true;
        }
        to_send.notify_all();
        thread.join();
    }
    Hub(const Hub&) = delete;
    Hub& operator=(const Hub&) = delete;

    std::unique_ptr<Crazyradio> radio;
    RadioLinkOptions options;
    std::mutex radio_mutex;  // one exchange at a time: the thread's and the handshakes'
    std::mutex mutex;        // the peers and their shared fields
    std::condition_variable to_send;
    std::vector<std::shared_ptr<Peer>> peers;
    std::size_t next = 0;
    bool stop = false;
    std::optional<std::string> usb_failure;
    std::thread thread;

    [[nodiscard]] bool idle(const Peer& p) const {
        return p.radio_stats.failed ||
               (p.uplink.empty() && !p.current && p.empty_acks > options.empty_acks_before_wait);
    }

    // Under `mutex`: the next vehicle to talk to, round-robin over the live ones.
    std::shared_ptr<Peer> pick() {
        for (std::size_t k = 0; k < peers.size(); ++k) {
            const std::size_t i = (next + k) % peers.size();
            if (!peers[i]->radio_stats.failed) {
                next = i + 1;
                return peers[i];
            }
        }
        return nullptr;
    }

    void fail_all(const std::string& why) {
        const std::lock_guard lock(mutex);
        usb_failure = why;
        for (auto& p : peers) {
            p->fail(why);
        }
    }

    void run() {
        while (true) {
            std::shared_ptr<Peer> peer;
            std::vector<std::uint8_t> air;
            {
                std::unique_lock lock(mutex);
                std::erase_if(peers, [](const auto& p) { return p->detached; });
                const bool all_idle = std::all_of(peers.begin(), peers.end(),
                                                  [this](const auto& p) { return idle(*p); });
                if (all_idle && !stop) {
                    const auto wait = peers.empty() || usb_failure ? std::chrono::milliseconds(100)
                                                                   : options.wait_when_idle;
                    to_send.wait_for(lock, wait, [this] {
                        return stop || std::any_of(peers.begin(), peers.end(), [](const auto& p) {
                                   return !p->uplink.empty() && !p->radio_stats.failed;
                               });
                    });
                }
                if (stop) {
                    return;
                }
                if (usb_failure || (peer = pick()) == nullptr) {
                    continue;
                }
                if (!peer->current) {
                    if (!peer->uplink.empty()) {
                        peer->current = std::move(peer->uplink.front());
                        peer->uplink.pop_front();
                        peer->current_is_data = true;
                    } else {
                        peer->current = std::vector<std::uint8_t>{0xFF};
                        peer->current_is_data = false;
                    }
                }
                air = *peer->current;
                if (peer->safelink) {
                    air[0] = static_cast<std::uint8_t>((air[0] & 0xF3) | (peer->up ? 0x08 : 0) |
                                                       (peer->down ? 0x04 : 0));
                }
            }
            std::variant<RadioAck, std::string> r;
            {
                const std::lock_guard radio_lock(radio_mutex);
                if (auto e = radio->tune(peer->target)) {
                    r = *e;
                } else {
                    r = radio->exchange(air);
                }
            }
            if (const auto* e = std::get_if<std::string>(&r)) {
                fail_all(*e);
                continue;
            }
            const std::lock_guard lock(mutex);
            handle(*peer, std::get<RadioAck>(r));
        }
    }

    // Under `mutex`: what one exchange with `p` came back with.
    void handle(Peer& p, const RadioAck& ack) {
        ++p.radio_stats.exchanges;
        p.radio_stats.retries += static_cast<std::uint64_t>(ack.retries);
        if (!ack.acked) {
            ++p.radio_stats.lost;
            p.score(0.0);
            if (++p.lost_in_a_row >= options.lost_in_a_row_limit) {
                p.fail("too many packets lost: " + std::to_string(p.lost_in_a_row) +
                       " in a row without an acknowledgement (vehicle off or out of range?)");
            }
            return;  // the same packet again next turn, with the same safelink bits
        }
        p.lost_in_a_row = 0;
        ++p.radio_stats.acks;
        p.score(1.0 - static_cast<double>(std::min(ack.retries, kMaxRetries + 1)) /
                          static_cast<double>(kMaxRetries + 1));
        if (p.current_is_data) {
            ++p.stats.sent;
        }
        p.current.reset();
        p.up = p.safelink ? !p.up : p.up;
        if (ack.payload.empty()) {
            ++p.empty_acks;
            return;
        }
        if (p.safelink && ((ack.payload[0] & 0x04) != 0) != p.down) {
            ++p.radio_stats.duplicates;
            ++p.empty_acks;
            return;
        }
        p.down = p.safelink ? !p.down : p.down;
        if (is_null_header(ack.payload[0])) {
            ++p.empty_acks;
            return;
        }
        p.empty_acks = 0;
        std::vector<std::uint8_t> bytes = ack.payload;
        bytes[0] &= 0xF3;  // the link bits are the carrier's, not the packet's
        auto parsed = crtp::Packet::parse(bytes);
        if (const auto* packet = std::get_if<crtp::Packet>(&parsed)) {
            if (p.downlink.size() >= kDeliveryLimit) {
                p.downlink.pop_front();
                ++p.radio_stats.dropped;
            }
            p.downlink.push_back(*packet);
            ++p.stats.received;
            p.delivered.notify_one();
        } else {
            ++p.stats.malformed;
        }
    }
};

RadioLink::RadioLink(std::shared_ptr<Hub> hub, std::shared_ptr<Peer> peer)
    : hub_(std::move(hub)), peer_(std::move(peer)) {}

std::variant<std::unique_ptr<RadioLink>, std::string> RadioLink::attach(
    const std::shared_ptr<Hub>& hub, const RadioTarget& target, bool safelink) {
    auto peer = std::make_shared<Peer>();
    peer->target = target;
    peer->safelink = safelink;
    if (safelink) {
        bool echoed = false;
        const std::lock_guard radio_lock(hub->radio_mutex);
        for (int i = 0; i < hub->options.safelink_attempts && !echoed; ++i) {
            if (auto e = hub->radio->tune(target)) {
                return *e;
            }
            auto r = hub->radio->exchange(kSafelinkHello);
            if (const auto* e = std::get_if<std::string>(&r)) {
                return *e;
            }
            const RadioAck& ack = std::get<RadioAck>(r);
            echoed = ack.acked && std::equal(ack.payload.begin(), ack.payload.end(),
                                             kSafelinkHello.begin(), kSafelinkHello.end());
        }
        if (!echoed) {
            return "the vehicle did not answer the safelink handshake in " +
                   std::to_string(hub->options.safelink_attempts) +
                   " tries (off, out of range, or firmware without safelink: try safelink=0)";
        }
    }
    {
        const std::lock_guard lock(hub->mutex);
        if (hub->usb_failure) {
            return *hub->usb_failure;
        }
        hub->peers.push_back(peer);
    }
    hub->to_send.notify_all();
    return std::unique_ptr<RadioLink>(new RadioLink(hub, peer));
}

std::variant<std::unique_ptr<RadioLink>, std::string> RadioLink::start(
    std::unique_ptr<Crazyradio> radio, bool safelink, RadioLinkOptions options) {
    const RadioTarget target = radio->tuned().value_or(RadioTarget{});
    auto hub = std::make_shared<Hub>(std::move(radio), options);
    return attach(hub, target, safelink);
}

RadioLink::~RadioLink() {
    {
        const std::lock_guard lock(hub_->mutex);
        peer_->detached = true;
    }
    hub_->to_send.notify_all();
}

bool RadioLink::send(const crtp::Packet& p) {
    std::array<std::uint8_t, crtp::Packet::kMaxPayload + 1> buf{};
    const std::size_t n = p.serialize(buf);
    {
        const std::lock_guard lock(hub_->mutex);
        if (peer_->radio_stats.failed || peer_->uplink.size() >= kQueueLimit) {
            ++peer_->stats.send_errors;
            return false;
        }
        peer_->uplink.emplace_back(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    }
    hub_->to_send.notify_all();
    return true;
}

std::optional<crtp::Packet> RadioLink::receive(std::chrono::milliseconds timeout) {
    std::unique_lock lock(hub_->mutex);
    peer_->delivered.wait_for(
        lock, timeout, [this] { return !peer_->downlink.empty() || peer_->radio_stats.failed; });
    if (peer_->downlink.empty()) {
        return std::nullopt;
    }
    crtp::Packet p = peer_->downlink.front();
    peer_->downlink.pop_front();
    return p;
}

LinkStats RadioLink::stats() const {
    const std::lock_guard lock(hub_->mutex);
    return peer_->stats;
}

RadioStats RadioLink::radio_stats() const {
    const std::lock_guard lock(hub_->mutex);
    return peer_->radio_stats;
}

RadioHub::RadioHub(std::unique_ptr<Crazyradio> radio, RadioLinkOptions options)
    : hub_(std::make_shared<RadioLink::Hub>(std::move(radio), options)) {}

std::variant<std::unique_ptr<RadioLink>, std::string> RadioHub::attach(const RadioTarget& target,
                                                                       bool safelink) {
    return RadioLink::attach(hub_, target, safelink);
}

std::variant<std::unique_ptr<Link>, std::string> open_radio(const LinkUri& uri) {
    // One hub per dongle in this process: every link on dongle N shares its air time.
    static std::mutex registry_mutex;
    static std::map<int, std::weak_ptr<RadioLink::Hub>> registry;
    std::shared_ptr<RadioLink::Hub> hub;
    {
        const std::lock_guard lock(registry_mutex);
        hub = registry[uri.dongle].lock();
        if (hub) {
            const std::lock_guard hub_lock(hub->mutex);
            if (hub->usb_failure) {
                hub.reset();  // a dongle that failed (unplugged?) is opened afresh
            }
        }
        if (!hub) {
            auto usb = open_usb_crazyradio(uri.dongle);
            if (auto* e = std::get_if<std::string>(&usb)) {
                return *e;
            }
            auto radio = std::make_unique<Crazyradio>(std::move(std::get<0>(usb)));
            if (auto e = radio->configure(uri)) {
                return *e;
            }
            hub = std::make_shared<RadioLink::Hub>(std::move(radio), RadioLinkOptions{});
            registry[uri.dongle] = hub;
        }
    }
    auto link =
        RadioLink::attach(hub, RadioTarget{uri.channel, uri.rate, uri.address}, uri.safelink);
    if (auto* e = std::get_if<std::string>(&link)) {
        return *e;
    }
    return std::unique_ptr<Link>(std::move(std::get<0>(link)));
}

}  // namespace cfguard::gateway::link
