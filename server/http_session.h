// One HTTP/1.1 connection: reads a request's headers first, routes and authenticates
// it, then reads the body - into memory for JSON routes (bounded), straight into the
// upload's file for upload chunks (Content-Length only, read in large pieces) - and
// answers; keep-alive loops. A WebSocket upgrade
// of /api/v1/ws hands the socket to a WsSession.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http.hpp>

#include <array>
#include <chrono>
#include <memory>
#include <optional>

#include "server/app.h"

namespace skinmap::server {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(boost::asio::ip::tcp::socket&& socket, App& app);
  ~HttpSession();

  void run();
  // Graceful stop: an idle connection closes now, a busy one after its response.
  void stop();

 private:
  void read_header();
  void on_header(boost::beast::error_code ec, std::size_t);
  void read_json_body();
  void read_upload_body(const std::filesystem::path& file, std::uint64_t offset, std::uint64_t length);
  void read_upload_more();
  bool flush_upload();
  void end_upload(bool complete, bool disk_failed = false);
  void on_body(boost::beast::error_code ec, std::size_t);
  void dispatch_handler();
  Response invoke();
  void finish_request();
  void write(Response response, bool close_after = false);
  void on_write(bool close, boost::beast::error_code ec, std::size_t);
  void close();
  void drain();
  std::optional<Response> serve_static();

  boost::beast::tcp_stream stream_;
  App& app_;
  boost::beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> header_parser_;
  std::optional<http::request_parser<http::string_body>> string_parser_;
  // Upload chunks bypass Beast's body parser, which reads at most 64 KiB per call: each
  // socket read (up to 4 MiB) goes straight to the file.
  int upload_fd_ = -1;
  std::uint64_t upload_left_ = 0;
  std::size_t upload_fill_ = 0;
  std::unique_ptr<char[]> upload_buffer_;
  std::shared_ptr<Response> pending_;
  RequestContext ctx_;
  const Route* route_ = nullptr;
  std::function<void()> release_;
  std::string route_label_;
  std::string rate_key_;
  std::string peer_;
  unsigned version_ = 11;
  bool keep_alive_ = true;
  bool idle_ = false;
  bool stopping_ = false;
  std::chrono::steady_clock::time_point started_;
  std::unique_ptr<std::array<char, 65536>> drain_buffer_;
  std::uint64_t drained_ = 0;
};

}  // namespace skinmap::server
