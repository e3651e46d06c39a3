#include "server/ws_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core/buffers_to_string.hpp>

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;

namespace skinmap::server {
namespace {

constexpr std::size_t kMaxQueued = 1024;         // a client this far behind is dropped
constexpr std::size_t kMaxSubscriptions = 1000;  // per connection

}  // namespace

WsSession::WsSession(net::ip::tcp::socket&& socket, App& app, storage::Id clinic_id)
    : ws_(std::move(socket)), app_(app), clinic_id_(clinic_id) {}

WsSession::~WsSession() {
  if (accepted_) --app_.metrics.websocket_connections;
  app_.hub.remove(this);
}

void WsSession::run(http::request<http::empty_body> upgrade) {
  upgrade_ = std::move(upgrade);
  beast::get_lowest_layer(ws_).expires_never();
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.read_message_max(64 * 1024);
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(http::field::server, "skinmap/0.1.0"); }));
  ws_.async_accept(upgrade_, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
}

void WsSession::on_accept(beast::error_code ec) {
  if (ec) return;
  accepted_ = true;
  ++app_.metrics.websocket_connections;
  app_.hub.track(shared_from_this());
  send_json({{"type", "hello"}, {"clinic_id", clinic_id_}});
  read();
}

void WsSession::read() {
  ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
}

void WsSession::on_read(beast::error_code ec, std::size_t bytes) {
  if (ec) {
    app_.hub.remove(this);
    return;
  }
  const std::string text = beast::buffers_to_string(buffer_.data());
  buffer_.consume(bytes);
  handle(text);
  if (!closing_) read();
}

void WsSession::handle(const std::string& text) {
  const nlohmann::json msg = nlohmann::json::parse(text, nullptr, false);
  if (msg.is_discarded() || !msg.is_object() || !msg.contains("type") || !msg["type"].is_string()) {
    send_json({{"type", "error"}, {"message", "messages are JSON objects with a string \"type\""}});
    return;
  }
  const std::string type = msg["type"];
  if (type == "ping") {
    send_json({{"type", "pong"}});
    return;
  }
  if (type != "subscribe" && type != "unsubscribe") {
    send_json({{"type", "error"}, {"message", "unknown message type " + type + " (subscribe, unsubscribe, ping)"}});
    return;
  }
  if (!msg.contains("job_id") || !msg["job_id"].is_number_integer()) {
    send_json({{"type", "error"}, {"message", type + " needs an integer job_id"}});
    return;
  }
  const storage::Id job_id = msg["job_id"];
  if (type == "unsubscribe") {
    app_.hub.unsubscribe(job_id, this);
    subscribed_.erase(job_id);
    send_json({{"type", "unsubscribed"}, {"job_id", job_id}});
    return;
  }
  const auto job = app_.store.jobs->get(clinic_id_, job_id);
  if (!job) {
    send_json({{"type", "error"}, {"job_id", job_id}, {"message", "no job " + std::to_string(job_id)}});
    return;
  }
  if (subscribed_.size() >= kMaxSubscriptions) {
    send_json({{"type", "error"}, {"message", "at most 1000 subscriptions per connection"}});
    return;
  }
  subscribed_.insert(job_id);
  app_.hub.subscribe(job_id, shared_from_this());
  // The current state comes with the confirmation, so a client never misses where the job is.
  send_json({{"type", "subscribed"}, {"job", job_to_json(*job)}});
}

void WsSession::send_json(const nlohmann::json& message) {
  enqueue(std::make_shared<const std::string>(message.dump()));
}

void WsSession::deliver(std::shared_ptr<const std::string> message) {
  net::post(ws_.get_executor(), [self = shared_from_this(), message = std::move(message)]() mutable {
    self->enqueue(std::move(message));
  });
}

void WsSession::enqueue(std::shared_ptr<const std::string> message) {
  if (closing_) return;
  if (queue_.size() >= kMaxQueued) {
    closing_ = true;
    beast::get_lowest_layer(ws_).socket().close();
    return;
  }
  queue_.push_back(std::move(message));
  if (queue_.size() == 1) write_next();
}

void WsSession::write_next() {
  ws_.text(true);
  ws_.async_write(net::buffer(*queue_.front()), beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
}

void WsSession::on_write(beast::error_code ec, std::size_t) {
  if (ec) return;
  ++app_.metrics.websocket_messages;
  queue_.pop_front();
  if (!queue_.empty()) {
    write_next();
  } else if (close_pending_) {
    close_pending_ = false;
    ws_.async_close(websocket::close_code::going_away, [self = shared_from_this()](beast::error_code) {});
  }
}

void WsSession::close_for_shutdown() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->closing_ || !self->accepted_) return;
    self->closing_ = true;
    if (self->queue_.empty()) {
      self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code) {});
    } else {
      self->close_pending_ = true;
    }
  });
}

}  // namespace skinmap::server
