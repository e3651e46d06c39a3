// One WebSocket client (GET /api/v1/ws with a bearer token). It subscribes to jobs of
// its own clinic and receives their progress and state changes (api/websocket.md).
// All socket work runs on the connection's strand; deliver() may be called from any thread.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <deque>
#include <memory>
#include <set>

#include "server/app.h"

namespace skinmap::server {

class WsSession : public Subscriber, public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(boost::asio::ip::tcp::socket&& socket, App& app, storage::Id clinic_id);
  ~WsSession() override;

  void run(http::request<http::empty_body> upgrade);
  void deliver(std::shared_ptr<const std::string> message) override;
  void close_for_shutdown() override;

 private:
  void on_accept(boost::beast::error_code ec);
  void read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void handle(const std::string& text);
  void send_json(const nlohmann::json& message);
  void enqueue(std::shared_ptr<const std::string> message);
  void write_next();
  void on_write(boost::beast::error_code ec, std::size_t bytes);

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  App& app_;
  storage::Id clinic_id_;
  http::request<http::empty_body> upgrade_;
  boost::beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  std::set<storage::Id> subscribed_;
  bool accepted_ = false;
  bool closing_ = false;
  bool close_pending_ = false;
};

}  // namespace skinmap::server
