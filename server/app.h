// Everything a request can reach, built once per server: the stores, the route table,
// the job runner, the event hub, limits and metrics. Handlers are registered by the
// routes_*.cc files.
#pragma once

#include <boost/asio/thread_pool.hpp>

#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>

#include "server/event_hub.h"
#include "server/job_runner.h"
#include "server/metrics.h"
#include "server/rate_limiter.h"
#include "server/router.h"
#include "server/server_options.h"
#include "server/ws_tickets.h"
#include "storage/embedded_store.h"

namespace skinmap {
struct Volume8;
}

namespace skinmap::server {

class App {
 public:
  App(ServerOptions options, storage::EmbeddedStore store);
  ~App();

  // The grant of a valid "Authorization: Bearer TOKEN" header.
  std::optional<storage::TokenGrant> authenticate(const http::fields& headers);

  // One PUT at a time per upload: true when this call took the upload.
  bool lock_upload(storage::Id upload_id);
  void unlock_upload(storage::Id upload_id);
  std::filesystem::path upload_part_path(storage::Id upload_id) const;

  // The last volumes read for reslicing, by blob hash (a small LRU).
  std::shared_ptr<const Volume8> volume(const std::string& blob_hash);

  ServerOptions options;
  storage::EmbeddedStore store;
  Metrics metrics;
  RateLimiter limiter;
  EventHub hub;
  WsTickets ws_tickets;
  Router router;
  std::unique_ptr<JobRunner> jobs;
  boost::asio::thread_pool blocking;
  std::atomic<bool> shutting_down{false};

 private:
  std::mutex mutex_;
  std::set<storage::Id> uploads_busy_;
  std::vector<std::pair<std::string, std::shared_ptr<const Volume8>>> volumes_;
};

void add_record_routes(App& app);
void add_upload_routes(App& app);
void add_job_routes(App& app);
void add_artifact_routes(App& app);
void add_cross_visit_routes(App& app);
void add_realignment_routes(App& app);

// Shared by the routes_*.cc files.
nlohmann::json patient_to_json(const storage::Patient& p);
nlohmann::json visit_to_json(const storage::Visit& v);
nlohmann::json session_to_json(const storage::SessionRecord& s);
nlohmann::json upload_to_json(const storage::Upload& u, std::uint64_t offset);
nlohmann::json artifact_to_json(const storage::Artifact& a);
nlohmann::json visit_transform_to_json(const storage::VisitTransform& t);
StringResponse not_found(const std::string& what, storage::Id id);

}  // namespace skinmap::server
