#include "server/server.h"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/strand.hpp>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>

#include "engine/core/error.h"
#include "engine/core/log.h"
#include "server/http_session.h"

#include <nlohmann/json.hpp>

namespace net = boost::asio;
namespace fs = std::filesystem;
using tcp = net::ip::tcp;

namespace skinmap::server {
namespace {

void clear_folder(const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
}

}  // namespace

Server::Server(ServerOptions options) : acceptor_(ioc_) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "serve", "options", bad);
  }
  // One server per data folder: start-up clears scratch and re-queues running jobs,
  // which would break a second process working on the same folder. The kernel drops
  // the lock when the process dies, so a SIGKILL never leaves it stale.
  fs::create_directories(options.data_dir);
  const fs::path lock_path = options.data_dir / "serve.lock";
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0 || ::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    if (lock_fd_ >= 0) ::close(lock_fd_);
    lock_fd_ = -1;
    throw Error(ErrorKind::kIo, "serve", lock_path.string(),
                "another skinmap serve is using this data folder (or it cannot be locked)");
  }
  storage::EmbeddedStore store = storage::open_embedded_store(options.data_dir);
  // Leftovers of a killed process: extraction scratch and job work folders go; partial
  // uploads stay (they are resumable) and running jobs go back to the queue.
  clear_folder(options.data_dir / "scratch");
  clear_folder(options.data_dir / "work");
  requeued_ = store.jobs->recover_interrupted(options.max_job_attempts);
  // An upload accepted just before a crash may still lack the job it asked for.
  for (const storage::AwaitingJob& a : store.storage->sessions_awaiting_job()) {
    const storage::Job job = store.jobs->enqueue(a.clinic_id, a.session_id, a.kind, "{}");
    log(LogLevel::kWarning, "serve.queued_missing_job",
        {{"session_id", a.session_id}, {"job_id", job.id}, {"kind", a.kind}});
  }
  app_ = std::make_unique<App>(std::move(options), std::move(store));
}

Server::~Server() {
  stop();
  app_.reset();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::string Server::start() {
  const ServerOptions& o = app_->options;
  const tcp::endpoint endpoint(net::ip::make_address(o.host), static_cast<unsigned short>(o.port));
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(net::socket_base::max_listen_connections);
  const unsigned short port = acceptor_.local_endpoint().port();
  app_->jobs->start();
  accept();
  const int threads = o.io_threads > 0 ? o.io_threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { ioc_.run(); });
  started_ = true;
  const std::string host = o.host.find(':') != std::string::npos ? "[" + o.host + "]" : o.host;
  return "http://" + host + ":" + std::to_string(port) + "/";
}

void Server::accept() {
  acceptor_.async_accept(net::make_strand(ioc_), [this](boost::beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
      log(LogLevel::kWarning, "http.accept_failed", {{"error", ec.message()}});
    } else {
      auto session = std::make_shared<HttpSession>(std::move(socket), *app_);
      {
        std::lock_guard lock(sessions_mutex_);
        forget_finished_sessions();
        sessions_.push_back(session);
      }
      session->run();
    }
    if (!app_->shutting_down) accept();
  });
}

void Server::forget_finished_sessions() {
  sessions_.erase(std::remove_if(sessions_.begin(), sessions_.end(), [](const auto& w) { return w.expired(); }),
                  sessions_.end());
}

void Server::run_until_signal() {
  net::io_context signals_ioc;
  net::signal_set signals(signals_ioc, SIGINT, SIGTERM);
  signals.async_wait([](boost::beast::error_code, int) {});
  signals_ioc.run();
  stop();
}

void Server::stop() {
  std::call_once(stop_once_, [this] {
    if (!started_) return;
    app_->shutting_down = true;
    net::post(acceptor_.get_executor(), [this] {
      boost::beast::error_code ec;
      acceptor_.close(ec);
    });
    app_->jobs->stop();
    app_->hub.close_all();
    {
      std::lock_guard lock(sessions_mutex_);
      for (auto& w : sessions_) {
        if (auto s = w.lock()) s->stop();
      }
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while ((app_->metrics.http_connections > 0 || app_->metrics.websocket_connections > 0) &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ioc_.stop();
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  });
}

}  // namespace skinmap::server
