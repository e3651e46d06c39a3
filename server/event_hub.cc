#include "server/event_hub.h"

#include <algorithm>

namespace skinmap::server {

void EventHub::subscribe(storage::Id job_id, const std::shared_ptr<Subscriber>& s) {
  std::lock_guard lock(mutex_);
  auto& list = by_job_[job_id];
  for (const auto& w : list) {
    if (w.lock().get() == s.get()) return;
  }
  list.push_back(s);
}

void EventHub::unsubscribe(storage::Id job_id, const Subscriber* s) {
  std::lock_guard lock(mutex_);
  auto it = by_job_.find(job_id);
  if (it == by_job_.end()) return;
  auto& list = it->second;
  list.erase(std::remove_if(list.begin(), list.end(),
                            [s](const std::weak_ptr<Subscriber>& w) {
                              auto p = w.lock();
                              return !p || p.get() == s;
                            }),
             list.end());
  if (list.empty()) by_job_.erase(it);
}

void EventHub::remove(const Subscriber* s) {
  std::lock_guard lock(mutex_);
  for (auto it = by_job_.begin(); it != by_job_.end();) {
    auto& list = it->second;
    list.erase(std::remove_if(list.begin(), list.end(),
                              [s](const std::weak_ptr<Subscriber>& w) {
                                auto p = w.lock();
                                return !p || p.get() == s;
                              }),
               list.end());
    it = list.empty() ? by_job_.erase(it) : std::next(it);
  }
  all_.erase(std::remove_if(all_.begin(), all_.end(),
                            [s](const std::weak_ptr<Subscriber>& w) {
                              auto p = w.lock();
                              return !p || p.get() == s;
                            }),
             all_.end());
}

void EventHub::publish(storage::Id job_id, const nlohmann::json& message) {
  std::vector<std::shared_ptr<Subscriber>> targets;
  {
    std::lock_guard lock(mutex_);
    auto it = by_job_.find(job_id);
    if (it == by_job_.end()) return;
    for (const auto& w : it->second) {
      if (auto p = w.lock()) targets.push_back(std::move(p));
    }
  }
  auto text = std::make_shared<const std::string>(message.dump());
  for (auto& t : targets) t->deliver(text);
}

std::size_t EventHub::subscriptions() const {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  for (const auto& [id, list] : by_job_) n += list.size();
  return n;
}

void EventHub::track(const std::shared_ptr<Subscriber>& s) {
  std::lock_guard lock(mutex_);
  all_.push_back(s);
}

void EventHub::close_all() {
  std::vector<std::shared_ptr<Subscriber>> targets;
  {
    std::lock_guard lock(mutex_);
    for (const auto& w : all_) {
      if (auto p = w.lock()) targets.push_back(std::move(p));
    }
  }
  for (auto& t : targets) t->close_for_shutdown();
}

nlohmann::json job_to_json(const storage::Job& job) {
  nlohmann::json params = nlohmann::json::parse(job.params_json, nullptr, false);
  if (params.is_discarded()) params = nlohmann::json::object();
  nlohmann::json j = {{"id", job.id},
                      {"session_id", job.session_id},
                      {"kind", job.kind},
                      {"params", params},
                      {"state", job.state},
                      {"progress", {{"stage", job.progress_stage}, {"done", job.progress_done}, {"total", job.progress_total}}},
                      {"attempts", job.attempts},
                      {"cancel_requested", job.cancel_requested},
                      {"error", job.error ? nlohmann::json(*job.error) : nlohmann::json(nullptr)},
                      {"created_at", job.created_at},
                      {"started_at", job.started_at ? nlohmann::json(*job.started_at) : nlohmann::json(nullptr)},
                      {"finished_at", job.finished_at ? nlohmann::json(*job.finished_at) : nlohmann::json(nullptr)},
                      {"updated_at", job.updated_at}};
  return j;
}

}  // namespace skinmap::server
