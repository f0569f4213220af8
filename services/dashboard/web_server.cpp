// SPDX-License-Identifier: Apache-2.0
#include "web_server.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

#include "cfguard/dds/dds.hpp"
#include "foxglove.hpp"
#include "request_guard.hpp"

namespace cfguard::dash {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using namespace std::chrono_literals;

namespace {

constexpr std::size_t kBodyLimit = 8192;
constexpr std::size_t kHeaderLimit = 8192;

struct File {
    std::string type;
    std::string body;
};

std::string content_type(const std::filesystem::path& p) {
    static const std::map<std::string, std::string> kTypes = {
        {".html", "text/html; charset=utf-8"},
        {".js", "text/javascript; charset=utf-8"},
        {".mjs", "text/javascript; charset=utf-8"},
        {".css", "text/css; charset=utf-8"},
        {".json", "application/json"},
        {".svg", "image/svg+xml"},
        {".png", "image/png"},
        {".ico", "image/x-icon"},
        {".map", "application/json"},
        {".txt", "text/plain; charset=utf-8"}};
    const auto found = kTypes.find(p.extension().string());
    return found == kTypes.end() ? "application/octet-stream" : found->second;
}

/// Every regular file under the root, by its URL path ("/assets/app.js"): the only paths served,
/// so no request can name a file outside them.
std::variant<std::map<std::string, File>, std::string> load_root(const std::string& root) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (root.empty() || !fs::is_directory(root, ec)) {
        return "web root '" + root + "' is not a directory (build the page: cmake --build)";
    }
    std::map<std::string, File> files;
    for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
        if (!it->is_regular_file()) {
            continue;
        }
        std::ifstream in(it->path(), std::ios::binary);
        std::ostringstream body;
        body << in.rdbuf();
        if (!in) {
            return "cannot read " + it->path().string();
        }
        files["/" + fs::relative(it->path(), root).generic_string()] = {content_type(it->path()),
                                                                        body.str()};
    }
    if (ec) {
        return "cannot list web root '" + root + "': " + ec.message();
    }
    if (files.count("/index.html") == 0) {
        return "web root '" + root + "' has no index.html";
    }
    return files;
}

std::int64_t now_ns() { return static_cast<std::int64_t>(dds::now_ns()); }

}  // namespace

struct WebServer::Impl {
    Hub& hub;
    WebServerOptions options;
    std::map<std::string, File> files;
    std::atomic<std::size_t> pages{0};  // before ioc: its sessions count down as it goes
    net::io_context ioc{1};
    tcp::acceptor acceptor{ioc};
    tcp::acceptor foxglove_acceptor{ioc};
    std::thread thread;

    Impl(Hub& h, WebServerOptions o) : hub(h), options(std::move(o)) {}
    void accept(tcp::acceptor& a, bool foxglove);
    http::response<http::string_body> answer(const http::request<http::string_body>& req) const;
};

namespace {

/// What a page's and a Foxglove client's WebSocket share: the handshake and its timeouts, a
/// queue at the hub with its wake, the reading loop, the writer's tick and leaving the hub. The
/// derived session writes (flush()), and reads the client's text (on_text()). Lives on the
/// server's one thread.
template <class Derived>
class HubSession : public std::enable_shared_from_this<Derived> {
public:
    HubSession(tcp::socket socket, WebServer::Impl& server)
        : ws_(std::move(socket)), server_(server), timer_(ws_.get_executor()) {
        ++server_.pages;
    }
    /// Also when the server goes with the session still open: the hub must not wake it then.
    ~HubSession() {
        if (client_) {
            server_.hub.leave(client_);
            client_->set_wake({});
        }
        --server_.pages;
    }

    /// The handshake (answering `subprotocol` when not empty), then the hub's queue, with the
    /// snapshot first when `snapshot`.
    void run(http::request<http::string_body> req, std::string subprotocol, bool snapshot) {
        websocket::stream_base::timeout t{};
        t.handshake_timeout = std::chrono::seconds(10);
        t.idle_timeout = std::chrono::seconds(5);  // a vanished client: no pong within 5 s
        t.keep_alive_pings = true;
        ws_.set_option(t);
        ws_.set_option(
            websocket::stream_base::decorator([subprotocol](websocket::response_type& res) {
                res.set(http::field::server, "cfguard-dashboard");
                if (!subprotocol.empty()) {
                    res.set(http::field::sec_websocket_protocol, subprotocol);
                }
            }));
        ws_.async_accept(req, [self = this->shared_from_this(), snapshot](beast::error_code ec) {
            if (!ec) {
                self->joined(snapshot);
            }
        });
    }

protected:
    /// Leaves the hub (at once: the DDS side stops queueing for this client) and stops the tick.
    void finish() {
        closing_ = true;
        timer_.cancel();
        if (client_) {
            server_.hub.leave(client_);
            client_->set_wake({});
            client_.reset();
        }
    }

    websocket::stream<beast::tcp_stream> ws_;
    WebServer::Impl& server_;
    net::steady_timer timer_;
    std::shared_ptr<Hub::Client> client_;
    bool closing_ = false;

private:
    Derived& derived() { return static_cast<Derived&>(*this); }

    void joined(bool snapshot) {
        client_ = server_.hub.join(now_ns(), snapshot);
        std::weak_ptr<Derived> weak = this->shared_from_this();
        auto executor = ws_.get_executor();
        client_->set_wake([weak, executor] {
            net::post(executor, [weak] {
                if (auto self = weak.lock()) {
                    self->flush();
                }
            });
        });
        derived().greet();
        read();
        tick();
        derived().flush();
    }

    void read() {
        ws_.async_read(in_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
            if (ec) {
                self->finish();
                return;
            }
            if (self->ws_.got_text()) {
                self->on_text(beast::buffers_to_string(self->in_.data()));
            }
            self->in_.consume(self->in_.size());
            self->read();
        });
    }

    void tick() {
        timer_.expires_after(std::chrono::nanoseconds(server_.options.flush_interval_ns));
        timer_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
            if (!ec && !self->closing_) {
                self->flush();
                self->tick();
            }
        });
    }

    beast::flat_buffer in_;
};

/// One page's WebSocket: the snapshot, then what the hub queues for it, one frame at a time (a
/// JSON array); a page that falls behind is told and closed.
class PageSession : public HubSession<PageSession> {
public:
    using HubSession::HubSession;

    void greet() { ws_.text(true); }
    void on_text(const std::string&) {}  // a page has nothing to say here: requests are POSTs

    void flush() {
        if (closing_ || !client_) {
            return;
        }
        if (client_->fallen_behind()) {
            spdlog::warn(
                "cfguard-dashboard: a page fell behind (more events waiting than "
                "--max-events); dropped, told to reload");
            finish();
            if (writing_) {
                beast::get_lowest_layer(ws_).close();  // its last write never ends: no goodbye
                return;
            }
            // The goodbye, given a second: a page that reads nothing never takes it.
            out_ =
                R"([{"type":"dropped","reason":"fell behind: too many events waiting; reload"}])";
            ws_.async_write(net::buffer(out_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t) {
                                if (!ec) {
                                    self->ws_.async_close(websocket::close_code::try_again_later,
                                                          [](beast::error_code) {});
                                }
                            });
            timer_.expires_after(std::chrono::seconds(1));
            timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
                if (!ec) {
                    beast::get_lowest_layer(self->ws_).close();
                }
            });
            return;
        }
        if (writing_) {
            return;
        }
        out_ = client_->take(now_ns());
        if (out_.empty()) {
            return;
        }
        writing_ = true;
        ws_.async_write(net::buffer(out_),
                        [self = shared_from_this()](beast::error_code ec, std::size_t) {
                            self->writing_ = false;
                            if (ec) {
                                self->finish();
                                return;
                            }
                            self->flush();
                        });
    }

private:
    std::string out_;
    bool writing_ = false;
};

/// One Foxglove client: server info and the channels, then a binary frame per sample of each
/// subscribed channel, from the same hub queue as a page (events all, bulk decimated).
class FoxgloveSession : public HubSession<FoxgloveSession> {
public:
    using HubSession::HubSession;

    void greet() {
        send(true, foxglove::server_info("cfguard-dashboard", std::to_string(now_ns())));
        send(true, foxglove::advertise());
    }
    void on_text(const std::string& text) {
        const std::string answer = subscriptions_.on_text(text);
        if (!answer.empty()) {
            send(true, answer);
        }
    }  // a binary frame would be client publishing, which this server does not offer

    void flush() {
        if (closing_ || !client_) {
            return;
        }
        if (client_->fallen_behind()) {
            spdlog::warn("cfguard-dashboard: a Foxglove client fell behind; dropped");
            finish();
            beast::get_lowest_layer(ws_).close();
            return;
        }
        for (const auto& m : client_->take_messages(now_ns())) {
            if (m.topic == nullptr || !m.payload) {
                continue;  // the dashboard's own messages: no topic's sample
            }
            for (const auto sub : subscriptions_.of(m.topic)) {
                send(false,
                     foxglove::message_data(sub, static_cast<std::uint64_t>(m.t_ns), *m.payload));
            }
        }
    }

private:
    void send(bool text, std::string frame) {
        out_.emplace_back(text, std::move(frame));
        write();
    }
    void write() {
        if (writing_ || out_.empty() || closing_) {
            return;
        }
        writing_ = true;
        ws_.text(out_.front().first);
        ws_.async_write(net::buffer(out_.front().second),
                        [self = shared_from_this()](beast::error_code ec, std::size_t) {
                            self->writing_ = false;
                            self->out_.pop_front();
                            if (ec) {
                                self->finish();
                                return;
                            }
                            self->write();
                        });
    }

    foxglove::Subscriptions subscriptions_;
    std::deque<std::pair<bool, std::string>> out_;  // (text, frame), the front being written
    bool writing_ = false;
};

/// One HTTP connection: requests answered in turn, or handed to a PageSession on an upgrade.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
public:
    HttpSession(tcp::socket socket, WebServer::Impl& server, bool foxglove)
        : stream_(std::move(socket)), server_(server), foxglove_(foxglove) {}

    void run() { read(); }

private:
    void read() {
        parser_.emplace();
        parser_->body_limit(kBodyLimit);
        parser_->header_limit(kHeaderLimit);
        stream_.expires_after(30s);
        http::async_read(stream_, buffer_, *parser_,
                         beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
    }

    void on_read(beast::error_code ec, std::size_t) {
        if (ec == http::error::end_of_stream || ec == beast::error::timeout) {
            beast::error_code ignored;
            stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
            return;
        }
        if (ec) {
            // A request that does not parse, or too large: answered, then the connection closed.
            const int status =
                ec == http::error::body_limit || ec == http::error::header_limit ? 413 : 400;
            auto res = std::make_shared<http::response<http::string_body>>(
                static_cast<http::status>(status), 11);
            res->set(http::field::content_type, "application/json");
            res->set(http::field::connection, "close");
            res->body() =
                error_body(status == 413 ? "request too large" : "bad request: " + ec.message());
            res->prepare_payload();
            write(std::move(res), true);
            return;
        }
        http::request<http::string_body> req = parser_->release();
        if (foxglove_) {
            upgrade_foxglove(std::move(req));
            return;
        }
        const std::string host(req[http::field::host]);
        if (!host_allowed(host, server_.options.bind)) {
            respond(req, {421, error_body("Host '" + host + "' does not name this dashboard (" +
                                          server_.options.bind + "); open it by its address")});
            return;
        }
        if (websocket::is_upgrade(req)) {
            if (!origin_allowed(std::string(req[http::field::origin]), host)) {
                respond(req, {403, error_body("a page of another site may not open /ws")});
                return;
            }
            if (req.target() != "/ws") {
                respond(req, {404, error_body("no WebSocket at this path; the page's is /ws")});
                return;
            }
            if (server_.pages.load() >= server_.options.max_pages) {
                respond(req, {503, error_body("too many pages open")});
                return;
            }
            stream_.expires_never();
            std::make_shared<PageSession>(stream_.release_socket(), server_)
                ->run(std::move(req), "", true);
            return;
        }
        auto res = std::make_shared<http::response<http::string_body>>(server_.answer(req));
        write(std::move(res), !req.keep_alive());
    }

    void upgrade_foxglove(http::request<http::string_body> req) {
        if (!websocket::is_upgrade(req)) {
            respond(req, {426, error_body("this port speaks the Foxglove WebSocket protocol (" +
                                          std::string(foxglove::kSubprotocol) + ")")});
            return;
        }
        const auto offered = req[http::field::sec_websocket_protocol];
        if (offered.find(
                beast::string_view(foxglove::kSubprotocol.data(), foxglove::kSubprotocol.size())) ==
            beast::string_view::npos) {
            respond(req, {400, error_body("no subprotocol " + std::string(foxglove::kSubprotocol) +
                                          " offered")});
            return;
        }
        if (server_.pages.load() >= server_.options.max_pages) {
            respond(req, {503, error_body("too many clients")});
            return;
        }
        stream_.expires_never();
        std::make_shared<FoxgloveSession>(stream_.release_socket(), server_)
            ->run(std::move(req), std::string(foxglove::kSubprotocol), false);
    }

    void respond(const http::request<http::string_body>& req, const Reply& r) {
        auto res = std::make_shared<http::response<http::string_body>>(
            static_cast<http::status>(r.status), req.version());
        res->set(http::field::content_type, "application/json");
        res->body() = r.body;
        res->prepare_payload();
        write(std::move(res), true);
    }

    void write(std::shared_ptr<http::response<http::string_body>> res, bool close) {
        http::async_write(
            stream_, *res,
            [self = shared_from_this(), res, close](beast::error_code ec, std::size_t) {
                if (ec || close) {
                    beast::error_code ignored;
                    self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                    return;
                }
                self->read();
            });
    }

    beast::tcp_stream stream_;
    WebServer::Impl& server_;
    beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::string_body>> parser_;
    bool foxglove_;
};

}  // namespace

http::response<http::string_body> WebServer::Impl::answer(
    const http::request<http::string_body>& req) const {
    http::response<http::string_body> res{http::status::ok, req.version()};
    res.set(http::field::server, "cfguard-dashboard");
    res.keep_alive(req.keep_alive());
    const auto json_reply = [&](const Reply& r) {
        res.result(static_cast<http::status>(r.status));
        res.set(http::field::content_type, "application/json");
        res.set(http::field::cache_control, "no-store");
        res.body() = r.body;
    };
    std::string path(req.target());
    if (const auto q = path.find('?'); q != std::string::npos) {
        path.resize(q);
    }
    if (path == "/api/operator") {
        if (req.method() != http::verb::post) {
            res.set(http::field::allow, "POST");
            json_reply({405, error_body("POST a JSON request here")});
        } else if (req[http::field::content_type].find("application/json") ==
                   beast::string_view::npos) {
            // A JSON content type cannot be sent across origins without the browser asking
            // first, which this server never answers: no other site can post a request.
            json_reply({415, error_body("Content-Type must be application/json")});
        } else {
            json_reply(options.on_operator ? options.on_operator(req.body())
                                           : Reply{503, error_body("no operator requests here")});
        }
    } else if (path == "/api/snapshot") {
        if (req.method() != http::verb::get && req.method() != http::verb::head) {
            res.set(http::field::allow, "GET, HEAD");
            json_reply({405, error_body("only GET")});
        } else {
            json_reply({200, hub.snapshot(now_ns())});
        }
    } else if (req.method() != http::verb::get && req.method() != http::verb::head) {
        res.set(http::field::allow, "GET, HEAD");
        json_reply({405, error_body("only GET and HEAD")});
    } else if (const auto found = files.find(path == "/" ? "/index.html" : path);
               found != files.end()) {
        res.set(http::field::content_type, found->second.type);
        res.set(http::field::cache_control, "no-cache");
        res.body() = found->second.body;
    } else {
        json_reply({404, error_body("not found")});
    }
    res.prepare_payload();
    if (req.method() == http::verb::head) {
        res.body().clear();  // the length stays the GET's
    }
    return res;
}

void WebServer::Impl::accept(tcp::acceptor& a, bool foxglove) {
    a.async_accept(net::make_strand(ioc),
                   [this, &a, foxglove](beast::error_code ec, tcp::socket socket) {
                       if (ec == net::error::operation_aborted) {
                           return;
                       }
                       if (!ec) {
                           std::make_shared<HttpSession>(std::move(socket), *this, foxglove)->run();
                       }
                       accept(a, foxglove);
                   });
}

namespace {

std::optional<std::string> listen(tcp::acceptor& a, const net::ip::address& address, int port,
                                  const std::string& bind) {
    const tcp::endpoint endpoint{address, static_cast<unsigned short>(port)};
    beast::error_code ec;
    a.open(endpoint.protocol(), ec);
    if (!ec) {
        a.set_option(net::socket_base::reuse_address(true), ec);
    }
    if (!ec) {
        a.bind(endpoint, ec);
    }
    if (!ec) {
        a.listen(net::socket_base::max_listen_connections, ec);
    }
    if (ec) {
        return "cannot listen on " + bind + ":" + std::to_string(port) + ": " + ec.message();
    }
    return std::nullopt;
}

}  // namespace

std::variant<std::unique_ptr<WebServer>, std::string> WebServer::start(Hub& hub,
                                                                       WebServerOptions options) {
    auto impl = std::make_unique<Impl>(hub, std::move(options));
    auto files = load_root(impl->options.web_root);
    if (auto* e = std::get_if<std::string>(&files)) {
        return *e;
    }
    impl->files = std::move(std::get<0>(files));
    beast::error_code ec;
    const auto address = net::ip::make_address(impl->options.bind, ec);
    if (ec) {
        return "--bind '" + impl->options.bind + "' is not an IP address";
    }
    if (auto e = listen(impl->acceptor, address, impl->options.port, impl->options.bind)) {
        return *e;
    }
    impl->accept(impl->acceptor, false);
    if (impl->options.foxglove_port >= 0) {
        if (auto e = listen(impl->foxglove_acceptor, address, impl->options.foxglove_port,
                            impl->options.bind)) {
            return "Foxglove: " + *e;
        }
        impl->accept(impl->foxglove_acceptor, true);
    }
    impl->thread = std::thread([raw = impl.get()] { raw->ioc.run(); });
    return std::unique_ptr<WebServer>(new WebServer(std::move(impl)));
}

WebServer::WebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WebServer::~WebServer() {
    impl_->ioc.stop();
    if (impl_->thread.joinable()) {
        impl_->thread.join();
    }
}

int WebServer::port() const { return impl_->acceptor.local_endpoint().port(); }

int WebServer::foxglove_port() const {
    return impl_->foxglove_acceptor.is_open() ? impl_->foxglove_acceptor.local_endpoint().port()
                                              : -1;
}

std::size_t WebServer::files() const { return impl_->files.size(); }

}  // namespace cfguard::dash
