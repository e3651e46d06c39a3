// The job queue: durable job rows and their state machine
//   queued -> running -> succeeded | failed | cancelled;  failed | cancelled -> queued (retry)
// SqliteJobQueue is the embedded default; claim_next() is atomic, so several workers
// (or, with another backend, several nodes) never run the same job twice at once.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "storage/records.h"

namespace skinmap::storage {

struct JobFilter {
  std::optional<Id> session_id;
  std::optional<std::string> state;
  int limit = 100;
};

class JobQueue {
 public:
  virtual ~JobQueue() = default;

  // kNotFound when the session is not the clinic's.
  virtual Job enqueue(Id clinic_id, Id session_id, const std::string& kind, const std::string& params_json) = 0;
  virtual std::optional<Job> get(Id clinic_id, Id job_id) = 0;
  virtual std::vector<Job> list(Id clinic_id, const JobFilter& filter) = 0;

  // Worker side. claim_next marks the oldest queued job running and counts an attempt.
  virtual std::optional<Job> claim_next() = 0;
  virtual std::optional<Job> get_for_worker(Id job_id) = 0;
  virtual void report_progress(Id job_id, const std::string& stage, std::int64_t done, std::int64_t total) = 0;
  // Records the artifacts (and their blobs) and the success in one transaction, so a
  // job is either succeeded with all its artifacts or not succeeded with none.
  virtual void succeed(Id job_id, const std::vector<NewArtifact>& artifacts) = 0;
  virtual void fail(Id job_id, const std::string& error) = 0;
  virtual void mark_cancelled(Id job_id) = 0;
  // Back to queued without counting the attempt (graceful shutdown).
  virtual void release(Id job_id) = 0;

  // Client side: a queued job is cancelled at once, a running one flagged for its worker.
  virtual std::optional<Job> request_cancel(Id clinic_id, Id job_id) = 0;
  // failed or cancelled -> queued; kConflict for other states.
  virtual std::optional<Job> retry(Id clinic_id, Id job_id) = 0;

  // At start: jobs left running by a killed process go back to queued, or fail once
  // they have used max_attempts. Returns how many were re-queued.
  virtual std::size_t recover_interrupted(int max_attempts) = 0;
  virtual std::map<std::string, std::int64_t> counts_by_state() = 0;
};

}  // namespace skinmap::storage
