// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/link/link.hpp"

namespace cfguard::gateway::link {

/// What a Crazyradio dongle needs from USB (reference §1.4): vendor control OUT requests and
/// bulk transfers on EP 0x01 / 0x81. The libusb implementation is `open_usb_crazyradio`; tests
/// put a fake dongle behind it. Errors are sentences. Used from one thread at a time.
class UsbTransport {
public:
    virtual ~UsbTransport() = default;
    /// Vendor control OUT transfer (bmRequestType TYPE_VENDOR | RECIPIENT_DEVICE).
    virtual std::optional<std::string> control_out(std::uint8_t request, std::uint16_t value,
                                                   std::uint16_t index,
                                                   std::span<const std::uint8_t> data) = 0;
    /// Bulk OUT of `data` on EP 0x01.
    virtual std::optional<std::string> bulk_out(std::span<const std::uint8_t> data,
                                                std::chrono::milliseconds timeout) = 0;
    /// Bulk IN on EP 0x81 into `buffer`: the bytes read (0 when it timed out), or a sentence.
    virtual std::variant<std::size_t, std::string> bulk_in(std::span<std::uint8_t> buffer,
                                                           std::chrono::milliseconds timeout) = 0;
    /// The device descriptor's bcdDevice: the dongle's firmware version (0x0053 is 0.53).
    [[nodiscard]] virtual std::uint16_t bcd_device() const = 0;
};

/// The dongle firmware's version as cflib reads it from bcdDevice: the two bytes' hex digits
/// as "MAJOR.MINOR", a decimal (0x0053 is 0.53, 0x0004 is 0.4).
double dongle_version(std::uint16_t bcd_device);

/// The dongle's vendor requests (reference §1.4).
namespace radio_request {
inline constexpr std::uint8_t kSetChannel = 0x01;
inline constexpr std::uint8_t kSetAddress = 0x02;
inline constexpr std::uint8_t kSetDataRate = 0x03;
inline constexpr std::uint8_t kSetPower = 0x04;
inline constexpr std::uint8_t kSetArd = 0x05;
inline constexpr std::uint8_t kSetArc = 0x06;
inline constexpr std::uint8_t kAckEnable = 0x10;
inline constexpr std::uint8_t kSetContCarrier = 0x20;
}  // namespace radio_request

/// One exchange with the vehicle: what the dongle's status byte and ACK payload said. A lost
/// packet's status is 0x00 (crazyradio-firmware main.c: no retry count): it used every retry.
struct RadioAck {
    bool acked = false;           // status bit 0
    bool power_detector = false;  // status bit 1
    int retries = 0;              // status bits 7..4; ARC for a lost packet, as cflib counts it
    std::vector<std::uint8_t> payload;
};

/// Where a vehicle listens: what the dongle must be tuned to before talking to it.
struct RadioTarget {
    int channel = 80;
    LinkUri::DataRate rate = LinkUri::DataRate::k2M;
    std::uint64_t address = 0xE7E7E7E7E7ull;
    bool operator==(const RadioTarget&) const = default;
};

/// The Crazyradio PA / 2.0 as cflib drives it: configuration by vendor requests, one packet per
/// bulk OUT with the status byte and ACK payload read back on bulk IN.
class Crazyradio {
public:
    explicit Crazyradio(std::unique_ptr<UsbTransport> usb) : usb_(std::move(usb)) {}

    /// cflib's open sequence: the dongle's firmware must be 0.3 or later; 2M and channel 2,
    /// and from 0.4 on the continuous carrier off (a dongle left in carrier mode by another
    /// tool answers nothing), address E7E7E7E7E7, 0 dBm, ARC 3, ARD 32 bytes and ACK on; then
    /// the URI's channel, rate and address. nullopt or what failed.
    std::optional<std::string> configure(const LinkUri& uri);
    /// Retunes to another vehicle: only the settings that differ are sent.
    std::optional<std::string> tune(const RadioTarget& target);
    /// Sends up to 32 bytes and reads the ACK: the answer, or a sentence when USB failed.
    std::variant<RadioAck, std::string> exchange(std::span<const std::uint8_t> packet);
    /// What the dongle is tuned to (nullopt before configure, or after a failed tune).
    [[nodiscard]] const std::optional<RadioTarget>& tuned() const { return tuned_; }
    /// The dongle's firmware version (dongle_version of its bcdDevice).
    [[nodiscard]] double version() const { return dongle_version(usb_->bcd_device()); }
    static constexpr int kArc = 3;  // the retries configure() sets

private:
    std::optional<std::string> setting(std::uint8_t request, std::uint16_t value,
                                       std::span<const std::uint8_t> data = {});
    std::unique_ptr<UsbTransport> usb_;
    std::optional<RadioTarget> tuned_;
};

/// Counters of a radio link, beyond LinkStats.
struct RadioStats {
    std::uint64_t exchanges = 0;   // packets put on the air (null packets included)
    std::uint64_t acks = 0;        // of them, acknowledged
    std::uint64_t lost = 0;        // not acknowledged after the dongle's retries
    std::uint64_t retries = 0;     // the dongle's retransmissions, summed (ARC per lost one)
    std::uint64_t duplicates = 0;  // safelink downlink packets seen twice and dropped
    std::uint64_t dropped = 0;     // downlink packets dropped because nobody read them
    std::uint64_t usb_errors = 0;  // transient USB errors, each taken as a lost exchange
    std::uint64_t idle_waits = 0;  // times the link waited for something to send
    std::uint64_t setpoints_replaced = 0;  // waiting setpoints a newer one replaced
    /// cfclient's link quality, 0..1: the mean of (10 - retries) / 10 over the last 100
    /// exchanges, a lost one counting ARC retries (cflib radio_link_statistics.py).
    double quality = 0.0;
    std::optional<double> rssi_dbm;  // the vehicle's uplink RSSI, where its radio reports it
    /// The age of the last setpoint when it went on the air, and the oldest so far [us].
    std::int64_t setpoint_age_us = 0;
    std::int64_t setpoint_age_max_us = 0;
    bool safelink = false;  // the link runs with safelink
    bool failed = false;    // USB failed or 100 packets in a row were lost
    std::string failure;    // why, when failed
};

struct RadioLinkOptions {
    /// cflib: after more than 10 exchanges without any ACK payload, wait up to 10 ms for a
    /// packet to send. The Crazyflie's null ACK (0xF3) is a payload: a connected vehicle keeps
    /// the air busy, so that its replies wait for nobody.
    int empty_acks_before_wait = 10;
    std::chrono::milliseconds wait_when_idle{10};
    int lost_in_a_row_limit = 100;  // cflib's "Too many packets lost"
    int safelink_attempts = 10;
    int usb_errors_in_a_row_limit = 10;  // then the dongle is gone (unplugged)
};

/// A Link to one vehicle over a Crazyradio that may be shared (RadioHub). The hub's thread
/// keeps the air busy (the Crazyflie can only answer inside an ACK), sending each vehicle's next
/// packet or the null packet 0xFF and delivering every ACK payload but the null one; with
/// safelink (reference §1.4), after the FF 05 01 handshake the up/down bits make delivery
/// loss- and duplicate-free both ways (an un-ACKed packet is resent with the same bits);
/// without it the link bits are 11, as cflib sends them.
///
/// What waits to be sent is in three lanes: emergency stops and cfguard's overrides first,
/// then the commander's (setpoints and high-level commands, in their order; a setpoint
/// replaces a waiting one of its kind: the newest is flown, never a stale one), then the rest
/// (params, TOCs, memory). After `lost_in_a_row_limit` lost packets in a row this link fails;
/// after `usb_errors_in_a_row_limit` USB errors in a row every link of the dongle does (fewer
/// are taken as lost exchanges, as cflib does): send() returns false, receive() nothing, and
/// radio_stats() says why.
class RadioLink final : public Link {
public:
    /// One vehicle on a configured radio of its own (a hub of one, already tuned), the
    /// safelink handshake as `safelink` asks (attach()).
    static std::variant<std::unique_ptr<RadioLink>, std::string> start(
        std::unique_ptr<Crazyradio> radio, LinkUri::Safelink safelink,
        RadioLinkOptions options = {});
    ~RadioLink() override;
    RadioLink(const RadioLink&) = delete;
    RadioLink& operator=(const RadioLink&) = delete;

    bool send(const crtp::Packet& p) override;
    std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout) override;
    [[nodiscard]] LinkStats stats() const override;
    [[nodiscard]] RadioStats radio_stats() const;
    [[nodiscard]] std::optional<double> quality() const override { return radio_stats().quality; }
    [[nodiscard]] std::optional<double> rssi_dbm() const override { return radio_stats().rssi_dbm; }
    [[nodiscard]] std::optional<AirStats> air_stats() const override {
        const auto s = radio_stats();
        return AirStats{s.exchanges, s.lost, s.retries};
    }

    struct Peer;
    struct Hub;  // opaque: made by RadioHub and open_radio
    /// A link to `target` on `hub`. Safelink kAuto: the handshake (FF 05 01, 10 tries), and
    /// without an answer the link runs without it, as cflib's; kOn: no answer is an error;
    /// kOff: FF 05 00 first, since a Crazyflie keeps safelink on from whichever program turned
    /// it on until its radio chip restarts, and would drop every other packet of ours.
    /// `min_interval`: at most one exchange per interval for this vehicle (rate_limit).
    static std::variant<std::unique_ptr<RadioLink>, std::string> attach(
        const std::shared_ptr<Hub>& hub, const RadioTarget& target, LinkUri::Safelink safelink,
        std::chrono::microseconds min_interval = {});

private:
    RadioLink(std::shared_ptr<Hub> hub, std::shared_ptr<Peer> peer);
    std::shared_ptr<Hub> hub_;
    std::shared_ptr<Peer> peer_;
};

/// Several vehicles (different addresses or channels) on one Crazyradio, served fairly: the
/// hub's thread visits the vehicles round-robin, one exchange each per turn, retuning the
/// dongle between them, so a vehicle with a long queue cannot starve the others. When every
/// vehicle has been idle (more than 10 empty ACKs in a row) it waits up to 10 ms for a packet.
class RadioHub {
public:
    explicit RadioHub(std::unique_ptr<Crazyradio> radio, RadioLinkOptions options = {});
    /// A link to the vehicle at `target` (RadioLink::attach).
    std::variant<std::unique_ptr<RadioLink>, std::string> attach(
        const RadioTarget& target, LinkUri::Safelink safelink = LinkUri::Safelink::kAuto,
        std::chrono::microseconds min_interval = {});

private:
    std::shared_ptr<RadioLink::Hub> hub_;
};

/// libusb: the `index`-th Crazyradio (VID:PID 1915:7777) on the bus, or the one whose serial
/// number is `serial` when it is not empty; opened, configuration 1 set, interface claimed.
/// Sentences for no libusb in this build, no dongle, a dongle in use, no permission.
std::variant<std::unique_ptr<UsbTransport>, std::string> open_usb_crazyradio(
    int index, const std::string& serial = {});

/// radio://… opened: the dongle (shared with every other open link on the same dongle index in
/// this process), configured, and the link attached to it.
std::variant<std::unique_ptr<Link>, std::string> open_radio(const LinkUri& uri);

}  // namespace cfguard::gateway::link
