// SPDX-License-Identifier: Apache-2.0
// The dashboard without DDS or a browser: the fleet view's messages and snapshot, a page's
// queue (order, decimation, falling behind), the hub's join, and the operator request's reading.
// Expected values are worked out by hand in each test.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "client_queue.hpp"
#include "fleet_view.hpp"
#include "foxglove.hpp"
#include "hub.hpp"
#include "operator_request.hpp"
#include "request_guard.hpp"

namespace cfguard::dash {
namespace {

using nlohmann::json;
constexpr std::int64_t kMs = 1'000'000;

msg::FaultEvent fault(const std::string& v, const std::string& kind, const std::string& channel,
                      bool active) {
    msg::FaultEvent f;
    f.vehicle(v);
    f.kind(kind);
    f.detector("outage");
    f.channel(channel);
    f.active(active);
    f.statistic(1.2);
    f.threshold(1.1);
    f.t_us(9100000);
    return f;
}

msg::State state(const std::string& v, std::int64_t t_us, bool flying) {
    msg::State s;
    s.vehicle(v);
    s.t_us(t_us);
    s.flying(flying);
    s.supervisor_bits(flying ? 0x1B : 0x0B);
    return s;
}

json parse(const Message& m) { return json::parse(*m.text); }

Message event(const std::string& text) {
    return {Lane::kEvent, "", std::make_shared<const std::string>(text), nullptr, nullptr, 0};
}
Message bulk(const std::string& stream, const std::string& text) {
    return {Lane::kBulk, stream, std::make_shared<const std::string>(text), nullptr, nullptr, 0};
}

TEST(SupervisorPhase, TheMostTellingBitNamesTheState) {
    // Bits (reference §6.6): 0 can be armed, 1 armed, 3 can fly, 4 flying, 5 tumbled,
    // 6 locked, 7 crashed.
    EXPECT_EQ(supervisor_phase(0x0000), "not ready");
    EXPECT_EQ(supervisor_phase(0x0001), "checks passed");
    EXPECT_EQ(supervisor_phase(0x0009), "ready");
    EXPECT_EQ(supervisor_phase(0x000B), "armed");
    EXPECT_EQ(supervisor_phase(0x001B), "flying");
    EXPECT_EQ(supervisor_phase(0x003B), "tumbled");
    EXPECT_EQ(supervisor_phase(0x0040), "locked");
    EXPECT_EQ(supervisor_phase(0x00BB), "crashed") << "crashed outranks flying and tumbled";
}

TEST(FleetView, EventsAreNumberedInOrderAndCarryTheirSample) {
    FleetView view;
    std::vector<Message> out;
    view.on_fault(fault("dark", "scalar_freq", "sweep", true), 0, out);
    msg::OverrideCommand c;
    c.vehicle("dark");
    c.action(msg::ACTION_DESCENT);
    c.reason("scalar_freq");
    view.on_override(c, 0, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].lane, Lane::kEvent);
    const json f = parse(out[0]);
    EXPECT_EQ(f["type"], "fault");
    EXPECT_EQ(f["seq"], 1);
    EXPECT_EQ(f["vehicle"], "dark");
    EXPECT_EQ(f["data"]["kind"], "scalar_freq");
    EXPECT_EQ(f["data"]["channel"], "sweep");
    EXPECT_EQ(f["data"]["statistic"], 1.2);
    const json o = parse(out[1]);
    EXPECT_EQ(o["type"], "override");
    EXPECT_EQ(o["seq"], 2);
    EXPECT_EQ(o["data"]["action"], "descent");
    EXPECT_EQ(view.last_seq(), 2u);
}

TEST(FleetView, TheSnapshotHasEveryCardAndTheRecentEventsInOrder) {
    FleetView view(FleetViewConfig{2, 100 * kMs, 50 * kMs});
    std::vector<Message> out;
    view.on_state(state("dark", 1000, true), 10 * kMs, out);
    view.on_fault(fault("dark", "scalar_freq", "sweep", true), 0, out);    // seq 1
    view.on_fault(fault("dark", "scalar_freq", "heading", true), 0, out);  // seq 2
    view.on_fault(fault("dark", "scalar_freq", "sweep", false), 0, out);   // seq 3
    view.on_silence("nominal", true, out);                                 // seq 4
    const json s = json::parse(view.snapshot(40 * kMs));
    EXPECT_EQ(s["type"], "snapshot");
    EXPECT_EQ(s["seq"], 4);
    ASSERT_EQ(s["events"].size(), 2u) << "the two most recent";
    EXPECT_EQ(s["events"][0]["seq"], 3);
    EXPECT_EQ(s["events"][1]["seq"], 4);
    ASSERT_EQ(s["vehicles"].size(), 2u);
    const json& dark = s["vehicles"][0];
    EXPECT_EQ(dark["vehicle"], "dark");
    // One entry per kind and channel; the sweep's cleared, the heading's still active.
    EXPECT_EQ(dark["faults"]["scalar_freq/sweep"]["active"], false);
    EXPECT_EQ(dark["faults"]["scalar_freq/heading"]["active"], true);
    EXPECT_DOUBLE_EQ(dark["age_ms"].get<double>(), 30.0) << "40 ms - 10 ms";
    EXPECT_EQ(dark["state"]["phase"], "flying");
    EXPECT_EQ(dark["flew"], true);
    const json& nominal = s["vehicles"][1];
    EXPECT_EQ(nominal["silent"], true);
    EXPECT_TRUE(nominal["age_ms"].is_null()) << "no state of it yet";
}

TEST(FleetView, StatesAreSentAtMostOncePerIntervalButAgeCountsEverySample) {
    FleetView view(FleetViewConfig{256, 100 * kMs, 50 * kMs});
    std::vector<Message> out;
    view.on_state(state("cf1", 0, true), 1000 * kMs, out);      // sent
    view.on_state(state("cf1", 10000, true), 1010 * kMs, out);  // 10 ms later: not sent
    view.on_state(state("cf1", 50000, true), 1050 * kMs, out);  // 50 ms after the last sent: sent
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].lane, Lane::kBulk);
    EXPECT_EQ(out[0].stream, "state/cf1");
    EXPECT_EQ(parse(out[1])["data"]["t_us"], 50000);
    view.on_state(state("cf1", 60000, false), 1060 * kMs, out);  // not sent
    const json s = json::parse(view.snapshot(1080 * kMs));
    EXPECT_DOUBLE_EQ(s["vehicles"][0]["age_ms"].get<double>(), 20.0);
    EXPECT_EQ(s["vehicles"][0]["state"]["t_us"], 50000) << "the card keeps the last one sent";
}

TEST(FleetView, SweepNisOfMeasuredUpdatesIsSentPerWindowAsTheLargestPerBin) {
    FleetView view(FleetViewConfig{256, 100 * kMs, 50 * kMs, 20000});
    std::vector<Message> out;
    const auto batch = [](std::int64_t t_us, msg::Channel channel, float nis, bool predicted) {
        msg::InnovationBatch b;
        b.vehicle("noisy");
        msg::Innovation u;
        u.t_us(t_us);
        u.channel(channel);
        u.nis(nis);
        u.predicted(predicted);
        b.updates().push_back(u);
        return b;
    };
    view.on_innovation(batch(1000, msg::CHANNEL_SWEEP, 3.0f, false), 50 * kMs, out);
    view.on_innovation(batch(2000, msg::CHANNEL_HEADING, 9.0f, false), 60 * kMs, out);
    view.on_innovation(batch(3000, msg::CHANNEL_SWEEP, 0.0f, true), 70 * kMs, out);
    EXPECT_TRUE(out.empty()) << "within the first 100 ms window";
    view.on_innovation(batch(21000, msg::CHANNEL_SWEEP, 2.0f, false), 80 * kMs, out);
    view.on_innovation(batch(25000, msg::CHANNEL_SWEEP, 4.0f, false), 90 * kMs, out);
    EXPECT_TRUE(out.empty()) << "within the first 100 ms window";
    view.on_innovation(batch(40000, msg::CHANNEL_SWEEP, 1.0f, false), 100 * kMs, out);
    ASSERT_EQ(out.size(), 1u);
    const json n = parse(out[0]);
    EXPECT_EQ(n["type"], "nis");
    // Bins of 20 ms from their first update: [1000, 21000) holds 3 (no heading, no predicted
    // angle), [21000, 41000) holds 2, 4 and 1.
    EXPECT_EQ(n["data"]["t_us"], json::array({1000, 21000}));
    EXPECT_EQ(n["data"]["nis"], json::array({3.0, 4.0}));
}

TEST(FleetView, TheResidualDetectorsCusumIsBulkPerVehicle) {
    FleetView view;
    std::vector<Message> out;
    msg::ResidualHealth h;
    h.vehicle("noisy");
    h.t_us(8000000);
    msg::ResidualChannelHealth c;
    c.channel("sweep");
    c.g(12.5f);
    c.h(30.0f);
    h.channels().push_back(c);
    view.on_residual(h, 0, out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].lane, Lane::kBulk);
    EXPECT_EQ(out[0].stream, "cusum/noisy");
    const json m = parse(out[0]);
    EXPECT_EQ(m["type"], "cusum");
    EXPECT_EQ(m["data"]["channels"][0]["channel"], "sweep");
    EXPECT_EQ(m["data"]["channels"][0]["g"], 12.5);
    EXPECT_EQ(m["data"]["channels"][0]["h"], 30.0);
}

TEST(ClientQueue, EveryEventGoesInOrderBeforeBulkAndBulkIsDecimatedPerStream) {
    ClientQueue q({8, 50 * kMs});
    EXPECT_TRUE(q.push(bulk("state/a", "{\"s\":1}")));
    EXPECT_TRUE(q.push(event("{\"e\":1}")));
    EXPECT_TRUE(q.push(bulk("state/a", "{\"s\":2}")));  // replaces s 1
    EXPECT_TRUE(q.push(event("{\"e\":2}")));
    EXPECT_EQ(q.take(0), R"([{"e":1},{"e":2},{"s":2}])");
    EXPECT_EQ(q.replaced(), 1u);
    EXPECT_TRUE(q.push(bulk("state/a", "{\"s\":3}")));
    EXPECT_TRUE(q.push(bulk("state/b", "{\"b\":1}")));
    EXPECT_TRUE(q.push(event("{\"e\":3}")));
    // 20 ms later: the event, and b's first; a waits for its interval.
    EXPECT_EQ(q.take(20 * kMs), R"([{"e":3},{"b":1}])");
    EXPECT_EQ(q.take(49 * kMs), "");
    EXPECT_EQ(q.take(50 * kMs), R"([{"s":3}])");
    EXPECT_EQ(q.take(200 * kMs), "") << "nothing waiting";
}

TEST(ClientQueue, APageTooFarBehindIsToldSoAndGetsNothingMore) {
    ClientQueue q({3, 50 * kMs});
    EXPECT_TRUE(q.push(event("1")));
    EXPECT_TRUE(q.push(event("2")));
    EXPECT_TRUE(q.push(event("3")));
    EXPECT_FALSE(q.fallen_behind());
    EXPECT_FALSE(q.push(event("4")));
    EXPECT_TRUE(q.fallen_behind());
    EXPECT_FALSE(q.push(bulk("state/a", "5")));
    EXPECT_EQ(q.take(0), "") << "never a history with a hole in it";
}

TEST(Hub, APageGetsItsSnapshotFirstThenEveryLaterEventOnce) {
    Hub hub({}, {64, 50 * kMs});
    hub.update([](FleetView& v, std::vector<Message>& out) {
        v.on_fault(fault("dark", "scalar_freq", "sweep", true), 0, out);
    });
    auto page = hub.join(0);
    int wakes = 0;
    page->set_wake([&wakes] { ++wakes; });
    hub.update([](FleetView& v, std::vector<Message>& out) {
        v.on_fault(fault("dark", "scalar_freq", "heading", true), 0, out);
        v.on_state(state("dark", 0, true), 0, out);
    });
    EXPECT_EQ(wakes, 1) << "an event wakes the page";
    const json frame = json::parse(page->take(0));
    ASSERT_EQ(frame.size(), 3u);
    EXPECT_EQ(frame[0]["type"], "snapshot");
    EXPECT_EQ(frame[0]["seq"], 1);
    ASSERT_EQ(frame[0]["events"].size(), 1u) << "the event before the join is in the snapshot";
    EXPECT_EQ(frame[1]["seq"], 2) << "the first event after it follows it";
    EXPECT_EQ(frame[2]["type"], "state");
    // Bulk alone wakes nobody (the writer's tick sends it); an event wakes once until taken.
    hub.update([](FleetView& v, std::vector<Message>& out) {
        v.on_state(state("dark", 100000, true), 100 * kMs, out);
    });
    EXPECT_EQ(wakes, 1);
    hub.update([](FleetView& v, std::vector<Message>& out) { v.on_silence("dark", true, out); });
    hub.update([](FleetView& v, std::vector<Message>& out) { v.on_silence("dark", false, out); });
    EXPECT_EQ(wakes, 2) << "once until the page takes what waits";
    page->take(200 * kMs);
    hub.update([](FleetView& v, std::vector<Message>& out) { v.on_silence("dark", true, out); });
    EXPECT_EQ(wakes, 3);
    hub.leave(page);
    EXPECT_EQ(hub.clients(), 0u);
}

TEST(Hub, APageThatFellBehindIsWokenToBeDropped) {
    Hub hub({}, {2, 50 * kMs});
    auto page = hub.join(0);  // the snapshot is its first event
    int wakes = 0;
    page->set_wake([&wakes] { ++wakes; });
    page->take(0);
    for (int i = 0; i < 3; ++i) {
        hub.update([](FleetView& v, std::vector<Message>& out) { v.on_silence("a", true, out); });
    }
    EXPECT_TRUE(page->fallen_behind());
    EXPECT_EQ(wakes, 1);
}

TEST(OperatorRequest, ALandForOneVehicleOrAllOfThem) {
    const std::vector<std::string> known{"dark", "noisy", "nominal"};
    auto one = read_operator_request(
        R"({"action": "land", "vehicle": "nominal", "who": "alice", "confirm": true})", known);
    ASSERT_TRUE(std::holds_alternative<OperatorOrder>(one));
    const auto& order = std::get<OperatorOrder>(one);
    EXPECT_EQ(order.action, msg::OPERATOR_LAND);
    EXPECT_EQ(order.vehicles, std::vector<std::string>{"nominal"});
    EXPECT_EQ(order.who, "alice");
    auto all =
        read_operator_request(R"({"action": "land", "vehicle": "*", "confirm": true})", known);
    ASSERT_TRUE(std::holds_alternative<OperatorOrder>(all));
    EXPECT_EQ(std::get<OperatorOrder>(all).vehicles, known);
    EXPECT_EQ(std::get<OperatorOrder>(all).who, "operator") << "the default name";
    const auto requests = requests_of(std::get<OperatorOrder>(all), "dash@lab", 7, 1234);
    ASSERT_EQ(requests.size(), 3u);
    EXPECT_STREQ(requests[2].vehicle().c_str(), "nominal");
    EXPECT_EQ(requests[0].seq(), 7u);
    EXPECT_EQ(requests[2].seq(), 9u);
    EXPECT_STREQ(requests[1].source().c_str(), "dash@lab");
    EXPECT_EQ(requests[1].requested_ns(), 1234u);
}

TEST(RequestGuard, OnLoopbackOnlyTheLoopbackNamesAreThisServer) {
    EXPECT_TRUE(host_allowed("127.0.0.1:8080", "127.0.0.1"));
    EXPECT_TRUE(host_allowed("localhost:8080", "127.0.0.1"));
    EXPECT_TRUE(host_allowed("LocalHost", "127.0.0.1")) << "names are not case-sensitive";
    EXPECT_TRUE(host_allowed("[::1]:8080", "::1"));
    EXPECT_TRUE(host_allowed("127.0.0.2:80", "127.0.0.2"));
    // A site's name re-pointed at 127.0.0.1 (DNS rebinding), or none at all.
    EXPECT_FALSE(host_allowed("attacker.example:8080", "127.0.0.1"));
    EXPECT_FALSE(host_allowed("127.0.0.1.attacker.example", "127.0.0.1"));
    EXPECT_FALSE(host_allowed("", "127.0.0.1"));
    // Bound to the lab's network: its names for the PC are not known here.
    EXPECT_TRUE(host_allowed("lab-pc.local:8080", "0.0.0.0"));
}

TEST(RequestGuard, OnlyThisServersOwnPagesOpenTheirWebSocket) {
    EXPECT_TRUE(origin_allowed("", "127.0.0.1:8080")) << "not a browser";
    EXPECT_TRUE(origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
    EXPECT_TRUE(origin_allowed("http://LOCALHOST:8080", "localhost:8080"));
    EXPECT_FALSE(origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8080"));
    EXPECT_FALSE(origin_allowed("https://attacker.example", "127.0.0.1:8080"));
    EXPECT_FALSE(origin_allowed("null", "127.0.0.1:8080"));
}

TEST(OperatorRequest, BadRequestsAreRefusedWithTheirReason) {
    const std::vector<std::string> known{"nominal"};
    const auto refusal = [&](const std::string& body) {
        auto r = read_operator_request(body, known);
        EXPECT_TRUE(std::holds_alternative<Reply>(r)) << body;
        return std::holds_alternative<Reply>(r) ? std::get<Reply>(r) : Reply{};
    };
    const auto error = [](const Reply& r) {
        return json::parse(r.body)["error"].get<std::string>();
    };
    Reply r = refusal(R"({"action": "land", "vehicle": "nominal"})");
    EXPECT_EQ(r.status, 428);
    EXPECT_EQ(error(r), "/confirm: must be true: the operator confirms the request");
    r = refusal(R"({"action": "jump", "vehicle": "nominal", "confirm": true})");
    EXPECT_EQ(r.status, 400);
    EXPECT_EQ(error(r), "/action: must be one of land, stop, release, got string \"jump\"");
    r = refusal(R"({"vehicle": "nominal", "confirm": true})");
    EXPECT_EQ(r.status, 400);
    EXPECT_EQ(error(r), "/action: missing required key \"action\"");
    r = refusal(R"({"action": "land", "vehicle": "cf7", "confirm": true})");
    EXPECT_EQ(r.status, 404);
    EXPECT_EQ(error(r), "/vehicle: no vehicle 'cf7' heard of");
    r = refusal(R"({"action": "land", "vehicle": "nominal", "confirm": true, "force": 1})");
    EXPECT_EQ(r.status, 400);
    r = refusal(R"({"action": "land", "vehicle": "nominal", "confirm": "yes"})");
    EXPECT_EQ(r.status, 400);
    r = refusal(
        R"({"action": "land", "vehicle": "nominal", "who": "a-name-longer-than-the-31-the-idl-holds", "confirm": true})");
    EXPECT_EQ(r.status, 400);
    EXPECT_EQ(error(r), "/who: at most 31 characters");
    r = refusal("land nominal");
    EXPECT_EQ(r.status, 400);
    r = refusal("[]");
    EXPECT_EQ(r.status, 400);
    auto none = read_operator_request(R"({"action": "land", "vehicle": "*", "confirm": true})", {});
    ASSERT_TRUE(std::holds_alternative<Reply>(none));
    EXPECT_EQ(std::get<Reply>(none).status, 404);
}

TEST(Foxglove, AMessageDataFrameIsOpcodeSubscriptionTimeThenPayloadLittleEndian) {
    const std::string frame = foxglove::message_data(0x01020304u, 0x1122334455667788ull, "{}");
    const std::string expected{"\x01\x04\x03\x02\x01\x88\x77\x66\x55\x44\x33\x22\x11{}", 15};
    EXPECT_EQ(frame, expected);
}

TEST(Foxglove, EveryTopicIsAdvertisedAsJsonWithItsJsonSchema) {
    const json a = json::parse(foxglove::advertise());
    EXPECT_EQ(a["op"], "advertise");
    ASSERT_EQ(a["channels"].size(), 6u);
    std::vector<std::string> topics;
    for (const auto& c : a["channels"]) {
        topics.push_back(c["topic"]);
        EXPECT_EQ(c["encoding"], "json");
        EXPECT_EQ(c["schemaEncoding"], "jsonschema");
        EXPECT_EQ(json::parse(c["schema"].get<std::string>())["type"], "object");
    }
    EXPECT_EQ(topics,
              (std::vector<std::string>{"cfguard/fault/event", "cfguard/override/command",
                                        "cfguard/override/ack", "cfguard/health/unbalance",
                                        "cfguard/telemetry/state", "cfguard/telemetry/link"}));
    const json fault = json::parse(a["channels"][0]["schema"].get<std::string>());
    EXPECT_EQ(fault["title"], "cfguard.msg.FaultEvent");
    EXPECT_EQ(fault["required"].size(), 12u) << "every field of to_json(FaultEvent)";
    EXPECT_EQ(fault["properties"]["active"]["type"], "boolean");
    const json ack = json::parse(a["channels"][2]["schema"].get<std::string>());
    EXPECT_EQ(ack["properties"]["status"]["enum"],
              json::array({"delivered", "rejected", "unsupported", "shadow", "failed"}));
}

TEST(Foxglove, SubscriptionsByChannelAndWhatIsRefused) {
    foxglove::Subscriptions subs;
    EXPECT_EQ(subs.on_text(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":1},)"
                           R"({"id":6,"channelId":5}]})"),
              "");
    EXPECT_EQ(subs.of("cfguard/fault/event"), std::vector<std::uint32_t>{5});
    EXPECT_EQ(subs.of("cfguard/telemetry/state"), std::vector<std::uint32_t>{6});
    EXPECT_TRUE(subs.of("cfguard/override/ack").empty());
    json r =
        json::parse(subs.on_text(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":2},)"
                                 R"({"id":7,"channelId":99}]})"));
    EXPECT_EQ(r["op"], "status");
    EXPECT_EQ(r["level"], 1);
    EXPECT_EQ(r["message"], "subscribe: ignored (subscription 5 already in use) (no channel 99)");
    EXPECT_EQ(subs.size(), 2u);
    EXPECT_EQ(subs.on_text(R"({"op":"unsubscribe","subscriptionIds":[5]})"), "");
    EXPECT_TRUE(subs.of("cfguard/fault/event").empty());
    EXPECT_EQ(json::parse(subs.on_text("not json"))["level"], 2);
    EXPECT_EQ(json::parse(subs.on_text(R"({"op":"subscribe"})"))["level"], 2);
    r = json::parse(subs.on_text(R"({"op":"getParameters","parameterNames":[]})"));
    EXPECT_EQ(r["message"], "\"getParameters\" is not supported by this server");
}

}  // namespace
}  // namespace cfguard::dash
