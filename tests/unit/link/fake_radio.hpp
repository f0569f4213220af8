// SPDX-License-Identifier: Apache-2.0
#pragma once
// A Crazyradio dongle and the Crazyflies' radio chips behind it, written from their firmware
// (read, not copied): the dongle as bitcraze/crazyradio-firmware `firmware/src/main.c`
// (legacyRun) and `radio.c` answer a bulk OUT, the Crazyflie's nRF51 as
// bitcraze/crazyflie2-nrf-firmware `src/esb.c` handles what arrives and what it acks with.
//
// The air between them is scripted per transmission attempt: the dongle transmits a packet up
// to 1 + ARC times until an ACK comes back; an attempt's uplink can be lost (the nRF never
// sees it) or its ACK (the nRF handled it, the dongle does not know). That is where a radio
// link's losses and duplicates come from.
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cfguard/link/crazyradio.hpp"

namespace cfguard::gateway::link::fake {

using Bytes = std::vector<std::uint8_t>;

/// One Crazyflie's nRF51 (esb.c): the safelink flag it keeps until it restarts, whatever host
/// turned it on; its 1-bit counters; the queue of what the STM32 sends; the packet it acks with.
struct Nrf {
    bool has_safelink = false;
    int curr_up = 1;
    int curr_down = 1;
    bool speaks_safelink = true;  // firmware from before safelink takes FF 05 01 as a null
    bool rssi_ack = false;        // built with RSSI_ACK_PACKET: empty ACKs are F3 01 RSSI
    std::uint8_t rssi = 45;       // RSSISAMPLE: -45 dBm
    std::deque<Bytes> txq;        // the Crazyflie's packets for the host
    std::vector<Bytes> to_stm;    // what it passed on to the STM32, as received
    int duplicates_dropped = 0;

    /// A packet that arrived for this address: the ACK payload it answers with.
    Bytes receive(const Bytes& pk) {
        if (speaks_safelink && pk.size() == 3 && (pk[0] & 0xF3) == 0xF3 && pk[1] == 0x05) {
            has_safelink = pk[2] != 0;
            service_ = pk;  // the handshake is echoed
            curr_down = 1;
            curr_up = 1;
            return setup_tx(false);
        }
        if (!has_safelink || (pk[0] & 0x08) != (curr_up << 3)) {
            to_stm.push_back(pk);
            curr_up = 1 - curr_up;
        } else {
            ++duplicates_dropped;
        }
        if (!has_safelink || (pk[0] & 0x04) != (curr_down << 2)) {
            curr_down = 1 - curr_down;
            return setup_tx(false);
        }
        return setup_tx(true);
    }
    /// What reached the STM32, without the link bits and the null packets the host polls with.
    [[nodiscard]] std::vector<Bytes> delivered() const {
        std::vector<Bytes> out;
        for (auto p : to_stm) {
            if ((p[0] & 0xF3) != 0xF3) {
                p[0] &= 0xF3;
                out.push_back(p);
            }
        }
        return out;
    }

private:
    enum class Last { kAck, kService, kTx };
    // esb.c setupTx(retry, false): the last packet again, or (its predecessor taken as
    // delivered) the service packet, the next queued one, or the empty ACK.
    Bytes setup_tx(bool retry) {
        if (retry) {
            return last_bytes_;
        }
        if (last_ != Last::kAck && !txq.empty()) {
            txq.pop_front();  // as esb.c: even after the service packet, one queued is dropped
        }
        if (last_ == Last::kService) {
            service_.reset();
        }
        if (service_) {
            last_ = Last::kService;
            last_bytes_ = *service_;
        } else if (!txq.empty()) {
            last_ = Last::kTx;
            if (has_safelink) {
                txq.front()[0] =
                    static_cast<std::uint8_t>((txq.front()[0] & 0xF3) | (curr_down << 2));
            }
            last_bytes_ = txq.front();
        } else {
            last_ = Last::kAck;
            last_bytes_ =
                rssi_ack ? Bytes{static_cast<std::uint8_t>(0xF3 | (curr_down << 2)), 0x01, rssi}
                         : Bytes{static_cast<std::uint8_t>(0xF3 | (curr_down << 2))};
        }
        return last_bytes_;
    }
    std::optional<Bytes> service_;
    Last last_ = Last::kAck;
    Bytes last_bytes_{0xF3};
};

/// What happens to one transmission attempt on the air.
enum class Attempt { kOk, kUplinkLost, kAckLost };

/// The dongle, the air and the vehicles, shared by the test and the driver's thread.
struct Air {
    std::mutex m;
    std::uint16_t bcd_device = 0x0099;  // firmware 0.99
    std::vector<std::tuple<std::uint8_t, std::uint16_t, Bytes>> controls;
    int arc = 3;
    bool need_ack = true;
    bool cont_carrier = false;
    std::uint64_t address = 0xE7E7E7E7E7ull;
    int channel = 2;
    std::map<std::uint64_t, Nrf> vehicles{{0xE7E7E7E7E7ull, Nrf{}}};
    /// Per attempt, in order; after the script, `random_ack_loss` decides (0: none lost).
    std::deque<Attempt> script;
    double random_ack_loss = 0.0;
    int lose_first_attempts = 0;  // of every exchange, after the script: its first N uplinks
    std::mt19937 rng{7};
    /// USB: bulk OUT fails with this sentence for the next `usb_failures` transfers.
    std::string usb_error = "LIBUSB_ERROR_IO";
    int usb_failures = 0;
    /// Holds every bulk OUT while false (the test fills queues meanwhile); `held` says how many
    /// are waiting there.
    bool flowing = true;
    int held = 0;
    /// How long one bulk OUT takes (a real dongle: a USB frame and the air), outside the lock.
    std::chrono::microseconds exchange_time{0};
    int exchanges = 0;
    std::vector<std::uint64_t> delivery_order;  // the address of each packet an nRF passed on
    std::optional<Bytes> answer;                // for the next bulk IN

    Nrf& v(std::uint64_t a = 0xE7E7E7E7E7ull) { return vehicles[a]; }
    Attempt next_attempt() {
        if (!script.empty()) {
            const Attempt a = script.front();
            script.pop_front();
            return a;
        }
        return std::bernoulli_distribution(random_ack_loss)(rng) ? Attempt::kAckLost : Attempt::kOk;
    }
};

class Dongle final : public UsbTransport {
public:
    explicit Dongle(std::shared_ptr<Air> air) : air_(std::move(air)) {}

    std::optional<std::string> control_out(std::uint8_t request, std::uint16_t value, std::uint16_t,
                                           std::span<const std::uint8_t> data) override {
        const std::lock_guard lock(air_->m);
        Air& a = *air_;
        a.controls.emplace_back(request, value, Bytes(data.begin(), data.end()));
        switch (request) {
            case radio_request::kSetAddress:
                if (data.size() == 5) {
                    a.address = 0;
                    for (const std::uint8_t b : data) {
                        a.address = (a.address << 8) | b;
                    }
                }
                break;
            case radio_request::kSetChannel:
                a.channel = value;
                break;
            case radio_request::kSetArc:
                a.arc = value;
                break;
            case radio_request::kAckEnable:
                a.need_ack = value != 0;
                break;
            case radio_request::kSetContCarrier:
                a.cont_carrier = value != 0;
                break;
            default:
                break;
        }
        return std::nullopt;
    }

    std::optional<std::string> bulk_out(std::span<const std::uint8_t> data,
                                        std::chrono::milliseconds) override {
        std::unique_lock lock(air_->m);
        Air& a = *air_;
        if (a.exchange_time.count() > 0) {
            const auto t = a.exchange_time;
            lock.unlock();
            std::this_thread::sleep_for(t);
            lock.lock();
        }
        if (!a.flowing) {
            ++a.held;
            lock.unlock();
            for (;;) {  // the test holds the air; poll until it lets go
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
                lock.lock();
                if (a.flowing) {
                    break;
                }
                lock.unlock();
            }
            --a.held;
        }
        if (a.usb_failures > 0) {
            --a.usb_failures;
            return a.usb_error;
        }
        if (a.cont_carrier || !a.need_ack) {
            a.answer.reset();  // legacyRun: nothing is sent, nothing answered
            return std::nullopt;
        }
        ++a.exchanges;
        const Bytes packet(data.begin(), data.end());
        const auto vehicle = a.vehicles.find(a.address);
        for (int attempt = 0; attempt <= a.arc; ++attempt) {
            const Attempt outcome = a.script.empty() && attempt < a.lose_first_attempts
                                        ? Attempt::kUplinkLost
                                        : a.next_attempt();
            if (vehicle == a.vehicles.end() || outcome == Attempt::kUplinkLost) {
                continue;
            }
            const std::size_t before = vehicle->second.to_stm.size();
            Bytes ack = vehicle->second.receive(packet);
            if (vehicle->second.to_stm.size() > before && (packet[0] & 0xF3) != 0xF3) {
                a.delivery_order.push_back(a.address);
            }
            if (outcome == Attempt::kAckLost) {
                continue;
            }
            // main.c: ack bit, power detector, the retries in bits 7..4, then the payload.
            Bytes answer{static_cast<std::uint8_t>(0x01 | (attempt << 4))};
            answer.insert(answer.end(), ack.begin(), ack.end());
            a.answer = answer;
            return std::nullopt;
        }
        a.answer = Bytes{0x00};  // every attempt failed: status 0, no retry count
        return std::nullopt;
    }

    std::variant<std::size_t, std::string> bulk_in(std::span<std::uint8_t> buffer,
                                                   std::chrono::milliseconds) override {
        const std::lock_guard lock(air_->m);
        if (!air_->answer) {
            return std::size_t{0};  // timed out (libusb_transport reads that as 0 bytes)
        }
        const Bytes a = *air_->answer;
        air_->answer.reset();
        std::copy(a.begin(), a.end(), buffer.begin());
        return a.size();
    }

    [[nodiscard]] std::uint16_t bcd_device() const override {
        const std::lock_guard lock(air_->m);
        return air_->bcd_device;
    }

private:
    std::shared_ptr<Air> air_;
};

}  // namespace cfguard::gateway::link::fake
