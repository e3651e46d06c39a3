// JobQueue on the embedded SQLite database; claims are one UPDATE ... RETURNING, so
// two workers can never claim the same row.
#pragma once

#include <memory>

#include "storage/job_queue.h"
#include "storage/sqlite_connection.h"

namespace skinmap::storage {

class SqliteJobQueue : public JobQueue {
 public:
  explicit SqliteJobQueue(std::shared_ptr<SqliteConnection> connection) : c_(std::move(connection)) {}

  Job enqueue(Id clinic_id, Id session_id, const std::string& kind, const std::string& params_json) override;
  std::optional<Job> get(Id clinic_id, Id job_id) override;
  std::vector<Job> list(Id clinic_id, const JobFilter& filter) override;
  std::optional<Job> claim_next() override;
  std::optional<Job> get_for_worker(Id job_id) override;
  void report_progress(Id job_id, const std::string& stage, std::int64_t done, std::int64_t total) override;
  void succeed(Id job_id, const std::vector<NewArtifact>& artifacts) override;
  void fail(Id job_id, const std::string& error) override;
  void mark_cancelled(Id job_id) override;
  void release(Id job_id) override;
  std::optional<Job> request_cancel(Id clinic_id, Id job_id) override;
  std::optional<Job> retry(Id clinic_id, Id job_id) override;
  std::size_t recover_interrupted(int max_attempts) override;
  std::map<std::string, std::int64_t> counts_by_state() override;

 private:
  std::optional<Job> fetch(const char* where, Id a, std::optional<Id> b);
  std::shared_ptr<SqliteConnection> c_;
};

}  // namespace skinmap::storage
