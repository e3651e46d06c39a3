// Fan-out of job events to WebSocket subscribers. A subscriber names the jobs it wants;
// publish() hands every one of them the same immutable message. Thread-safe.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "storage/records.h"

namespace skinmap::server {

class Subscriber {
 public:
  virtual ~Subscriber() = default;
  virtual void deliver(std::shared_ptr<const std::string> message) = 0;
  virtual void close_for_shutdown() = 0;
};

class EventHub {
 public:
  void subscribe(storage::Id job_id, const std::shared_ptr<Subscriber>& s);
  void unsubscribe(storage::Id job_id, const Subscriber* s);
  void remove(const Subscriber* s);
  void publish(storage::Id job_id, const nlohmann::json& message);
  std::size_t subscriptions() const;

  // Every live subscriber, so shutdown can close them.
  void track(const std::shared_ptr<Subscriber>& s);
  void close_all();

 private:
  mutable std::mutex mutex_;
  std::map<storage::Id, std::vector<std::weak_ptr<Subscriber>>> by_job_;
  std::vector<std::weak_ptr<Subscriber>> all_;
};

// The JSON of a job as the REST routes and the WebSocket messages show it.
nlohmann::json job_to_json(const storage::Job& job);

}  // namespace skinmap::server
