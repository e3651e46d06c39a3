// A small blocking HTTP/1.1 and WebSocket client on Beast, for tests that talk to a
// real `skinmap serve` process over loopback.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace skinmap::testing {

struct HttpReply {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;

  nlohmann::json json() const { return nlohmann::json::parse(body); }
  std::string header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? "" : it->second;
  }
};

// One keep-alive connection; reconnects when the server closed it.
class HttpClient {
 public:
  HttpClient(std::string host, int port);
  ~HttpClient();

  HttpReply request(const std::string& method, const std::string& target, const std::string& body = "",
                    const std::map<std::string, std::string>& headers = {});
  // The same request with a body given as bytes in place, written straight to the socket
  // (no copies: for benchmarks of large uploads).
  HttpReply request_bytes(const std::string& method, const std::string& target, const char* data, std::size_t size,
                          const std::map<std::string, std::string>& headers = {});
  // Sends only the first `send_bytes` of a request whose Content-Length says `declared`
  // bytes, then returns without reading a reply (the connection stays half-sent).
  void send_partial(const std::string& method, const std::string& target, const std::string& body_prefix,
                    std::uint64_t declared_length, const std::map<std::string, std::string>& headers);
  void disconnect();
  int connections_opened() const { return connections_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string host_;
  int port_;
  int connections_ = 0;
};

class WsClient {
 public:
  // Connects to ws://host:port + target with the token (none when empty); throws on refusal.
  WsClient(const std::string& host, int port, const std::string& token, const std::string& target = "/api/v1/ws");
  ~WsClient();

  void send(const nlohmann::json& message);
  // The next message, or nullopt when `timeout` passes or the server closed the socket.
  std::optional<nlohmann::json> receive(std::chrono::milliseconds timeout);
  // After receive() returned nullopt: true when the server closed, false on a time-out.
  bool closed_by_server() const { return closed_by_server_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool closed_ = false;
  bool closed_by_server_ = false;
};

// The status of a WebSocket upgrade attempt (101 when accepted).
int websocket_upgrade_status(const std::string& host, int port, const std::string& token,
                             const std::string& target = "/api/v1/ws");

}  // namespace skinmap::testing
