// The jobs worker pool: N threads claim queued jobs, run the job kind's engine step
// with progress and cancellation, store the outputs as blobs and record the artifacts
// with the success in one transaction. Progress and state changes go to the EventHub.
//
// A job kind is a name, a parameter check and a run function, so a new engine step
// (relocalize against a patient's earlier skin map, when the engine has it) is one
// more register_kind() call in job_kinds.cc.
//
// stop(): running jobs are cancelled and released back to queued (their attempt not
// counted), so a graceful restart re-runs them; a crash is handled by
// JobQueue::recover_interrupted() at the next start.
#pragma once

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/core/progress.h"
#include "server/event_hub.h"
#include "storage/blob_store.h"
#include "storage/job_queue.h"
#include "storage/storage.h"

namespace skinmap::server {

struct JobRun {
  const storage::Job& job;
  const storage::SessionRecord& session;
  nlohmann::json params;
  std::filesystem::path bundle;    // the uploaded bundle (a blob file)
  std::filesystem::path work_dir;  // empty folder of this run, removed afterwards
  Progress& progress;
  storage::BlobStore& blobs;
  int threads = 1;
  // For kinds that look up or record more than artifacts (skin maps, visit transforms).
  storage::Storage* storage = nullptr;
};

struct JobKind {
  std::string name;
  // Empty when the parameters are usable, else which one is wrong and why.
  std::function<std::string(const nlohmann::json& params)> check_params;
  std::function<std::vector<storage::NewArtifact>(JobRun& run)> run;
};

class JobRunner {
 public:
  JobRunner(storage::Storage& storage, storage::JobQueue& queue, storage::BlobStore& blobs,
            std::filesystem::path work_root, EventHub& hub, int workers, int threads_per_job);
  ~JobRunner();

  void register_kind(JobKind kind);
  const JobKind* kind(const std::string& name) const;
  std::vector<std::string> kind_names() const;

  void start();
  void notify();  // a job was queued
  // Cancels the job if one of this runner's workers has it.
  void cancel(storage::Id job_id);
  void stop();
  int running() const { return running_.load(); }

 private:
  void worker_loop();
  void run_one(const storage::Job& job);

  storage::Storage& storage_;
  storage::JobQueue& queue_;
  storage::BlobStore& blobs_;
  std::filesystem::path work_root_;
  EventHub& hub_;
  int workers_;
  int threads_per_job_;
  std::map<std::string, JobKind> kinds_;

  std::atomic<bool> stopping_{false};
  std::atomic<int> running_{0};
  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<storage::Id, std::shared_ptr<CancelToken>> active_;
  std::vector<std::thread> threads_;
};

}  // namespace skinmap::server
