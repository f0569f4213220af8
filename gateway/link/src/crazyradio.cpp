// SPDX-License-Identifier: Apache-2.0
#include "cfguard/link/crazyradio.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>

#include "cfguard/crtp/app.hpp"

namespace cfguard::gateway::link {

namespace {
constexpr std::chrono::milliseconds kUsbTimeout{1000};  // cflib's
constexpr std::size_t kQueueLimit = 1000;               // bulk uplink packets waiting for the air
constexpr std::size_t kDeliveryLimit = 4096;            // downlink packets waiting for receive()
constexpr std::size_t kQualityWindow = 100;             // exchanges the quality averages over
constexpr std::array<std::uint8_t, 3> kSafelinkOn{0xFF, 0x05, 0x01};
constexpr std::array<std::uint8_t, 3> kSafelinkOff{0xFF, 0x05, 0x00};
constexpr std::uint8_t kLinkBits = 0x0C;  // cflib's header bits 3..2 without safelink

/// Which lane of the uplink a packet waits in (RadioLink): what may not wait behind others.
enum class Lane : std::uint8_t { kUrgent, kCommander, kBulk };
struct LaneRule {
    std::uint8_t port;
    int channel;  // -1: any
    int first;    // -1: any first payload byte
    Lane lane;
    bool setpoint;  // a newer one replaces it while it waits
};
// First match wins; everything else is bulk (reference §1.2, §6).
constexpr std::array<LaneRule, 9> kLanes{{
    {6, 1, 3, Lane::kUrgent, false},  // localization EMERGENCY_STOP
    {6, 1, 4, Lane::kUrgent, false},  // its watchdog
    {9, 1, 3, Lane::kUrgent, false},  // supervisor EMERGENCY_STOP (protocol 12)
    {9, 1, 4, Lane::kUrgent, false},  // its watchdog
    {13, crtp::kAppChannel, crtp::kAppMagic | crtp::kAppVersion, Lane::kUrgent, false},
    {3, 0, -1, Lane::kCommander, true},    // legacy RPYT setpoint
    {7, 0, -1, Lane::kCommander, true},    // generic setpoint
    {7, 1, -1, Lane::kCommander, false},   // NOTIFY_SETPOINT_STOP: after what came before
    {8, -1, -1, Lane::kCommander, false},  // high-level commander
}};
constexpr const LaneRule* lane_rule(std::uint8_t header, std::optional<std::uint8_t> first) {
    for (const auto& r : kLanes) {
        if ((header >> 4) == r.port && (r.channel < 0 || (header & 0x03) == r.channel) &&
            (r.first < 0 || (first && *first == r.first))) {
            return &r;
        }
    }
    return nullptr;
}
static_assert(lane_rule(0x60 | 1, std::uint8_t{3})->lane == Lane::kUrgent);
static_assert(lane_rule(0x70, std::uint8_t{10})->setpoint);
static_assert(!lane_rule(0x71, std::uint8_t{0})->setpoint);
static_assert(lane_rule(0x21, std::uint8_t{0}) == nullptr, "param reads are bulk");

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

double dongle_version(std::uint16_t bcd_device) {
    char text[16];
    std::snprintf(text, sizeof text, "%x.%x", bcd_device >> 8, bcd_device & 0xFF);
    return std::strtod(text, nullptr);
}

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
    const double v = version();
    if (v < 0.3) {
        char text[96];
        std::snprintf(text, sizeof text,
                      "the Crazyradio's firmware is %.2g; 0.3 or later is needed (update it)", v);
        return std::string(text);
    }
    // cflib's defaults first (reference §1.4), one request at a time, stopping at a failure...
    const auto default_address = address_bytes(0xE7E7E7E7E7ull);
    using Setting = std::tuple<std::uint8_t, std::uint16_t, std::span<const std::uint8_t>>;
    std::vector<Setting> defaults{{rq::kSetDataRate, 2, {}}, {rq::kSetChannel, 2, {}}};
    if (v >= 0.4) {  // what older dongle firmware has not
        defaults.insert(defaults.end(), {{rq::kSetContCarrier, 0, {}},
                                         {rq::kSetAddress, 0, default_address},
                                         {rq::kSetPower, 3, {}},
                                         {rq::kSetArc, kArc, {}},
                                         {rq::kSetArd, 0x80 | 32, {}},
                                         {rq::kAckEnable, 1, {}}});
    }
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
        ack.retries = kArc;
        return ack;  // no status byte (timed out): nothing acknowledged
    }
    ack.acked = (in[0] & 0x01) != 0;
    ack.power_detector = (in[0] & 0x02) != 0;
    // A lost packet's status is 0x00 after every retry: counted as ARC retries, as cflib does.
    ack.retries = in[0] == 0 ? kArc : in[0] >> 4;
    if (ack.acked) {
        ack.payload.assign(in.begin() + 1, in.begin() + static_cast<std::ptrdiff_t>(n));
    }
    return ack;
}

struct RadioLink::Peer {
    struct Waiting {
        std::vector<std::uint8_t> bytes;
        std::chrono::steady_clock::time_point queued;
        bool setpoint = false;
    };
    RadioTarget target;
    bool safelink = false;
    std::chrono::microseconds min_interval{};
    // Shared with the link's users, under Hub::mutex.
    std::array<std::deque<Waiting>, 3> lanes;  // by Lane
    std::deque<crtp::Packet> downlink;
    std::condition_variable delivered;
    LinkStats stats;
    RadioStats radio_stats;
    std::deque<double> quality;
    double quality_sum = 0.0;
    bool detached = false;
    // The hub thread's own.
    std::optional<Waiting> current;  // resent until acknowledged
    bool current_is_data = false;
    int empty_acks = 0;
    int lost_in_a_row = 0;
    bool up = false;
    bool down = false;
    std::chrono::steady_clock::time_point next_allowed{};

    [[nodiscard]] bool has_queued() const {
        return std::any_of(lanes.begin(), lanes.end(), [](const auto& l) { return !l.empty(); });
    }
    std::optional<Waiting> pop() {
        for (auto& l : lanes) {
            if (!l.empty()) {
                Waiting w = std::move(l.front());
                l.pop_front();
                return w;
            }
        }
        return std::nullopt;
    }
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
    int usb_errors_in_a_row = 0;
    std::optional<std::string> usb_failure;
    std::thread thread;

    [[nodiscard]] bool idle(const Peer& p) const {
        return p.radio_stats.failed ||
               (!p.has_queued() && !p.current && p.empty_acks > options.empty_acks_before_wait);
    }

    // Under `mutex`: the next vehicle to talk to, round-robin over the live ones whose rate
    // limit lets them; `wait_until` says when the first held back one may go.
    std::shared_ptr<Peer> pick(std::chrono::steady_clock::time_point now,
                               std::optional<std::chrono::steady_clock::time_point>& wait_until) {
        for (std::size_t k = 0; k < peers.size(); ++k) {
            const std::size_t i = (next + k) % peers.size();
            Peer& p = *peers[i];
            if (p.radio_stats.failed) {
                continue;
            }
            if (now < p.next_allowed) {
                wait_until = std::min(wait_until.value_or(p.next_allowed), p.next_allowed);
                continue;
            }
            next = i + 1;
            return peers[i];
        }
        return nullptr;
    }

    void fail_all(const std::string& why) {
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
                    for (auto& p : peers) {
                        ++p->radio_stats.idle_waits;
                    }
                    to_send.wait_for(lock, wait, [this] {
                        return stop || std::any_of(peers.begin(), peers.end(), [](const auto& p) {
                                   return p->has_queued() && !p->radio_stats.failed;
                               });
                    });
                }
                if (stop) {
                    return;
                }
                std::optional<std::chrono::steady_clock::time_point> wait_until;
                const auto now = std::chrono::steady_clock::now();
                if (usb_failure) {
                    continue;
                }
                if ((peer = pick(now, wait_until)) == nullptr) {
                    if (wait_until) {
                        to_send.wait_until(lock, *wait_until, [this] { return stop; });
                    }
                    continue;
                }
                if (peer->min_interval.count() > 0) {
                    peer->next_allowed = now + peer->min_interval;
                }
                if (!peer->current) {
                    if (auto w = peer->pop()) {
                        peer->current = std::move(*w);
                        peer->current_is_data = true;
                    } else {
                        peer->current = Peer::Waiting{{0xFF}, now, false};
                        peer->current_is_data = false;
                    }
                }
                air = peer->current->bytes;
                air[0] = peer->safelink
                             ? static_cast<std::uint8_t>((air[0] & 0xF3) | (peer->up ? 0x08 : 0) |
                                                         (peer->down ? 0x04 : 0))
                             : static_cast<std::uint8_t>(air[0] | kLinkBits);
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
            const std::lock_guard lock(mutex);
            if (const auto* e = std::get_if<std::string>(&r)) {
                // cflib takes a USB error as a lost exchange; many in a row: the dongle is gone.
                ++peer->radio_stats.usb_errors;
                if (++usb_errors_in_a_row >= options.usb_errors_in_a_row_limit) {
                    fail_all(*e + " (" + std::to_string(usb_errors_in_a_row) + " in a row)");
                    continue;
                }
                RadioAck lost;
                lost.retries = Crazyradio::kArc;
                handle(*peer, lost);
                continue;
            }
            usb_errors_in_a_row = 0;
            handle(*peer, std::get<RadioAck>(r));
        }
    }

    // Under `mutex`: what one exchange with `p` came back with.
    void handle(Peer& p, const RadioAck& ack) {
        ++p.radio_stats.exchanges;
        p.radio_stats.retries += static_cast<std::uint64_t>(ack.retries);
        p.score(static_cast<double>(10 - std::min(ack.retries, 10)) / 10.0);
        if (!ack.acked) {
            ++p.radio_stats.lost;
            if (++p.lost_in_a_row >= options.lost_in_a_row_limit) {
                p.fail("too many packets lost: " + std::to_string(p.lost_in_a_row) +
                       " in a row without an acknowledgement (vehicle off or out of range?)");
            }
            return;  // the same packet again next turn, with the same safelink bits
        }
        p.lost_in_a_row = 0;
        ++p.radio_stats.acks;
        if (p.current_is_data) {
            ++p.stats.sent;
            if (p.current->setpoint) {
                const auto age = std::chrono::duration_cast<std::chrono::microseconds>(
                                     std::chrono::steady_clock::now() - p.current->queued)
                                     .count();
                p.radio_stats.setpoint_age_us = age;
                p.radio_stats.setpoint_age_max_us =
                    std::max(p.radio_stats.setpoint_age_max_us, age);
            }
        }
        p.current.reset();
        p.up = p.safelink ? !p.up : p.up;
        if (ack.payload.empty()) {
            ++p.empty_acks;  // no payload at all: nothing of the vehicle's came with it
            return;
        }
        p.empty_acks = 0;  // the vehicle answered, even if only its null ACK
        if (p.safelink && ((ack.payload[0] & 0x04) != 0) != p.down) {
            ++p.radio_stats.duplicates;
            return;
        }
        p.down = p.safelink ? !p.down : p.down;
        std::vector<std::uint8_t> bytes = ack.payload;
        if (is_null_header(bytes[0])) {
            if (bytes.size() >= 3 && bytes[1] == 0x01) {
                // An nRF built with RSSI_ACK_PACKET: F3 01 RSSI, the uplink's strength in -dBm.
                p.radio_stats.rssi_dbm = -static_cast<double>(bytes[2]);
                return;
            }
            if (bytes.size() == 1) {
                return;  // the null ACK
            }
            // Anything else on the null header (bootloader replies) is the reader's.
        }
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
    const std::shared_ptr<Hub>& hub, const RadioTarget& target, LinkUri::Safelink safelink,
    std::chrono::microseconds min_interval) {
    auto peer = std::make_shared<Peer>();
    peer->target = target;
    peer->min_interval = min_interval;
    // The handshake both ways: the vehicle echoes FF 05 x and resets its counters.
    const auto& hello = safelink == LinkUri::Safelink::kOff ? kSafelinkOff : kSafelinkOn;
    bool echoed = false;
    {
        const std::lock_guard radio_lock(hub->radio_mutex);
        for (int i = 0; i < hub->options.safelink_attempts && !echoed; ++i) {
            if (auto e = hub->radio->tune(target)) {
                return *e;
            }
            auto r = hub->radio->exchange(hello);
            if (const auto* e = std::get_if<std::string>(&r)) {
                return *e;
            }
            const RadioAck& ack = std::get<RadioAck>(r);
            echoed = ack.acked &&
                     std::equal(ack.payload.begin(), ack.payload.end(), hello.begin(), hello.end());
        }
    }
    if (!echoed && safelink == LinkUri::Safelink::kOn) {
        return "the vehicle did not answer the safelink handshake in " +
               std::to_string(hub->options.safelink_attempts) +
               " tries (off, out of range, or firmware without safelink: try safelink=0)";
    }
    peer->safelink = echoed && safelink != LinkUri::Safelink::kOff;
    peer->radio_stats.safelink = peer->safelink;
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
    std::unique_ptr<Crazyradio> radio, LinkUri::Safelink safelink, RadioLinkOptions options) {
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
    const auto payload = p.payload();
    const LaneRule* rule = lane_rule(
        p.header(), payload.empty() ? std::nullopt : std::optional<std::uint8_t>(payload[0]));
    const Lane lane = rule != nullptr ? rule->lane : Lane::kBulk;
    Peer::Waiting w{{buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)},
                    std::chrono::steady_clock::now(),
                    rule != nullptr && rule->setpoint};
    {
        const std::lock_guard lock(hub_->mutex);
        auto& queue = peer_->lanes[static_cast<std::size_t>(lane)];
        if (peer_->radio_stats.failed || (lane == Lane::kBulk && queue.size() >= kQueueLimit)) {
            ++peer_->stats.send_errors;
            return false;
        }
        // The newest setpoint replaces one of its kind still waiting at the lane's end: the
        // vehicle flies what the sender wants now (and it keeps its place, so no command that
        // came after the old one is overtaken).
        if (w.setpoint && !queue.empty() && queue.back().setpoint &&
            (queue.back().bytes[0] & 0xF3) == (w.bytes[0] & 0xF3)) {
            w.queued = queue.back().queued;  // its age is the oldest wish it stands for
            queue.back() = std::move(w);
            ++peer_->radio_stats.setpoints_replaced;
        } else {
            queue.push_back(std::move(w));
        }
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

std::variant<std::unique_ptr<RadioLink>, std::string> RadioHub::attach(
    const RadioTarget& target, LinkUri::Safelink safelink, std::chrono::microseconds min_interval) {
    return RadioLink::attach(hub_, target, safelink, min_interval);
}

std::variant<std::unique_ptr<Link>, std::string> open_radio(const LinkUri& uri) {
    // One hub per dongle in this process: every link on dongle N shares its air time.
    static std::mutex registry_mutex;
    static std::map<std::string, std::weak_ptr<RadioLink::Hub>> registry;
    const std::string key = uri.serial.empty() ? std::to_string(uri.dongle) : uri.serial;
    std::shared_ptr<RadioLink::Hub> hub;
    {
        const std::lock_guard lock(registry_mutex);
        hub = registry[key].lock();
        if (hub) {
            const std::lock_guard hub_lock(hub->mutex);
            if (hub->usb_failure) {
                hub.reset();  // a dongle that failed (unplugged?) is opened afresh
            }
        }
        if (!hub) {
            auto usb = open_usb_crazyradio(uri.dongle, uri.serial);
            if (auto* e = std::get_if<std::string>(&usb)) {
                return *e;
            }
            auto radio = std::make_unique<Crazyradio>(std::move(std::get<0>(usb)));
            if (auto e = radio->configure(uri)) {
                return *e;
            }
            hub = std::make_shared<RadioLink::Hub>(std::move(radio), RadioLinkOptions{});
            registry[key] = hub;
        }
    }
    const auto min_interval = uri.rate_limit ? std::chrono::microseconds(1000000 / *uri.rate_limit)
                                             : std::chrono::microseconds(0);
    auto link = RadioLink::attach(hub, RadioTarget{uri.channel, uri.rate, uri.address},
                                  uri.safelink, min_interval);
    if (auto* e = std::get_if<std::string>(&link)) {
        return *e;
    }
    return std::unique_ptr<Link>(std::move(std::get<0>(link)));
}

}  // namespace cfguard::gateway::link
