// SPDX-License-Identifier: Apache-2.0
// The dashboard's server on loopback with a Beast client: only the web root's files, HTTP
// errors for bad requests, the page's WebSocket (snapshot first, then events), and a page that
// stops reading dropped without holding up the DDS side.
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "web_server.hpp"

namespace cfguard::dash {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

class DashboardServer : public ::testing::Test {
protected:
    void SetUp() override {
        root_ = std::filesystem::temp_directory_path() /
                ("cfguard-web-" + std::to_string(::getpid()) + "-" +
                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::create_directories(root_ / "assets");
        std::ofstream(root_ / "index.html") << "<!doctype html><p>page</p>";
        std::ofstream(root_ / "assets" / "app.js") << "console.log(1);";
        std::ofstream(root_.parent_path() / "cfguard-secret.txt") << "not to be served";
    }
    void TearDown() override {
        server_.reset();
        std::filesystem::remove_all(root_);
    }
    void start(WebServerOptions o = {}) {
        o.port = 0;
        o.web_root = root_.string();
        if (!o.on_operator) {
            o.on_operator = [this](const std::string& body) {
                last_body_ = body;
                return Reply{202, R"({"requested":[]})"};
            };
        }
        auto s = WebServer::start(hub_, o);
        ASSERT_TRUE(std::holds_alternative<std::unique_ptr<WebServer>>(s))
            << std::get<std::string>(s);
        server_ = std::move(std::get<std::unique_ptr<WebServer>>(s));
    }
    tcp::endpoint endpoint() const {
        return {net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(server_->port())};
    }
    http::response<http::string_body> request(http::verb verb, const std::string& target,
                                              const std::string& body = "",
                                              const std::string& type = "application/json") {
        tcp::socket s(ioc_);
        s.connect(endpoint());
        http::request<http::string_body> req{verb, target, 11};
        req.set(http::field::host, "127.0.0.1");
        if (!body.empty()) {
            req.set(http::field::content_type, type);
            req.body() = body;
            req.prepare_payload();
        }
        http::write(s, req);
        beast::flat_buffer b;
        http::response<http::string_body> res;
        http::read(s, b, res);
        return res;
    }
    http::response<http::string_body> raw(const std::string& bytes) {
        tcp::socket s(ioc_);
        s.connect(endpoint());
        net::write(s, net::buffer(bytes));
        beast::flat_buffer b;
        http::response<http::string_body> res;
        http::read(s, b, res);
        return res;
    }

    std::filesystem::path root_;
    Hub hub_{{}, {64, 50'000'000}};
    std::unique_ptr<WebServer> server_;
    net::io_context ioc_;
    std::string last_body_;
};

TEST_F(DashboardServer, ServesTheWebRootsFilesAndNothingElse) {
    start();
    EXPECT_EQ(server_->files(), 2u);
    auto res = request(http::verb::get, "/");
    EXPECT_EQ(res.result_int(), 200);
    EXPECT_EQ(res.body(), "<!doctype html><p>page</p>");
    EXPECT_EQ(res[http::field::content_type], "text/html; charset=utf-8");
    res = request(http::verb::get, "/assets/app.js");
    EXPECT_EQ(res.result_int(), 200);
    EXPECT_EQ(res[http::field::content_type], "text/javascript; charset=utf-8");
    EXPECT_EQ(request(http::verb::get, "/../cfguard-secret.txt").result_int(), 404);
    EXPECT_EQ(request(http::verb::get, "/assets/../../cfguard-secret.txt").result_int(), 404);
    EXPECT_EQ(request(http::verb::get, "/missing.js").result_int(), 404);
    {
        tcp::socket s(ioc_);
        s.connect(endpoint());
        http::request<http::empty_body> req{http::verb::head, "/", 11};
        req.set(http::field::host, "127.0.0.1");
        http::write(s, req);
        beast::flat_buffer b;
        http::response_parser<http::empty_body> head;
        head.skip(true);  // a HEAD's answer announces a body it does not send
        http::read(s, b, head);
        EXPECT_EQ(head.get().result_int(), 200);
        EXPECT_EQ(head.get()[http::field::content_length], "26") << "the GET's length";
    }
    EXPECT_EQ(request(http::verb::delete_, "/").result_int(), 405);
}

TEST_F(DashboardServer, BadRequestsGetHttpErrors) {
    start();
    EXPECT_EQ(raw("GARBAGE\r\n\r\n").result_int(), 400);
    EXPECT_EQ(raw("GET / HTTP/1.1\r\nHost: x\r\nContent-Length: 100000\r\n\r\n").result_int(), 413);
    EXPECT_EQ(request(http::verb::get, "/api/operator").result_int(), 405);
    EXPECT_EQ(request(http::verb::post, "/api/operator", "{}", "text/plain").result_int(), 415)
        << "a JSON type, which no other site's page can send without asking first";
    EXPECT_TRUE(last_body_.empty());
    auto res = request(http::verb::post, "/api/operator", R"({"action":"land"})");
    EXPECT_EQ(res.result_int(), 202);
    EXPECT_EQ(last_body_, R"({"action":"land"})") << "the body reaches the handler as sent";
    EXPECT_EQ(request(http::verb::post, "/api/snapshot", "{}").result_int(), 405);
    res = request(http::verb::get, "/api/snapshot");
    EXPECT_EQ(res.result_int(), 200);
    EXPECT_EQ(json::parse(res.body())["type"], "snapshot");
}

TEST_F(DashboardServer, ARequestForAnotherHostNameOrFromAnotherSitesPageIsRefused) {
    start();
    tcp::socket s(ioc_);
    s.connect(endpoint());
    http::request<http::string_body> req{http::verb::post, "/api/operator", 11};
    req.set(http::field::host, "attacker.example:" + std::to_string(server_->port()));
    req.set(http::field::content_type, "application/json");
    req.body() = R"({"action":"land","vehicle":"*","confirm":true})";
    req.prepare_payload();
    http::write(s, req);
    beast::flat_buffer b;
    http::response<http::string_body> res;
    http::read(s, b, res);
    EXPECT_EQ(res.result_int(), 421) << "a re-pointed name (DNS rebinding)";
    EXPECT_TRUE(last_body_.empty()) << "the request never reached the handler";
    websocket::stream<tcp::socket> ws(ioc_);
    ws.next_layer().connect(endpoint());
    ws.set_option(websocket::stream_base::decorator([](websocket::request_type& r) {
        r.set(http::field::origin, "https://attacker.example");
    }));
    beast::error_code ec;
    ws.handshake("127.0.0.1", "/ws", ec);
    EXPECT_EQ(ec, websocket::error::upgrade_declined) << "another site's page may not open /ws";
}

TEST_F(DashboardServer, AWebRootWithoutAPageIsAClearError) {
    std::filesystem::remove(root_ / "index.html");
    WebServerOptions o;
    o.web_root = root_.string();
    auto s = WebServer::start(hub_, o);
    ASSERT_TRUE(std::holds_alternative<std::string>(s));
    EXPECT_NE(std::get<std::string>(s).find("has no index.html"), std::string::npos);
    o.web_root = (root_ / "nowhere").string();
    s = WebServer::start(hub_, o);
    ASSERT_TRUE(std::holds_alternative<std::string>(s));
    EXPECT_NE(std::get<std::string>(s).find("is not a directory"), std::string::npos);
}

TEST_F(DashboardServer, APageGetsTheSnapshotThenTheEventsInOrder) {
    start();
    hub_.update([](FleetView& v, std::vector<Message>& out) { v.on_silence("cf1", true, out); });
    websocket::stream<tcp::socket> ws(ioc_);
    ws.next_layer().connect(endpoint());
    ws.handshake("127.0.0.1", "/ws");
    beast::flat_buffer b;
    ws.read(b);
    json frame = json::parse(beast::buffers_to_string(b.data()));
    ASSERT_GE(frame.size(), 1u);
    EXPECT_EQ(frame[0]["type"], "snapshot");
    EXPECT_EQ(frame[0]["seq"], 1);
    for (int i = 0; i < 20; ++i) {
        hub_.update(
            [i](FleetView& v, std::vector<Message>& out) { v.on_silence("cf1", i % 2 == 0, out); });
    }
    std::uint64_t expected = 2;
    while (expected <= 21) {
        b.clear();
        ws.read(b);
        for (const auto& m : json::parse(beast::buffers_to_string(b.data()))) {
            EXPECT_EQ(m["seq"], expected) << "every event, in order";
            ++expected;
        }
    }
    ws.close(websocket::close_code::normal);
}

TEST_F(DashboardServer, APageThatStopsReadingIsDroppedAndNeverHoldsTheDdsSideUp) {
    WebServerOptions o;
    o.flush_interval_ns = 10'000'000;
    start(o);
    websocket::stream<tcp::socket> ws(ioc_);
    ws.next_layer().connect(endpoint());
    ws.handshake("127.0.0.1", "/ws");
    for (int i = 0; i < 200 && hub_.clients() == 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_EQ(hub_.clients(), 1u);
    // The page reads nothing while far more than the sockets' buffers hold is queued for it:
    // every update returns (this thread is the DDS side), and the page goes.
    msg::FaultEvent f;
    f.vehicle("cf1");
    f.kind("scalar_freq");
    f.detector("outage");
    f.channel("a-channel-name-of-31-characters");
    f.source("cfguard-outage@a-host-name-as-long-as-the-idl-holds");
    for (int i = 0; i < 200000 && hub_.clients() > 0; ++i) {
        hub_.update([&f](FleetView& v, std::vector<Message>& out) { v.on_fault(f, 0, out); });
    }
    for (int i = 0; i < 500 && hub_.clients() > 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_EQ(hub_.clients(), 0u) << "the page that fell behind is dropped";
}

}  // namespace
}  // namespace cfguard::dash
