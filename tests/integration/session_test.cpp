// SPDX-License-Identifier: Apache-2.0
// The gateway's vehicle session against simulated vehicles served over UDP on loopback, in
// real time (the server runs in a thread of this process, as `cfguard-sim serve` does).
#include "cfguard/session/session.hpp"
#include "cfguard/session/profile.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "cfguard/session/stock_override.hpp"
#include "cfguard/sim/serve.hpp"

namespace cfguard::gateway {
namespace {

using namespace std::chrono_literals;
using session::Session;
using session::SessionOptions;

/// Simulated vehicles served in a thread; stopped (and their sockets closed) on destruction.
class Served {
public:
    explicit Served(int n, sim::ServeOptions options = {}, std::uint16_t port = 0) {
        options.base_port = port;
        std::vector<sim::Scenario> scenarios(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) {
            scenarios[static_cast<std::size_t>(i)].vehicle = "cf" + std::to_string(i + 1);
            scenarios[static_cast<std::size_t>(i)].seed = static_cast<std::uint64_t>(i + 1);
            scenarios[static_cast<std::size_t>(i)].duration_s = 3600.0;
        }
        auto opened = sim::SimServer::open(scenarios, options);
        if (auto* why = std::get_if<std::string>(&opened)) {
            ADD_FAILURE() << *why;
            return;
        }
        server_ = std::move(std::get<std::unique_ptr<sim::SimServer>>(opened));
        thread_ = std::thread([this] { server_->run(stop_, 0.0); });
    }
    ~Served() { stop(); }
    void stop() {
        stop_ = true;
        if (thread_.joinable()) {
            thread_.join();
        }
        server_.reset();
    }
    [[nodiscard]] std::uint16_t port(std::size_t i = 0) const {
        return server_->vehicles()[i]->socket->port();
    }
    [[nodiscard]] std::string uri(std::size_t i = 0) const {
        return "udp://127.0.0.1:" + std::to_string(port(i));
    }

private:
    std::unique_ptr<sim::SimServer> server_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

std::unique_ptr<link::Link> udp(const std::string& uri) {
    auto l = link::open_link(uri);
    EXPECT_TRUE(std::holds_alternative<std::unique_ptr<link::Link>>(l));
    return std::move(std::get<std::unique_ptr<link::Link>>(l));
}

std::filesystem::path temp_dir(const std::string& name) {
    const auto d = std::filesystem::temp_directory_path() /
                   ("cfguard-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    return d;
}

/// Polls until `done` holds or `limit` passes.
template <class F>
bool poll_until(Session& s, std::chrono::milliseconds limit, F done) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
        s.poll(20ms);
        if (done()) {
            return true;
        }
    }
    return false;
}

/// Streams stateEstimate.z and supervisor.info every 20 ms into `z` and `bits`.
bool watch_height(Session& s, double& z, std::uint16_t& bits) {
    s.on_log = [&z, &bits](const session::LogSample& x) {
        z = x.values[0];
        bits = static_cast<std::uint16_t>(x.values[1]);
    };
    return std::holds_alternative<std::uint8_t>(
        s.add_block({"z", {"stateEstimate.z", "supervisor.info"}, 20, {}}));
}

TEST(Session, ConnectsAndCachesBothTocsByCrc) {
    Served served(1);
    const auto cache = temp_dir("toc");
    SessionOptions o;
    o.toc_cache = cache;
    Session first(udp(served.uri()), o);
    ASSERT_EQ(first.connect(), std::nullopt);
    EXPECT_EQ(first.info().protocol_version, 12);
    EXPECT_EQ(first.info().device, "CF2.1");
    EXPECT_EQ(first.info().extension, 2);  // the simulator has override setpoints (revision 2)
    // The scenario's two one-wire decks at boot, read from their deck.bc* params.
    EXPECT_EQ(first.info().decks, (std::vector<std::string>{"bcLighthouse4", "bcFlow2"}));
    EXPECT_NE(first.log_toc().find("stateEstimate.x"), nullptr);
    EXPECT_NE(first.log_toc().find("motor.m4"), nullptr);
    EXPECT_NE(first.param_toc().find("cfguard.innovations"), nullptr);
    EXPECT_EQ(first.stats().toc_cache_hits, 0u);
    session::TocCache files(cache);
    EXPECT_TRUE(std::filesystem::exists(files.path("log", first.log_toc().crc)));
    EXPECT_TRUE(std::filesystem::exists(files.path("param", first.param_toc().crc)));

    Session second(udp(served.uri()), o);
    ASSERT_EQ(second.connect(), std::nullopt);
    EXPECT_EQ(second.stats().toc_cache_hits, 2u);
    ASSERT_EQ(second.log_toc().entries.size(), first.log_toc().entries.size());
    for (std::size_t i = 0; i < first.log_toc().entries.size(); ++i) {
        EXPECT_EQ(second.log_toc().entries[i].full_name(), first.log_toc().entries[i].full_name());
        EXPECT_EQ(second.log_toc().entries[i].type, first.log_toc().entries[i].type);
    }

    // A damaged cache file is not trusted: the TOC is downloaded again and the file repaired.
    std::ofstream(files.path("log", first.log_toc().crc), std::ios::trunc) << "{\"crc\": 1, [";
    Session third(udp(served.uri()), o);
    ASSERT_EQ(third.connect(), std::nullopt);
    EXPECT_EQ(third.stats().toc_cache_hits, 1u);
    EXPECT_EQ(third.log_toc().entries.size(), first.log_toc().entries.size());
    EXPECT_TRUE(files.load("log", first.log_toc().crc).has_value());
    std::filesystem::remove_all(cache);
}

// What the official Python client sends when it connects (reference §2), in its order and with
// its link bits, written with cfguard's codec: every request it waits on must be answered.
TEST(Session, TheOfficialClientsSequenceIsAnsweredStepByStep) {
    Served served(1);
    auto l = udp(served.uri());
    using crtp::Packet;
    const auto exchange = [&](const Packet& req) -> std::optional<Packet> {
        l->send(req.with_link_bits(3));
        const auto end = std::chrono::steady_clock::now() + 500ms;
        while (std::chrono::steady_clock::now() < end) {
            if (auto p = l->receive(50ms);
                p && p->port() == req.port() && p->channel() == req.channel()) {
                return p;
            }
        }
        return std::nullopt;
    };
    const auto probe = exchange(std::get<Packet>(Packet::parse(std::vector<std::uint8_t>{0xFF})));
    ASSERT_TRUE(probe.has_value()) << "scan probe";
    const auto source = exchange(crtp::link_source_request());
    ASSERT_TRUE(source && std::holds_alternative<std::string>(crtp::decode_link_source(*source)));
    const auto version = exchange(crtp::protocol_version_request());
    ASSERT_TRUE(version);
    EXPECT_EQ(std::get<std::int32_t>(crtp::decode_protocol_version(*version)), 12);
    const auto reset = exchange(crtp::reset_log());
    ASSERT_TRUE(reset);
    EXPECT_EQ(std::get<crtp::ControlReply>(crtp::decode_control_reply(*reset)).result,
              crtp::LogErrno::kOk);
    const auto info = exchange(crtp::toc_info_request());
    ASSERT_TRUE(info);
    const auto log_count = std::get<crtp::TocInfo>(crtp::decode_toc_info(*info)).count;
    std::map<std::string, std::uint16_t> log_ids;
    for (std::uint16_t id = 0; id < log_count; ++id) {
        const auto item = exchange(crtp::toc_item_request(id));
        ASSERT_TRUE(item) << "log item " << id;
        const auto decoded = crtp::decode_toc_item(*item);
        const auto& i = std::get<std::optional<crtp::TocItem>>(decoded);
        ASSERT_TRUE(i.has_value());
        log_ids[i->group + "." + i->name] = i->id;
    }
    const auto mem = exchange(
        std::get<Packet>(Packet::make(crtp::Port::kMemory, 0, std::vector<std::uint8_t>{0x01})));
    ASSERT_TRUE(mem) << "memory count";
    const auto pinfo = exchange(crtp::param_toc_info_request());
    ASSERT_TRUE(pinfo);
    const auto param_count =
        std::get<crtp::ParamTocInfo>(crtp::decode_param_toc_info(*pinfo)).count;
    std::vector<crtp::ParamTocItem> params;
    for (std::uint16_t id = 0; id < param_count; ++id) {
        const auto item = exchange(crtp::param_toc_item_request(id));
        ASSERT_TRUE(item) << "param item " << id;
        params.push_back(
            *std::get<std::optional<crtp::ParamTocItem>>(crtp::decode_param_toc_item(*item)));
        EXPECT_FALSE(params.back().type.extended()) << "no extended-type queries needed";
    }
    // "fully connected" comes after a read of every param.
    for (const auto& p : params) {
        const auto r = exchange(crtp::param_read_request(p.id));
        ASSERT_TRUE(r) << p.group << "." << p.name;
        const auto v = std::get<crtp::ParamValue>(crtp::decode_param_read(*r, p.type));
        EXPECT_EQ(v.status, 0);
    }
    const auto ping = exchange(crtp::link_ping(1.5));
    ASSERT_TRUE(ping);
    EXPECT_DOUBLE_EQ(std::get<double>(crtp::decode_link_ping(*ping)), 1.5);
    // The trace's log block: two floats and a uint16, legacy start at 100 ms, stop.
    const auto created = exchange(std::get<Packet>(crtp::create_block(
        1, {{crtp::LogType::kFloat, crtp::LogType::kFloat, log_ids.at("stateEstimate.x")},
            {crtp::LogType::kFloat, crtp::LogType::kFloat, log_ids.at("stateEstimate.y")},
            {crtp::LogType::kUint16, crtp::LogType::kUint16, log_ids.at("pm.vbatMV")}})));
    ASSERT_TRUE(created);
    EXPECT_EQ(std::get<crtp::ControlReply>(crtp::decode_control_reply(*created)).result,
              crtp::LogErrno::kOk);
    ASSERT_TRUE(exchange(std::get<Packet>(crtp::start_block(1, 100))));
    int samples = 0;
    const auto end = std::chrono::steady_clock::now() + 650ms;
    while (std::chrono::steady_clock::now() < end) {
        if (auto p = l->receive(20ms); p && p->port() == 5 && p->channel() == 2) {
            ++samples;
        }
    }
    EXPECT_GE(samples, 5);  // the trace saw 7 samples in 0.65 s
    EXPECT_LE(samples, 8);
    ASSERT_TRUE(exchange(crtp::stop_block(1)));
    const auto bits = exchange(crtp::sup_state_request());
    ASSERT_TRUE(bits);
    EXPECT_TRUE(std::holds_alternative<crtp::SupervisorBits>(crtp::decode_sup_state(*bits)));
}

TEST(Session, TelemetryProfileStreamsEveryBlockWithoutGaps) {
    Served served(1);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    std::map<std::string, int> per_block;
    double max_thrust = 0.0;  // the attitude block's stabilizer.thrust, for the arbiter
    s.on_log = [&](const session::LogSample& x) {
        ++per_block[*x.block];
        const auto& names = *x.variables;
        const auto thrust = std::find(names.begin(), names.end(), "stabilizer.thrust");
        if (thrust != names.end()) {
            max_thrust =
                std::max(max_thrust, x.values[static_cast<std::size_t>(thrust - names.begin())]);
        }
    };
    std::size_t innovations = 0;
    s.on_innovations = [&](const crtp::InnovationBatch& b) { innovations += b.samples.size(); };
    for (const auto& block :
         session::telemetry_profile(s.log_toc(), s.info().extension > 0).blocks) {
        const auto& spec = block.spec;
        const auto id = s.add_block(spec);
        ASSERT_TRUE(std::holds_alternative<std::uint8_t>(id)) << std::get<std::string>(id);
    }
    ASSERT_EQ(s.subscribe_innovations(), std::nullopt);
    EXPECT_EQ(s.budget_warning(), std::nullopt) << "the profile fits a Crazyradio's budget";
    EXPECT_NEAR(s.log_load_pps(), 100.0 + 100.0 + 500.0 + 2.0, 1e-9);
    const auto start = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - start < 2s) {
        ASSERT_TRUE(s.poll(50ms));
    }
    // 2 s of wall time at 1x: the timestamps say whether anything was lost, the counts only
    // bound the scheduling slack of a loaded machine.
    EXPECT_EQ(s.stats().log_gaps, 0u);
    EXPECT_EQ(s.stats().malformed, 0u);
    EXPECT_GE(per_block["state"], 150);
    EXPECT_GE(per_block["attitude"], 150);
    EXPECT_GE(per_block["imu"], 750);
    EXPECT_GE(per_block["decks"], 3);
    EXPECT_GE(innovations, 600u);  // 450 updates/s
    // Spun up at 0.5 s and climbing: the controller commands near this vehicle's 45 540 hover.
    EXPECT_GT(max_thrust, 30000.0);
    EXPECT_LE(max_thrust, 65535.0);
}

TEST(Session, DrainTakesEverythingThatArrivedAndSeesTheLinkLost) {
    auto served = std::make_unique<Served>(1);
    Session s(udp(served->uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    std::map<std::string, int> per_block;
    s.on_log = [&](const session::LogSample& x) { ++per_block[*x.block]; };
    for (const auto& block :
         session::telemetry_profile(s.log_toc(), s.info().extension > 0).blocks) {
        const auto& spec = block.spec;
        ASSERT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block(spec)));
    }
    // As the gateway's ticker does: sleep, then take what queued up meanwhile.
    std::this_thread::sleep_for(100ms);
    ASSERT_TRUE(s.drain());
    const int in_one_drain = per_block["state"];
    EXPECT_GE(in_one_drain, 5) << "100 ms of a 100 Hz block, taken in one call";
    for (int i = 0; i < 100; ++i) {
        std::this_thread::sleep_for(10ms);
        ASSERT_TRUE(s.drain());
    }
    EXPECT_EQ(s.stats().log_gaps, 0u);
    EXPECT_GE(per_block["state"], in_one_drain + 50);
    EXPECT_GE(per_block["imu"], 250);
    served->stop();
    int drains = 0;
    while (s.drain()) {
        std::this_thread::sleep_for(10ms);
        ASSERT_LT(++drains, 200) << "the link timeout (500 ms) never struck";
    }
    EXPECT_TRUE(s.link_lost());
}

TEST(Session, ParamsByNameAndTheirRefusals) {
    Served served(1);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    EXPECT_FLOAT_EQ(static_cast<float>(std::get<double>(s.read_param("pm.lowVoltage"))), 3.2f);
    EXPECT_FLOAT_EQ(static_cast<float>(std::get<double>(s.write_param("pm.lowVoltage", 3.5))),
                    3.5f);
    EXPECT_FLOAT_EQ(static_cast<float>(std::get<double>(s.read_param("pm.lowVoltage"))), 3.5f);
    EXPECT_EQ(std::get<std::string>(s.write_param("cpu.flash", 1)), "cpu.flash is read-only");
    EXPECT_EQ(std::get<std::string>(s.read_param("no.such")), "no param no.such");
    EXPECT_NE(std::get<std::string>(s.write_param("stabilizer.estimator", 300)).find("range"),
              std::string::npos);
    EXPECT_EQ(s.stats().resent, 0u) << "loopback loses nothing";
}

TEST(Session, BlockErrorsAreSentences) {
    Served served(1);
    SessionOptions o;
    o.downlink_budget_pps = 150.0;
    Session s(udp(served.uri()), o);
    ASSERT_EQ(s.connect(), std::nullopt);
    const auto unknown = s.add_block({"x", {"stateEstimate.nope"}, 10, {}});
    EXPECT_EQ(std::get<std::string>(unknown), "no log variable stateEstimate.nope");
    const auto big =
        s.add_block({"big",
                     {"stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.vx",
                      "stateEstimate.vy", "stateEstimate.vz", "stateEstimate.qw"},
                     10,
                     {}});
    EXPECT_NE(std::get<std::string>(big).find("26 bytes"), std::string::npos);
    ASSERT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block({"a", {"pm.vbat"}, 10, {}})));
    EXPECT_EQ(s.budget_warning(), std::nullopt);
    ASSERT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block({"b", {"pm.vbat"}, 10, {}})));
    const auto warning = s.budget_warning();
    ASSERT_TRUE(warning.has_value());
    EXPECT_NE(warning->find("200 packets/s"), std::string::npos) << *warning;
}

TEST(Session, OverrideIsAckedAndTheVehicleLands) {
    sim::ServeOptions fast;
    fast.speed = 4.0;
    Served served(1, fast);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    double z = 0.0;
    std::uint16_t bits = 0;
    ASSERT_TRUE(watch_height(s, z, bits));
    ASSERT_TRUE(poll_until(s, 5s, [&] { return z > 0.9; })) << "took off";
    std::optional<crtp::OverrideAck> ack;
    s.on_ack = [&](const crtp::OverrideAck& a) { ack = a; };
    crtp::Override o{};
    o.sequence = 7;
    o.action = core::Action::kDescent;
    o.reason = crtp::WireReason::kScalarFreq;
    o.levelout_timeout_ms = 0;
    o.descent_timeout_ms = 5000;
    o.descent.set(core::Axis::kX, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kY, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kZ, core::AxisMode::kVelocity, -0.5);
    ASSERT_EQ(s.send_override(o), std::nullopt);
    ASSERT_TRUE(poll_until(s, 1s, [&] { return ack.has_value(); }));
    EXPECT_EQ(ack->sequence, 7);
    EXPECT_EQ(ack->status, crtp::AckStatus::kDelivered);
    // 1 m at 0.5 m/s is 2 s of vehicle time, 0.5 s here; the supervisor then reports landed.
    EXPECT_TRUE(poll_until(s, 3s, [&] { return z < 0.05 && (bits & 16u) == 0; }))
        << "z " << z << " bits " << bits;
}

TEST(Session, LinkLossIsSeenWithinHalfASecondAndReconnectRestoresTheBlocks) {
    auto served = std::make_unique<Served>(1);
    const std::uint16_t port = served->port();
    Session s(udp(served->uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    ASSERT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block({"x", {"pm.vbat"}, 10, {}})));
    ASSERT_TRUE(s.poll(200ms));
    served->stop();
    const auto lost_at = std::chrono::steady_clock::now();
    while (s.poll(20ms)) {
        ASSERT_LT(std::chrono::steady_clock::now() - lost_at, 2s);
    }
    const auto took = std::chrono::steady_clock::now() - lost_at;
    EXPECT_LE(took, 600ms) << "link_timeout 500 ms plus one poll";
    EXPECT_EQ(s.loss(), session::LinkLoss::kSilent);
    EXPECT_NE(s.reconnect(), std::nullopt) << "nobody there yet";
    Served back(1, {}, port);
    ASSERT_EQ(s.reconnect(), std::nullopt);
    const auto before = s.stats().log_samples;
    ASSERT_TRUE(s.poll(300ms));
    EXPECT_GE(s.stats().log_samples - before, 15u) << "the block is streaming again";
}

TEST(Session, AHostStalledPastTheVehiclesOneSecondFindsItsBlocksStoppedAndReconnects) {
    Served served(1);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    ASSERT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block({"x", {"pm.vbat"}, 10, {}})));
    ASSERT_EQ(s.subscribe_innovations(), std::nullopt);  // what keeps arriving after the stall
    std::uint64_t batches = 0;
    s.on_innovations = [&batches](const crtp::InnovationBatch&) { ++batches; };
    ASSERT_TRUE(s.poll(200ms));
    // The host stalls: nothing sent for 1.5 s, so the vehicle (1 s, reference §1.4) deletes its
    // blocks, while its innovations and the replies to pings keep the link from falling silent.
    std::this_thread::sleep_for(1500ms);
    const auto resumed = std::chrono::steady_clock::now();
    const auto batches_before = batches;
    while (s.drain()) {
        std::this_thread::sleep_for(10ms);
        ASSERT_LT(std::chrono::steady_clock::now() - resumed, 3s) << "the stopped blocks unseen";
    }
    const auto took = std::chrono::steady_clock::now() - resumed;
    EXPECT_EQ(s.loss(), session::LinkLoss::kLogStopped);
    EXPECT_GT(batches, batches_before) << "the vehicle was still talking";
    // The samples it sent before deleting its blocks were queued: they arrive at the resume.
    EXPECT_GE(took, 900ms) << "log_timeout (1 s) from the queued samples";
    EXPECT_LE(took, 1200ms) << "log_timeout (1 s) plus a drain";
    ASSERT_EQ(s.reconnect(), std::nullopt);
    const auto before = s.stats().log_samples;
    ASSERT_TRUE(s.poll(300ms));
    EXPECT_GE(s.stats().log_samples - before, 15u) << "the block is streaming again";
}

TEST(Session, ALossyLinkIsCrossedByResending) {
    sim::ServeOptions lossy;
    lossy.budget.loss = 0.05;
    lossy.budget.latency_ms = 5.0;
    Served served(1, lossy);
    SessionOptions o;
    o.request_timeout = 50ms;
    o.attempts = 8;
    Session s(udp(served.uri()), o);
    ASSERT_EQ(s.connect(), std::nullopt);
    EXPECT_GT(s.stats().resent, 0u) << "~60 round trips at 10 % loss each";
    EXPECT_GT(s.log_toc().entries.size(), 40u);
    for (const auto& block :
         session::telemetry_profile(s.log_toc(), s.info().extension > 0).blocks) {
        const auto& spec = block.spec;
        EXPECT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block(spec))) << spec.name;
    }
    // Every block decodes against its layout: no append was applied twice.
    const auto before = s.stats().log_samples;
    while (s.stats().log_samples - before < 500) {
        ASSERT_TRUE(s.poll(50ms));
    }
    EXPECT_EQ(s.stats().malformed, 0u);
    EXPECT_GT(s.stats().log_gaps, 0u) << "5 % of the samples are lost on the way";
}

TEST(Session, StockFirmwareHasNoExtension) {
    sim::ServeOptions stock;
    stock.vehicle.extension = false;
    stock.vehicle.protocol_version = 10;
    Served served(1, stock);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    EXPECT_EQ(s.info().protocol_version, 10);
    EXPECT_EQ(s.info().extension, 0);
    EXPECT_NE(s.subscribe_innovations(), std::nullopt);
    EXPECT_NE(s.send_override(crtp::Override{}), std::nullopt);
    for (const auto& block :
         session::telemetry_profile(s.log_toc(), s.info().extension > 0).blocks) {
        const auto& spec = block.spec;
        EXPECT_TRUE(std::holds_alternative<std::uint8_t>(s.add_block(spec))) << spec.name;
    }
}

TEST(Session, TheBaseStationsAreReadFromTheLighthouseMemoryAtConnect) {
    // The default scenario's two stations, 2.6 m up in opposite corners of a 4 m square, aimed
    // at (0, 0, 0.5): the memory's first two of four pages, the other two never given one.
    Served served(1);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    EXPECT_TRUE(s.info().memory_errors.empty()) << s.info().memory_errors.front();
    ASSERT_EQ(s.info().lighthouse.size(), 2u);
    const std::array<std::array<float, 3>, 2> origins{{{-2.0F, -2.0F, 2.6F}, {2.0F, 2.0F, 2.6F}}};
    for (std::size_t b = 0; b < 2; ++b) {
        const auto& bs = s.info().lighthouse[b];
        EXPECT_EQ(bs.id, static_cast<int>(b));
        EXPECT_EQ(bs.geometry.origin, origins[b]);
        // The rotor's x axis (the rotation's first column) points at the area's centre.
        const Eigen::Vector3f x(bs.geometry.rotation[0][0], bs.geometry.rotation[1][0],
                                bs.geometry.rotation[2][0]);
        const Eigen::Vector3f to_centre =
            (Eigen::Vector3f(0.0F, 0.0F, 0.5F) -
             Eigen::Vector3f(origins[b][0], origins[b][1], origins[b][2]))
                .normalized();
        EXPECT_NEAR(x.dot(to_centre), 1.0F, 1e-6F);
        ASSERT_TRUE(bs.calibration);  // ideal stations: calibrated, every term 0
        EXPECT_EQ(bs.calibration->sweep[1].tilt, 0.0F);
    }
}

TEST(Session, StockFirmwareLandsOnStreamedSetpoints) {
    // No extension: the gateway flies the plan itself, streaming the commander setpoints of
    // each phase at 50 Hz (session::StockOverride) in real time.
    sim::ServeOptions stock;
    stock.vehicle.extension = false;
    Served served(1, stock);
    Session s(udp(served.uri()));
    ASSERT_EQ(s.connect(), std::nullopt);
    double z = 0.0;
    std::uint16_t bits = 0;
    ASSERT_TRUE(watch_height(s, z, bits));
    ASSERT_TRUE(poll_until(s, 6s, [&] { return z > 0.9; })) << "took off";
    crtp::Override o{};
    o.action = core::Action::kDescent;
    o.levelout_timeout_ms = 300;
    o.descent_timeout_ms = 3000;
    o.levelout.set(core::Axis::kX, core::AxisMode::kVelocity, 0.0);
    o.levelout.set(core::Axis::kY, core::AxisMode::kVelocity, 0.0);
    o.levelout.set(core::Axis::kZ, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kX, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kY, core::AxisMode::kVelocity, 0.0);
    o.descent.set(core::Axis::kZ, core::AxisMode::kAbs, 0.0);
    session::StockOverride stream(o, static_cast<float>(z), s.info().protocol_version,
                                  std::chrono::steady_clock::now());
    int sent = 0;
    bool landed = false;
    bool kept_flying = true;  // no watchdog timeout (free fall) on the way: the stream fed it
    const auto end = std::chrono::steady_clock::now() + 5s;
    while (std::chrono::steady_clock::now() < end &&
           stream.phase(std::chrono::steady_clock::now()) != session::StockOverride::Phase::kDone) {
        if (auto p = stream.due(std::chrono::steady_clock::now())) {
            ASSERT_TRUE(s.send(*p));
            ++sent;
        }
        s.poll(2ms);
        landed = landed || (z < 0.05);
        kept_flying = kept_flying && (landed || (bits & 16u) != 0);
        if (landed) {
            break;
        }
    }
    // Descending at the position loop's limit, 1 m takes about 1-2 s after the 0.3 s levelout.
    EXPECT_TRUE(landed) << "z " << z;
    EXPECT_GT(sent, 15);  // 0.3 s of levelout at 50 Hz, then the descent's
    EXPECT_TRUE(kept_flying);
}

/// Between the vehicle and the session: the log TOC info after the first one reports another
/// CRC, as a vehicle rebooted into other firmware mid-download would.
class TocChangingLink final : public link::Link {
public:
    explicit TocChangingLink(std::unique_ptr<link::Link> inner) : inner_(std::move(inner)) {}
    bool send(const crtp::Packet& p) override { return inner_->send(p); }
    std::optional<crtp::Packet> receive(std::chrono::milliseconds timeout) override {
        auto p = inner_->receive(timeout);
        if (p && p->port() == static_cast<std::uint8_t>(crtp::Port::kLog) && p->channel() == 0 &&
            p->payload().size() >= 7 && p->payload()[0] == 0x03 && ++log_infos_ >= 2) {
            std::vector<std::uint8_t> b(p->payload().begin(), p->payload().end());
            b[3] ^= 0x01;  // a CRC byte: [0x03, count u16, crc u32, ...]
            return std::get<crtp::Packet>(crtp::Packet::make(crtp::Port::kLog, 0, b));
        }
        return p;
    }
    [[nodiscard]] link::LinkStats stats() const override { return inner_->stats(); }

private:
    std::unique_ptr<link::Link> inner_;
    int log_infos_ = 0;
};

TEST(Session, ATocThatChangesDuringItsDownloadIsRefusedAndNotCached) {
    Served served(1);
    const auto cache = temp_dir("toc-changed");
    SessionOptions o;
    o.toc_cache = cache;
    Session s(std::make_unique<TocChangingLink>(udp(served.uri())), o);
    const auto e = s.connect();
    ASSERT_TRUE(e);
    EXPECT_NE(e->find("log TOC changed while it was downloaded"), std::string::npos) << *e;
    EXPECT_EQ(s.stats().toc_changed, 1u);
    // Nothing half-downloaded went into the cache.
    const bool cached_log =
        std::filesystem::exists(cache) &&
        std::any_of(
            std::filesystem::directory_iterator(cache), std::filesystem::directory_iterator{},
            [](const auto& f) { return f.path().filename().string().rfind("log-", 0) == 0; });
    EXPECT_FALSE(cached_log);
    // A straight connection afterwards downloads it whole.
    Session fine(udp(served.uri()), o);
    EXPECT_FALSE(fine.connect());
    EXPECT_EQ(fine.stats().toc_changed, 0u);
    std::filesystem::remove_all(cache);
}

TEST(Session, NobodyThereIsAClearError) {
    std::uint16_t port = 0;
    {
        Served gone(1);
        port = gone.port();
    }
    SessionOptions o;
    o.request_timeout = 50ms;
    o.attempts = 2;
    Session s(udp("udp://127.0.0.1:" + std::to_string(port)), o);
    EXPECT_EQ(s.connect(), "no reply from the vehicle (link source request)");
}

}  // namespace
}  // namespace cfguard::gateway
