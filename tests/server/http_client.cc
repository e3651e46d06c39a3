#include "tests/server/http_client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <array>
#include <cctype>
#include <thread>

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace skinmap::testing {

struct HttpClient::Impl {
  net::io_context ioc;
  std::optional<beast::tcp_stream> stream;
  beast::flat_buffer buffer;
};

HttpClient::HttpClient(std::string host, int port) : impl_(std::make_unique<Impl>()), host_(std::move(host)), port_(port) {}
HttpClient::~HttpClient() { disconnect(); }

void HttpClient::disconnect() {
  if (impl_->stream) {
    beast::error_code ec;
    impl_->stream->socket().shutdown(tcp::socket::shutdown_both, ec);
    impl_->stream.reset();
  }
  impl_->buffer.clear();
}

HttpReply HttpClient::request(const std::string& method, const std::string& target, const std::string& body,
                              const std::map<std::string, std::string>& headers) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!impl_->stream) {
      impl_->stream.emplace(impl_->ioc);
      tcp::resolver resolver(impl_->ioc);
      impl_->stream->connect(resolver.resolve(host_, std::to_string(port_)));
      ++connections_;
    }
    http::request<http::string_body> req{http::string_to_verb(method), target, 11};
    req.set(http::field::host, host_);
    for (const auto& [k, v] : headers) req.set(k, v);
    req.body() = body;
    req.prepare_payload();
    beast::error_code ec;
    impl_->stream->expires_after(std::chrono::seconds(120));
    http::write(*impl_->stream, req, ec);
    http::response_parser<http::string_body> parser;
    parser.body_limit(std::uint64_t(1) << 32);
    if (!ec) http::read(*impl_->stream, impl_->buffer, parser, ec);
    if (ec) {
      // The server closed an idle keep-alive connection: retry once on a new one.
      disconnect();
      if (attempt == 0 && (ec == http::error::end_of_stream || ec == net::error::connection_reset ||
                           ec == net::error::broken_pipe)) {
        continue;
      }
      throw std::runtime_error("HTTP " + method + " " + target + ": " + ec.message());
    }
    auto res = parser.release();
    HttpReply reply;
    reply.status = static_cast<int>(res.result_int());
    for (const auto& f : res) {
      std::string name(f.name_string());
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      reply.headers[name] = std::string(f.value());
    }
    reply.body = std::move(res.body());
    if (!res.keep_alive()) disconnect();
    return reply;
  }
  throw std::runtime_error("unreachable");
}

HttpReply HttpClient::request_bytes(const std::string& method, const std::string& target, const char* data,
                                    std::size_t size, const std::map<std::string, std::string>& headers) {
  if (!impl_->stream) {
    impl_->stream.emplace(impl_->ioc);
    tcp::resolver resolver(impl_->ioc);
    impl_->stream->connect(resolver.resolve(host_, std::to_string(port_)));
    ++connections_;
  }
  std::string head = method + " " + target + " HTTP/1.1\r\nHost: " + host_ + "\r\nContent-Length: " + std::to_string(size) + "\r\n";
  for (const auto& [k, v] : headers) head += k + ": " + v + "\r\n";
  head += "\r\n";
  const std::array<net::const_buffer, 2> parts = {net::buffer(head), net::buffer(data, size)};
  net::write(impl_->stream->socket(), parts);
  http::response_parser<http::string_body> parser;
  parser.body_limit(std::uint64_t(1) << 32);
  http::read(*impl_->stream, impl_->buffer, parser);
  auto res = parser.release();
  HttpReply reply;
  reply.status = static_cast<int>(res.result_int());
  reply.body = std::move(res.body());
  if (!res.keep_alive()) disconnect();
  return reply;
}

void HttpClient::send_partial(const std::string& method, const std::string& target, const std::string& body_prefix,
                              std::uint64_t declared_length, const std::map<std::string, std::string>& headers) {
  disconnect();
  impl_->stream.emplace(impl_->ioc);
  tcp::resolver resolver(impl_->ioc);
  impl_->stream->connect(resolver.resolve(host_, std::to_string(port_)));
  ++connections_;
  std::string head = method + " " + target + " HTTP/1.1\r\nHost: " + host_ + "\r\nContent-Length: " +
                     std::to_string(declared_length) + "\r\n";
  for (const auto& [k, v] : headers) head += k + ": " + v + "\r\n";
  head += "\r\n";
  net::write(impl_->stream->socket(), net::buffer(head));
  net::write(impl_->stream->socket(), net::buffer(body_prefix));
}

struct WsClient::Impl {
  net::io_context ioc;
  beast::websocket::stream<tcp::socket> ws{ioc};
  beast::flat_buffer buffer;
};

WsClient::WsClient(const std::string& host, int port, const std::string& token, const std::string& target)
    : impl_(std::make_unique<Impl>()) {
  tcp::resolver resolver(impl_->ioc);
  net::connect(impl_->ws.next_layer(), resolver.resolve(host, std::to_string(port)));
  impl_->ws.set_option(beast::websocket::stream_base::decorator([token](beast::websocket::request_type& req) {
    if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  }));
  impl_->ws.handshake(host + ":" + std::to_string(port), target);
}

WsClient::~WsClient() {
  beast::error_code ec;
  if (!closed_) impl_->ws.close(beast::websocket::close_code::normal, ec);
}

void WsClient::send(const nlohmann::json& message) { impl_->ws.write(net::buffer(message.dump())); }

std::optional<nlohmann::json> WsClient::receive(std::chrono::milliseconds timeout) {
  if (closed_) return std::nullopt;
  // A blocking read with a deadline: a timer cancels the socket's pending read.
  beast::error_code read_ec;
  bool done = false;
  impl_->ws.async_read(impl_->buffer, [&](beast::error_code ec, std::size_t) {
    read_ec = ec;
    done = true;
  });
  net::steady_timer timer(impl_->ioc, timeout);
  bool timed_out = false;
  timer.async_wait([&](beast::error_code ec) {
    if (!ec && !done) {
      timed_out = true;
      impl_->ws.next_layer().cancel();
    }
  });
  impl_->ioc.restart();
  while (!done) impl_->ioc.run_one();
  timer.cancel();
  impl_->ioc.poll();
  if (read_ec) {
    // Closed by the server, or timed out (a cancelled WebSocket read ends the stream too).
    closed_ = true;
    closed_by_server_ = !timed_out;
    return std::nullopt;
  }
  const std::string text = beast::buffers_to_string(impl_->buffer.data());
  impl_->buffer.consume(impl_->buffer.size());
  return nlohmann::json::parse(text);
}

int websocket_upgrade_status(const std::string& host, int port, const std::string& token, const std::string& target) {
  HttpClient client(host, port);
  std::map<std::string, std::string> headers = {{"Connection", "Upgrade"},
                                                {"Upgrade", "websocket"},
                                                {"Sec-WebSocket-Version", "13"},
                                                {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="}};
  if (!token.empty()) headers["Authorization"] = "Bearer " + token;
  return client.request("GET", target, "", headers).status;
}

}  // namespace skinmap::testing
