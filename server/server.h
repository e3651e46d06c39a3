// `skinmap serve`: the platform on one port. Opens (and migrates) the store, re-queues
// jobs a killed process left running, listens, and runs the I/O threads, the blocking
// pool and the job workers until stop() or SIGTERM/SIGINT.
//
// Graceful stop: no new connections; running jobs are cancelled and re-queued;
// WebSocket clients get a close frame (going away); idle HTTP connections close and
// busy ones close after their response; then the threads end.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/app.h"

namespace skinmap::server {

class HttpSession;

class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();

  const std::vector<storage::Migration>& applied_migrations() const { return app_->store.applied_migrations(); }
  std::size_t requeued_jobs() const { return requeued_; }
  const Router& router() const { return app_->router; }

  // Binds and starts every thread; returns the base URL ("http://127.0.0.1:8080/").
  std::string start();
  // Blocks until SIGTERM or SIGINT, then stops gracefully.
  void run_until_signal();
  void stop();

 private:
  void accept();
  void forget_finished_sessions();

  std::unique_ptr<App> app_;
  std::size_t requeued_ = 0;
  boost::asio::io_context ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::vector<std::thread> threads_;
  std::mutex sessions_mutex_;
  std::vector<std::weak_ptr<HttpSession>> sessions_;
  std::once_flag stop_once_;
  bool started_ = false;
  int lock_fd_ = -1;
};

}  // namespace skinmap::server
