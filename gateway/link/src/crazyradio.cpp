// SPDX-License-Identifier: Apache-2.0
#include "cfguard/link/crazyradio.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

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

std::optional<std::string> Crazyradio::configure(const LinkUri& uri) {
    namespace rq = radio_request;
    const auto set = [this](std::uint8_t request, std::uint16_t value,
                            std::span<const std::uint8_t> data = {}) -> std::optional<std::string> {
        if (auto e = usb_->control_out(request, value, 0, data)) {
            return "configuring the Crazyradio failed: " + *e;
        }
        return std::nullopt;
    };
    const auto default_address = address_bytes(0xE7E7E7E7E7ull);
    const auto address = address_bytes(uri.address);
    // cflib's defaults first, then what the URI asks for (reference §1.4).
    for (auto step :
         {set(rq::kSetDataRate, 2), set(rq::kSetChannel, 2),
          set(rq::kSetAddress, 0, default_address), set(rq::kSetPower, 3),
          set(rq::kSetArc, kMaxRetries), set(rq::kSetArd, 0x80 | 32), set(rq::kAckEnable, 1),
          set(rq::kSetChannel, static_cast<std::uint16_t>(uri.channel)),
          set(rq::kSetDataRate, rate_code(uri.rate)), set(rq::kSetAddress, 0, address)}) {
        if (step) {
            return step;
        }
    }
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

struct RadioLink::State {
    std::unique_ptr<Crazyradio> radio;
    bool safelink = false;
    RadioLinkOptions options;

    std::mutex mutex;
    std::condition_variable to_send;    // uplink queue gained a packet, or stop
    std::condition_variable delivered;  // downlink queue gained a packet
    std::deque<std::vector<std::uint8_t>> uplink;
    std::deque<crtp::Packet> downlink;
    LinkStats stats;
    RadioStats radio_stats;
    std::deque<double> quality;
    double quality_sum = 0.0;
    bool stop = false;
    std::thread thread;

    // Poller-only state.
    bool up = false;
    bool down = false;

    void fail(std::string why) {
        const std::lock_guard lock(mutex);
        radio_stats.failed = true;
        radio_stats.failure = std::move(why);
        delivered.notify_all();
    }

    void score(double s) {
        quality.push_back(s);
        quality_sum += s;
        if (quality.size() > kQualityWindow) {
            quality_sum -= quality.front();
            quality.pop_front();
        }
        radio_stats.quality = quality_sum / static_cast<double>(quality.size());
    }

    void run() {
        std::optional<std::vector<std::uint8_t>> current;  // resent until acknowledged
        bool current_is_data = false;
        int empty_acks = 0;
        int lost_in_a_row = 0;
        while (true) {
            if (!current) {
                std::unique_lock lock(mutex);
                if (uplink.empty() && empty_acks > options.empty_acks_before_wait) {
                    to_send.wait_for(lock, options.wait_when_idle,
                                     [this] { return stop || !uplink.empty(); });
                }
                if (stop) {
                    return;
                }
                if (!uplink.empty()) {
                    current = std::move(uplink.front());
                    uplink.pop_front();
                    current_is_data = true;
                } else {
                    current = std::vector<std::uint8_t>{0xFF};
                    current_is_data = false;
                }
            } else {
                const std::lock_guard lock(mutex);
                if (stop) {
                    return;
                }
            }
            std::vector<std::uint8_t> air = *current;
            if (safelink) {
                air[0] = static_cast<std::uint8_t>((air[0] & 0xF3) | (up ? 0x08 : 0) |
                                                   (down ? 0x04 : 0));
            }
            auto r = radio->exchange(air);
            if (const auto* e = std::get_if<std::string>(&r)) {
                fail(*e);
                return;
            }
            const RadioAck& ack = std::get<RadioAck>(r);
            std::unique_lock lock(mutex);
            ++radio_stats.exchanges;
            radio_stats.retries += static_cast<std::uint64_t>(ack.retries);
            if (!ack.acked) {
                ++radio_stats.lost;
                score(0.0);
                if (++lost_in_a_row >= options.lost_in_a_row_limit) {
                    lock.unlock();
                    fail("too many packets lost: " + std::to_string(lost_in_a_row) +
                         " in a row without an acknowledgement (vehicle off or out of range?)");
                    return;
                }
                continue;  // the same packet again, with the same safelink bits
            }
            lost_in_a_row = 0;
            ++radio_stats.acks;
            score(1.0 - static_cast<double>(std::min(ack.retries, kMaxRetries + 1)) /
                            static_cast<double>(kMaxRetries + 1));
            if (current_is_data) {
                ++stats.sent;
            }
            current.reset();
            up = safelink ? !up : up;
            if (ack.payload.empty()) {
                ++empty_acks;
                continue;
            }
            const bool fresh = !safelink || (((ack.payload[0] & 0x04) != 0) == down);
            if (!fresh) {
                ++radio_stats.duplicates;
                ++empty_acks;
                continue;
            }
            down = safelink ? !down : down;
            if (is_null_header(ack.payload[0])) {
                ++empty_acks;
                continue;
            }
            empty_acks = 0;
            std::vector<std::uint8_t> bytes = ack.payload;
            bytes[0] &= 0xF3;  // the link bits are the carrier's, not the packet's
            auto p = crtp::Packet::parse(bytes);
            if (const auto* packet = std::get_if<crtp::Packet>(&p)) {
                if (downlink.size() >= kDeliveryLimit) {
                    downlink.pop_front();
                    ++radio_stats.dropped;
                }
                downlink.push_back(*packet);
                ++stats.received;
                delivered.notify_one();
            } else {
                ++stats.malformed;
            }
        }
    }
};

RadioLink::RadioLink(std::shared_ptr<State> state) : state_(std::move(state)) {}

std::variant<std::unique_ptr<RadioLink>, std::string> RadioLink::start(
    std::unique_ptr<Crazyradio> radio, bool safelink, RadioLinkOptions options) {
    auto s = std::make_shared<State>();
    s->radio = std::move(radio);
    s->safelink = safelink;
    s->options = options;
    if (safelink) {
        bool echoed = false;
        for (int i = 0; i < options.safelink_attempts && !echoed; ++i) {
            auto r = s->radio->exchange(kSafelinkHello);
            if (const auto* e = std::get_if<std::string>(&r)) {
                return *e;
            }
            const RadioAck& ack = std::get<RadioAck>(r);
            echoed = ack.acked && std::equal(ack.payload.begin(), ack.payload.end(),
                                             kSafelinkHello.begin(), kSafelinkHello.end());
        }
        if (!echoed) {
            return "the vehicle did not answer the safelink handshake in " +
                   std::to_string(options.safelink_attempts) +
                   " tries (off, out of range, or firmware without safelink: try safelink=0)";
        }
    }
    auto link = std::unique_ptr<RadioLink>(new RadioLink(s));
    s->thread = std::thread([raw = s.get()] { raw->run(); });
    return link;
}

RadioLink::~RadioLink() {
    {
        const std::lock_guard lock(state_->mutex);
        state_->stop = true;
    }
    state_->to_send.notify_all();
    if (state_->thread.joinable()) {
        state_->thread.join();
    }
}

bool RadioLink::send(const crtp::Packet& p) {
    std::array<std::uint8_t, crtp::Packet::kMaxPayload + 1> buf{};
    const std::size_t n = p.serialize(buf);
    const std::lock_guard lock(state_->mutex);
    if (state_->radio_stats.failed || state_->uplink.size() >= kQueueLimit) {
        ++state_->stats.send_errors;
        return false;
    }
    state_->uplink.emplace_back(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    state_->to_send.notify_one();
    return true;
}

std::optional<crtp::Packet> RadioLink::receive(std::chrono::milliseconds timeout) {
    std::unique_lock lock(state_->mutex);
    state_->delivered.wait_for(
        lock, timeout, [this] { return !state_->downlink.empty() || state_->radio_stats.failed; });
    if (state_->downlink.empty()) {
        return std::nullopt;
    }
    crtp::Packet p = state_->downlink.front();
    state_->downlink.pop_front();
    return p;
}

LinkStats RadioLink::stats() const {
    const std::lock_guard lock(state_->mutex);
    return state_->stats;
}

RadioStats RadioLink::radio_stats() const {
    const std::lock_guard lock(state_->mutex);
    return state_->radio_stats;
}

std::variant<std::unique_ptr<Link>, std::string> open_radio(const LinkUri& uri) {
    auto usb = open_usb_crazyradio(uri.dongle);
    if (auto* e = std::get_if<std::string>(&usb)) {
        return *e;
    }
    auto radio = std::make_unique<Crazyradio>(std::move(std::get<0>(usb)));
    if (auto e = radio->configure(uri)) {
        return *e;
    }
    auto link = RadioLink::start(std::move(radio), uri.safelink);
    if (auto* e = std::get_if<std::string>(&link)) {
        return *e;
    }
    return std::unique_ptr<Link>(std::move(std::get<0>(link)));
}

}  // namespace cfguard::gateway::link
