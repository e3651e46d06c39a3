#include "server/job_runner.h"

#include <chrono>

#include "engine/core/error.h"
#include "engine/core/log.h"

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace skinmap::server {
namespace {

// Forwards engine progress to the queue and the hub, at most every 200 ms per job
// (and at every stage change), and polls the queue's cancel flag at the same pace so a
// cancel issued on another node reaches this worker too.
class JobProgressSink : public ProgressSink {
 public:
  JobProgressSink(storage::JobQueue& queue, EventHub& hub, storage::Id job_id, CancelToken& cancel)
      : queue_(queue), hub_(hub), job_id_(job_id), cancel_(cancel) {}

  void on_progress(const ProgressUpdate& u) override { forward(u, false); }
  void on_stage_end(const ProgressUpdate& u) override { forward(u, true); }

 private:
  void forward(const ProgressUpdate& u, bool force) {
    const auto now = std::chrono::steady_clock::now();
    if (!force && u.stage == last_stage_ && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    last_stage_ = u.stage;
    queue_.report_progress(job_id_, u.stage, u.done, u.total);
    if (auto job = queue_.get_for_worker(job_id_)) {
      if (job->cancel_requested) cancel_.request_cancel();
      hub_.publish(job_id_, {{"type", "job.progress"}, {"job", job_to_json(*job)}});
    }
  }

  storage::JobQueue& queue_;
  EventHub& hub_;
  storage::Id job_id_;
  CancelToken& cancel_;
  std::chrono::steady_clock::time_point last_{};
  std::string last_stage_;
};

}  // namespace

JobRunner::JobRunner(storage::Storage& storage, storage::JobQueue& queue, storage::BlobStore& blobs,
                     fs::path work_root, EventHub& hub, int workers, int threads_per_job)
    : storage_(storage),
      queue_(queue),
      blobs_(blobs),
      work_root_(std::move(work_root)),
      hub_(hub),
      workers_(workers),
      threads_per_job_(threads_per_job) {}

JobRunner::~JobRunner() { stop(); }

void JobRunner::register_kind(JobKind kind) { kinds_[kind.name] = std::move(kind); }

const JobKind* JobRunner::kind(const std::string& name) const {
  auto it = kinds_.find(name);
  return it == kinds_.end() ? nullptr : &it->second;
}

std::vector<std::string> JobRunner::kind_names() const {
  std::vector<std::string> names;
  for (const auto& [name, k] : kinds_) names.push_back(name);
  return names;
}

void JobRunner::start() {
  fs::create_directories(work_root_);
  for (int i = 0; i < workers_; ++i) threads_.emplace_back([this] { worker_loop(); });
}

void JobRunner::notify() { wake_.notify_all(); }

void JobRunner::cancel(storage::Id job_id) {
  std::lock_guard lock(mutex_);
  if (auto it = active_.find(job_id); it != active_.end()) it->second->request_cancel();
}

void JobRunner::stop() {
  if (stopping_.exchange(true)) {
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
    return;
  }
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, token] : active_) token->request_cancel();
  }
  wake_.notify_all();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void JobRunner::worker_loop() {
  while (!stopping_) {
    std::optional<storage::Job> job;
    try {
      job = queue_.claim_next();
    } catch (const std::exception& e) {
      log(LogLevel::kError, "jobs.claim_failed", {{"error", e.what()}});
    }
    if (!job) {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(500), [this] { return stopping_.load(); });
      continue;
    }
    run_one(*job);
  }
}

void JobRunner::run_one(const storage::Job& job) {
  auto token = std::make_shared<CancelToken>();
  {
    std::lock_guard lock(mutex_);
    active_[job.id] = token;
    if (stopping_) token->request_cancel();
  }
  ++running_;
  hub_.publish(job.id, {{"type", "job.state"}, {"job", job_to_json(job)}});
  const fs::path work_dir = work_root_ / ("job-" + std::to_string(job.id));
  std::error_code ec;
  fs::remove_all(work_dir, ec);  // a run killed earlier may have left files
  try {
    const JobKind* k = kind(job.kind);
    if (k == nullptr) throw Error(ErrorKind::kInvalidArgument, "run job", job.kind, "this server has no such job kind");
    const std::optional<storage::SessionRecord> session = storage_.get_session(job.clinic_id, job.session_id);
    if (!session) throw Error(ErrorKind::kInvalidData, "run job", "session", "the job's session no longer exists");
    fs::create_directories(work_dir);
    JobProgressSink sink(queue_, hub_, job.id, *token);
    Progress progress(&sink, token.get());
    JobRun run{job,     *session, nlohmann::json::parse(job.params_json), blobs_.path_of(session->bundle_hash),
               work_dir, progress, blobs_,                                 threads_per_job_, &storage_};
    const std::vector<storage::NewArtifact> artifacts = k->run(run);
    progress.check_cancelled();
    queue_.succeed(job.id, artifacts);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::kCancelled && stopping_) {
      queue_.release(job.id);
    } else if (e.kind() == ErrorKind::kCancelled) {
      queue_.mark_cancelled(job.id);
    } else {
      queue_.fail(job.id, e.what());
    }
  } catch (const std::exception& e) {
    queue_.fail(job.id, std::string("unexpected error: ") + e.what());
  }
  fs::remove_all(work_dir, ec);
  {
    std::lock_guard lock(mutex_);
    active_.erase(job.id);
  }
  --running_;
  if (auto final_state = queue_.get_for_worker(job.id)) {
    hub_.publish(job.id, {{"type", "job.state"}, {"job", job_to_json(*final_state)}});
  }
}

}  // namespace skinmap::server
