// SPDX-License-Identifier: Apache-2.0
#include "dashboard_node.hpp"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <thread>

#include "cfguard/wire/wire.hpp"
#include "hub.hpp"
#include "layout.hpp"
#include "operator_request.hpp"
#include "service.hpp"
#include "web_server.hpp"

namespace cfguard::dash {

using namespace std::chrono_literals;

namespace {

std::int64_t now_ns() { return static_cast<std::int64_t>(dds::now_ns()); }

}  // namespace

int run_dashboard_node(int argc, char** argv) {
    CLI::App cli{
        "cfguard-dashboard: every vehicle of the lab in a browser, live. Serves its page over "
        "HTTP and pushes updates over a WebSocket (/ws): fault events, overrides and acks in "
        "order and all of them, telemetry decimated per page. An operator's land, stop or "
        "release goes to the arbiter as a request (cfguard/operator/request), never to a "
        "gateway"};
    svc::ServiceOptions o;
    o.dds.service = "cfguard-dashboard";
    svc::add_service_options(cli, o);
    cli.remove_option(cli.get_option("--config"));  // shows what others decide; no config
    WebServerOptions web;
    web.web_root = svc::layout::dashboard_web_root();
    cli.add_option("--port", web.port, "HTTP port (0: any free port, logged)")
        ->capture_default_str()
        ->check(CLI::Range(0, 65535));
    cli.add_option("--bind", web.bind, "Address to listen on; the default serves this machine only")
        ->capture_default_str();
    cli.add_option("--web-root", web.web_root, "Directory of the built page")
        ->capture_default_str();
    cli.add_option("--foxglove-port", web.foxglove_port,
                   "Also serve the Foxglove WebSocket protocol (foxglove.websocket.v1, JSON "
                   "with JSON Schema) on this port: fault, override, ack, unbalance, state and "
                   "link, one channel each (-1: off)")
        ->capture_default_str()
        ->check(CLI::Range(-1, 65535));
    double bulk_hz = 10.0;
    cli.add_option("--bulk-hz", bulk_hz,
                   "Telemetry updates a page gets per second and vehicle, at most (events are "
                   "never decimated)")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 100.0));
    std::size_t max_events = ClientQueueConfig{}.max_events;
    cli.add_option("--max-events", max_events,
                   "Events a page may have waiting; a page further behind is told and dropped "
                   "(it reloads its snapshot)")
        ->capture_default_str()
        ->check(CLI::Range(16, 1000000));
    cli.add_option("--max-pages", web.max_pages, "WebSocket pages at once")
        ->capture_default_str()
        ->check(CLI::Range(1, 1024));
    bool read_only = false;
    cli.add_flag("--read-only", read_only,
                 "Refuse operator requests (403): a wall display that cannot land anything");
    double duration_s = 0.0;
    cli.add_option("--duration", duration_s, "Seconds to run (default: until SIGINT/SIGTERM)")
        ->check(CLI::Range(0.0, 864000.0));
    auto started_service = svc::start_service(cli, o, argc, argv);
    if (const int* rc = std::get_if<int>(&started_service)) {
        return *rc;
    }
    auto& participant = std::get<svc::Started>(started_service).participant;
    const std::string me = participant->name();

    const auto interval_ns = static_cast<std::int64_t>(1e9 / bulk_hz);
    FleetViewConfig view;
    view.state_interval_ns = interval_ns;
    Hub hub(view, {max_events, interval_ns});
    web.flush_interval_ns = interval_ns;

    bool ok = true;
    auto requests = svc::require(
        participant->writer<msg::OperatorRequest>(dds::topic::kOperator, "operator_writer"), ok);
    if (!ok) {
        return 2;
    }
    std::mutex request_mutex;
    std::uint64_t request_seq = 0;
    web.on_operator = [&](const std::string& body) -> Reply {
        if (read_only) {
            return {403, error_body("this dashboard is read-only (--read-only)")};
        }
        auto read = read_operator_request(body, hub.vehicles());
        if (auto* refused = std::get_if<Reply>(&read)) {
            spdlog::warn("{}: operator request refused ({}): {}", me, refused->status,
                         refused->body);
            return *refused;
        }
        const auto& order = std::get<OperatorOrder>(read);
        std::lock_guard lock(request_mutex);
        nlohmann::json sent = nlohmann::json::array();
        for (const auto& r : requests_of(order, me, request_seq + 1, dds::now_ns())) {
            request_seq = r.seq();
            if (!requests->write(r)) {
                spdlog::error("{}: could not publish the operator's {} for {}", me,
                              wire::name(r.action()), r.vehicle().c_str());
                return {503, error_body("the request could not be published")};
            }
            spdlog::warn("{}: operator {} asks {} for {} (request {})", me, r.who().c_str(),
                         wire::name(r.action()), r.vehicle().c_str(), r.seq());
            sent.push_back({{"vehicle", r.vehicle().c_str()}, {"seq", r.seq()}});
        }
        // Accepted: the arbiter decides, and its fault event and override follow on /ws.
        return {202, nlohmann::json{{"requested", sent},
                                    {"action", wire::name(order.action)},
                                    {"arbiter", requests->matched() > 0}}
                         .dump()};
    };

    // Every callback updates the view under the hub's lock and queues for the pages; none
    // waits on a page.
    const auto feed = [&hub](auto handler) {
        return [&hub, handler](auto&& sample, const dds::SampleMeta&) {
            hub.update([&](FleetView& v, std::vector<Message>& out) { handler(v, sample, out); });
        };
    };
    auto r_state = svc::require(
        participant->reader<msg::State>(dds::topic::kState, "state_reader",
                                        feed([](FleetView& v, const msg::State& s, auto& out) {
                                            v.on_state(s, now_ns(), out);
                                        })),
        ok);
    auto r_innovation =
        svc::require(participant->reader<msg::InnovationBatch>(
                         dds::topic::kInnovation, "recorder_innovation_reader",
                         feed([](FleetView& v, const msg::InnovationBatch& b, auto& out) {
                             v.on_innovation(b, now_ns(), out);
                         })),
                     ok);
    // The link reader's deadline is `cfguard watch`'s: SILENT on the page exactly when there.
    auto r_link = svc::require(participant->reader<msg::LinkStatus>(
                                   dds::topic::kLink, "link_reader",
                                   feed([](FleetView& v, const msg::LinkStatus& l, auto& out) {
                                       v.on_link(l, now_ns(), out);
                                   }),
                                   {},
                                   [&hub](const std::string& vehicle, bool silent) {
                                       hub.update([&](FleetView& v, std::vector<Message>& out) {
                                           v.on_silence(vehicle, silent, out);
                                       });
                                   }),
                               ok);
    auto r_capability = svc::require(
        participant->reader<msg::Capability>(dds::topic::kCapability, "capability_reader",
                                             feed([](FleetView& v, const msg::Capability& c,
                                                     auto& out) { v.on_capability(c, out); })),
        ok);
    auto r_fault = svc::require(
        participant->reader<msg::FaultEvent>(dds::topic::kFault, "fault_reader",
                                             feed([](FleetView& v, const msg::FaultEvent& f,
                                                     auto& out) { v.on_fault(f, now_ns(), out); })),
        ok);
    auto r_override = svc::require(participant->reader<msg::OverrideCommand>(
                                       dds::topic::kOverride, "override_reader",
                                       feed([](FleetView& v, const msg::OverrideCommand& c,
                                               auto& out) { v.on_override(c, now_ns(), out); })),
                                   ok);
    auto r_ack = svc::require(
        participant->reader<msg::OverrideAck>(dds::topic::kAck, "ack_reader",
                                              feed([](FleetView& v, const msg::OverrideAck& a,
                                                      auto& out) { v.on_ack(a, now_ns(), out); })),
        ok);
    auto r_unbalance = svc::require(participant->reader<msg::UnbalanceHealth>(
                                        dds::topic::kUnbalance, "health_reader",
                                        feed([](FleetView& v, const msg::UnbalanceHealth& h,
                                                auto& out) { v.on_unbalance(h, now_ns(), out); })),
                                    ok);
    auto r_residual = svc::require(participant->reader<msg::ResidualHealth>(
                                       dds::topic::kResidualHealth, "health_reader",
                                       feed([](FleetView& v, const msg::ResidualHealth& h,
                                               auto& out) { v.on_residual(h, now_ns(), out); })),
                                   ok);
    if (!ok) {
        return 2;
    }
    auto server = WebServer::start(hub, web);
    if (auto* e = std::get_if<std::string>(&server)) {
        svc::log_fatal(*e);
        return 2;
    }
    auto& http = std::get<std::unique_ptr<WebServer>>(server);
    svc::install_stop_handlers();
    spdlog::info("{}: serving http://{}:{}/ ({} files from {}); operator requests {}", me, web.bind,
                 http->port(), http->files(), web.web_root,
                 read_only ? "refused (--read-only)" : "go to the arbiter");
    if (http->foxglove_port() >= 0) {
        spdlog::info("{}: Foxglove WebSocket protocol on ws://{}:{}/", me, web.bind,
                     http->foxglove_port());
    }
    const auto start = std::chrono::steady_clock::now();
    while (!svc::stop_requested().load()) {
        std::this_thread::sleep_for(100ms);
        if (duration_s > 0.0 &&
            std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(duration_s)) {
            break;
        }
    }
    // The readers go first (no more updates for the pages), then the pages and their server,
    // then the writer their requests use, then the participant.
    r_state.reset();
    r_innovation.reset();
    r_link.reset();
    r_capability.reset();
    r_fault.reset();
    r_override.reset();
    r_ack.reset();
    r_unbalance.reset();
    r_residual.reset();
    http.reset();
    requests.reset();
    spdlog::info("{}: stopped", me);
    return 0;
}

}  // namespace cfguard::dash
