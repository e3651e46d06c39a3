#include "server/http_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <limits>

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/core/log.h"
#include "server/ws_session.h"
#include "storage/api_token.h"
#include "storage/sqlite_db.h"

namespace beast = boost::beast;
namespace net = boost::asio;
namespace fs = std::filesystem;

namespace skinmap::server {
namespace {

std::string content_type_for(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript";
  if (ext == ".css") return "text/css";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

bool has_body(const http::request_parser<http::empty_body>& p) {
  return p.chunked() || (p.content_length() && *p.content_length() > 0);
}

// Up to 4 MiB per socket read: each read takes whatever the kernel holds (loopback
// buffers grow to several MiB) and goes to the file at once, so bytes that reached the
// server are on disk (a killed server resumes from them); Beast's parser reads at most
// 64 KiB per call, which ran at about a sixth of a plain file copy on this machine.
constexpr std::size_t kUploadBuffer = 4u << 20;

}  // namespace

HttpSession::HttpSession(net::ip::tcp::socket&& socket, App& app) : stream_(std::move(socket)), app_(app) {
  ++app_.metrics.http_connections;
  beast::error_code ec;
  const auto endpoint = stream_.socket().remote_endpoint(ec);
  peer_ = ec ? "unknown" : endpoint.address().to_string();
}

HttpSession::~HttpSession() {
  if (upload_fd_ >= 0) ::close(upload_fd_);
  if (release_) release_();
  --app_.metrics.http_connections;
}

void HttpSession::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::read_header, shared_from_this()));
}

void HttpSession::stop() {
  net::post(stream_.get_executor(), [self = shared_from_this()] {
    self->stopping_ = true;
    if (self->idle_) {
      beast::error_code ec;
      self->stream_.socket().shutdown(net::ip::tcp::socket::shutdown_both, ec);
      self->stream_.socket().close(ec);
    }
  });
}

void HttpSession::read_header() {
  if (stopping_) return close();
  header_parser_.emplace();
  header_parser_->header_limit(app_.options.max_header_bytes);
  // Each body parser sets its own limit; boost::none here would trip Beast 1.74, which
  // compares Content-Length against an empty optional.
  header_parser_->body_limit(std::numeric_limits<std::uint64_t>::max());
  string_parser_.reset();
  ctx_ = RequestContext{};
  route_ = nullptr;
  idle_ = true;
  stream_.expires_after(std::chrono::seconds(app_.options.request_timeout_s));
  http::async_read_header(stream_, buffer_, *header_parser_,
                          beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
}

void HttpSession::on_header(beast::error_code ec, std::size_t) {
  idle_ = false;
  if (ec == http::error::end_of_stream || ec == net::error::operation_aborted || ec == beast::error::timeout) {
    return close();
  }
  started_ = std::chrono::steady_clock::now();
  route_label_ = "unmatched";
  if (ec == http::error::header_limit) {
    return write(error_response(http::status::request_header_fields_too_large, "headers_too_large",
                                "request line and headers may hold at most " +
                                    std::to_string(app_.options.max_header_bytes) + " bytes"),
                 true);
  }
  if (ec) {
    return write(error_response(http::status::bad_request, "bad_request", "malformed HTTP request: " + ec.message()),
                 true);
  }
  auto& req = header_parser_->get();
  version_ = req.version();
  keep_alive_ = req.keep_alive();
  ctx_.method = req.method();
  ctx_.headers = static_cast<const http::fields&>(req);
  const std::string target(req.target());
  const std::size_t q = target.find('?');
  ctx_.path = target.substr(0, q);
  if (q != std::string::npos && !parse_query(target.substr(q + 1), ctx_.query)) {
    return write(error_response(http::status::bad_request, "bad_query", "broken percent-escape in the query"), true);
  }

  if (ctx_.path.compare(0, 8, "/api/v1/") != 0 && ctx_.path != "/api/v1") {
    if (auto res = serve_static()) return write(std::move(*res), has_body(*header_parser_));
  }

  const bool upgrade = beast::websocket::is_upgrade(req);
  if (upgrade && ctx_.path == "/api/v1/ws") {
    route_label_ = "/api/v1/ws";
    // A bearer header (programs) or a single-use ticket in the query (browsers, which
    // cannot set headers on a WebSocket); never a long-lived token in the URL.
    const bool by_header = ctx_.headers.find(http::field::authorization) != ctx_.headers.end();
    const auto ticket = ctx_.query.find("ticket");
    std::optional<storage::TokenGrant> grant;
    if (by_header) {
      grant = app_.authenticate(ctx_.headers);
    } else if (ticket != ctx_.query.end()) {
      grant = app_.ws_tickets.redeem(ticket->second);
    }
    if (!grant) {
      StringResponse res = error_response(
          http::status::unauthorized, "unauthorized",
          ticket != ctx_.query.end() && !by_header
              ? "the ticket is unknown, expired or already used; POST /api/v1/ws-tickets for a new one"
              : "a valid bearer token or ?ticket= from POST /api/v1/ws-tickets is required");
      res.set(http::field::www_authenticate, "Bearer");
      return write(std::move(res), true);
    }
    if (!app_.limiter.allow("clinic " + std::to_string(grant->clinic_id) + " " +
                            (by_header ? std::string(ctx_.headers[http::field::authorization]) : "ws-ticket"))) {
      ++app_.metrics.rate_limited;
      return write(error_response(http::status::too_many_requests, "rate_limited", "too many requests"), true);
    }
    app_.metrics.count_request("GET", route_label_, 101, 0);
    stream_.expires_never();
    std::make_shared<WsSession>(stream_.release_socket(), app_, grant->clinic_id)->run(std::move(req));
    return;
  }

  const RouteMatch match = app_.router.match(ctx_.method, ctx_.path, ctx_.ids);
  if (match.route == nullptr) {
    if (match.path_known) {
      return write(error_response(http::status::method_not_allowed, "method_not_allowed",
                                  std::string(req.method_string()) + " is not allowed on " + ctx_.path),
                   has_body(*header_parser_));
    }
    return write(error_response(http::status::not_found, "not_found", "no route " + ctx_.path),
                 has_body(*header_parser_));
  }
  route_ = match.route;
  route_label_ = route_->pattern;
  rate_key_ = "peer " + peer_;
  if (route_->needs_token) {
    const auto grant = app_.authenticate(ctx_.headers);
    if (!grant) {
      StringResponse res = error_response(http::status::unauthorized, "unauthorized", "a valid bearer token is required");
      res.set(http::field::www_authenticate, "Bearer");
      return write(std::move(res), has_body(*header_parser_));
    }
    ctx_.clinic_id = grant->clinic_id;
    ctx_.scopes = grant->scopes;
    rate_key_ = "clinic " + std::to_string(grant->clinic_id) + " " + std::string(ctx_.headers[http::field::authorization]);
    if (std::string(" " + grant->scopes + " ").find(" " + route_->scope + " ") == std::string::npos) {
      return write(error_response(http::status::forbidden, "forbidden", "this token lacks the " + route_->scope + " scope"),
                   has_body(*header_parser_));
    }
  }
  if (!app_.limiter.allow(rate_key_)) {
    ++app_.metrics.rate_limited;
    StringResponse res = error_response(http::status::too_many_requests, "rate_limited", "too many requests; slow down");
    res.set(http::field::retry_after, "1");
    return write(std::move(res), has_body(*header_parser_));
  }
  // Beast checks Content-Length against the limit in force while the headers are
  // parsed, so the per-route limit is checked here.
  if (route_->body == BodyKind::kJson && header_parser_->content_length() &&
      *header_parser_->content_length() > app_.options.max_json_bytes) {
    return write(error_response(http::status::payload_too_large, "too_large",
                                "a request body may hold at most " + std::to_string(app_.options.max_json_bytes) +
                                    " bytes"),
                 true);
  }
  if (route_->body == BodyKind::kUploadFile) {
    UploadTarget upload;
    try {
      upload = route_->prepare(ctx_);
    } catch (const std::exception& e) {
      log(LogLevel::kError, "http.prepare_failed", {{"route", route_label_}, {"error", e.what()}});
      return write(error_response(http::status::internal_server_error, "internal", "the server failed"), true);
    }
    if (upload.refusal) return write(std::move(*upload.refusal), has_body(*header_parser_));
    release_ = std::move(upload.release);
    if (header_parser_->chunked() || !header_parser_->content_length()) {
      return write(error_response(http::status::length_required, "length_required",
                                  "a chunk needs Content-Length (chunked transfer encoding is not accepted)"),
                   true);
    }
    if (!upload.file.empty()) {
      ctx_.body_file = upload.file;
      return read_upload_body(upload.file, fs::file_size(upload.file), *header_parser_->content_length());
    }
  }
  read_json_body();
}

void HttpSession::read_json_body() {
  string_parser_.emplace(std::move(*header_parser_));
  string_parser_->body_limit(route_ != nullptr && route_->body == BodyKind::kUploadFile ? 0 : app_.options.max_json_bytes);
  stream_.expires_after(std::chrono::seconds(app_.options.request_timeout_s));
  http::async_read(stream_, buffer_, *string_parser_, beast::bind_front_handler(&HttpSession::on_body, shared_from_this()));
}

// The chunk's length was checked against max_chunk_bytes and the declared size by the
// route's prepare step; here exactly Content-Length bytes go to the file at `offset`.
void HttpSession::read_upload_body(const fs::path& file, std::uint64_t offset, std::uint64_t length) {
  upload_fd_ = ::open(file.c_str(), O_WRONLY | O_CLOEXEC);
  if (upload_fd_ < 0 || ::lseek(upload_fd_, static_cast<off_t>(offset), SEEK_SET) < 0) {
    return end_upload(false, true);
  }
  ctx_.body_bytes = 0;
  upload_left_ = length;
  if (!upload_buffer_) upload_buffer_ = std::make_unique<char[]>(kUploadBuffer);
  // Body bytes that arrived together with the headers.
  const std::size_t early = static_cast<std::size_t>(std::min<std::uint64_t>({buffer_.size(), upload_left_, kUploadBuffer}));
  upload_fill_ = net::buffer_copy(net::buffer(upload_buffer_.get(), early), buffer_.data());
  buffer_.consume(upload_fill_);
  upload_left_ -= upload_fill_;
  stream_.expires_after(std::chrono::seconds(app_.options.upload_timeout_s));  // for the whole chunk
  read_upload_more();
}

void HttpSession::read_upload_more() {
  if (!flush_upload()) return end_upload(false, true);
  if (upload_left_ == 0) return end_upload(true);
  const std::size_t room = static_cast<std::size_t>(std::min<std::uint64_t>(kUploadBuffer, upload_left_));
  stream_.async_read_some(net::buffer(upload_buffer_.get(), room),
                          [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                            self->upload_fill_ += n;
                            self->upload_left_ -= n;
                            if (ec) {
                              // The client went away mid-chunk: what arrived is kept, and
                              // GET /uploads/{id} tells where to resume.
                              const bool written = self->flush_upload();
                              return self->end_upload(false, !written);
                            }
                            self->read_upload_more();
                          });
}

bool HttpSession::flush_upload() {
  std::size_t done = 0;
  while (done < upload_fill_) {
    const ssize_t n = ::write(upload_fd_, upload_buffer_.get() + done, upload_fill_ - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      log(LogLevel::kError, "http.upload_write_failed", {{"file", ctx_.body_file.string()}, {"error", std::strerror(errno)}});
      upload_fill_ = 0;
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  ctx_.body_bytes += done;
  upload_fill_ = 0;
  return true;
}

void HttpSession::end_upload(bool complete, bool disk_failed) {
  if (upload_fd_ >= 0) ::close(upload_fd_);
  upload_fd_ = -1;
  if (disk_failed) {
    return write(error_response(http::status::internal_server_error, "internal", "the server could not store the chunk"),
                 true);
  }
  if (!complete) {
    if (ctx_.body_bytes > 0) app_.metrics.upload_bytes += ctx_.body_bytes;
    return close();
  }
  dispatch_handler();
}

void HttpSession::on_body(beast::error_code ec, std::size_t) {
  if (ec == http::error::body_limit) {
    return write(error_response(http::status::payload_too_large, "too_large", "the request body is too large"), true);
  }
  if (ec) return close();
  if (string_parser_) ctx_.body = std::move(string_parser_->get().body());
  dispatch_handler();
}

void HttpSession::dispatch_handler() {
  if (!route_->blocking) return write(invoke());
  net::post(app_.blocking, [self = shared_from_this()] {
    auto response = std::make_shared<Response>(self->invoke());
    net::post(self->stream_.get_executor(), [self, response] { self->write(std::move(*response)); });
  });
}

Response HttpSession::invoke() {
  Response response = [this]() -> Response {
    try {
      return route_->handler(ctx_);
    } catch (const BadRequest& e) {
      return error_response(e.status, e.code, e.message);
    } catch (const storage::StorageError& e) {
      if (e.code() == storage::StorageError::Code::kNotFound) {
        return error_response(http::status::not_found, "not_found", e.what());
      }
      if (e.code() == storage::StorageError::Code::kConflict) {
        return error_response(http::status::conflict, "conflict", e.what());
      }
      log(LogLevel::kError, "http.storage_error", {{"route", route_label_}, {"error", e.what()}});
      return error_response(http::status::internal_server_error, "internal", "the server's storage failed");
    } catch (const std::exception& e) {
      log(LogLevel::kError, "http.handler_failed", {{"route", route_label_}, {"error", e.what()}});
      return error_response(http::status::internal_server_error, "internal", "the server failed");
    }
  }();
  if (release_) {
    release_();
    release_ = nullptr;
  }
  return response;
}

std::optional<Response> HttpSession::serve_static() {
  if (app_.options.web_dir.empty()) return std::nullopt;
  std::error_code ec;
  if (!fs::is_regular_file(app_.options.web_dir / "index.html", ec)) return std::nullopt;
  route_label_ = "static";
  if (ctx_.method != http::verb::get) {
    return error_response(http::status::method_not_allowed, "method_not_allowed", "static files are GET only");
  }
  std::string relative;
  if (!percent_decode(ctx_.path.substr(1), relative)) relative = "..";
  if (relative.empty() || relative.back() == '/') relative += "index.html";
  const fs::path full = app_.options.web_dir / relative;
  if (!unsafe_relative_path_reason(relative).empty() || !resolves_inside(app_.options.web_dir, full) ||
      !fs::is_regular_file(full, ec)) {
    return error_response(http::status::not_found, "not_found", "no file " + ctx_.path);
  }
  FileResponse res{http::status::ok, version_};
  beast::error_code bec;
  res.body().file.open(full.c_str(), beast::file_mode::scan, bec);
  if (bec) return error_response(http::status::not_found, "not_found", "no file " + ctx_.path);
  res.body().length = res.body().file.size(bec);
  res.set(http::field::content_type, content_type_for(full));
  res.prepare_payload();
  return Response(std::move(res));
}

void HttpSession::write(Response response, bool close_after) {
  const bool close = close_after || !keep_alive_ || stopping_ || app_.shutting_down;
  std::visit(
      [&](auto& r) {
        r.version(version_);
        r.keep_alive(!close);
        r.set(http::field::server, "skinmap/0.1.0");
      },
      response);
  app_.metrics.count_request(std::string(http::to_string(ctx_.method)), route_label_, status_code(response),
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  pending_ = std::make_shared<Response>(std::move(response));
  stream_.expires_after(std::chrono::seconds(app_.options.upload_timeout_s));
  std::visit(
      [&](auto& r) {
        http::async_write(stream_, r, beast::bind_front_handler(&HttpSession::on_write, shared_from_this(), close));
      },
      *pending_);
}

void HttpSession::on_write(bool close_after, beast::error_code ec, std::size_t) {
  pending_.reset();
  if (release_) {
    release_();
    release_ = nullptr;
  }
  if (ec || close_after) return close();
  read_header();
}

void HttpSession::close() {
  beast::error_code ec;
  stream_.socket().shutdown(net::ip::tcp::socket::shutdown_send, ec);
  drain();
}

// A lingering close: after refusing a request whose body is still arriving, read and
// drop what the client sends (bounded in time and bytes) until it closes, so the
// kernel does not answer the unread bytes with a reset that would hide our response.
void HttpSession::drain() {
  if (!drain_buffer_) drain_buffer_ = std::make_unique<std::array<char, 65536>>();
  stream_.expires_after(std::chrono::seconds(2));
  stream_.async_read_some(net::buffer(*drain_buffer_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->drained_ += n;
    if (ec || self->drained_ > (64u << 20)) {
      beast::error_code ignored;
      self->stream_.socket().close(ignored);
      return;
    }
    self->drain();
  });
}

}  // namespace skinmap::server
