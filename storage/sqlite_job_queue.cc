#include "storage/sqlite_job_queue.h"

namespace skinmap::storage {
namespace {

constexpr const char* kJobColumns =
    "id, clinic_id, session_id, kind, params_json, state, progress_stage, progress_done, progress_total, attempts, "
    "cancel_requested, error, created_at, started_at, finished_at, updated_at";
constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

Job read_job(const Statement& s) {
  Job j;
  j.id = s.int64(0);
  j.clinic_id = s.int64(1);
  j.session_id = s.int64(2);
  j.kind = s.text(3);
  j.params_json = s.text(4);
  j.state = s.text(5);
  j.progress_stage = s.text(6);
  j.progress_done = s.int64(7);
  j.progress_total = s.int64(8);
  j.attempts = static_cast<int>(s.int64(9));
  j.cancel_requested = s.int64(10) != 0;
  j.error = s.optional_text(11);
  j.created_at = s.text(12);
  j.started_at = s.optional_text(13);
  j.finished_at = s.optional_text(14);
  j.updated_at = s.text(15);
  return j;
}

std::string q(const std::string& head, const std::string& tail = "") { return head + kJobColumns + tail; }

}  // namespace

std::optional<Job> SqliteJobQueue::fetch(const char* where, Id a, std::optional<Id> b) {
  Statement st = c_->db().prepare(q("SELECT ", std::string(" FROM jobs WHERE ") + where));
  st.bind(1, a);
  if (b) st.bind(2, *b);
  if (!st.step()) return std::nullopt;
  return read_job(st);
}

Job SqliteJobQueue::enqueue(Id clinic_id, Id session_id, const std::string& kind, const std::string& params_json) {
  std::lock_guard lock(c_->mutex());
  Statement owner = c_->db().prepare("SELECT 1 FROM sessions WHERE id = ? AND clinic_id = ?");
  owner.bind(1, session_id).bind(2, clinic_id);
  if (!owner.step()) throw StorageError(StorageError::Code::kNotFound, "no session " + std::to_string(session_id));
  Statement st = c_->db().prepare(
      q("INSERT INTO jobs (clinic_id, session_id, kind, params_json, state) VALUES (?, ?, ?, ?, 'queued') RETURNING "));
  st.bind(1, clinic_id).bind(2, session_id).bind(3, kind).bind(4, params_json);
  st.step();
  return read_job(st);
}

std::optional<Job> SqliteJobQueue::get(Id clinic_id, Id job_id) {
  std::lock_guard lock(c_->mutex());
  return fetch("id = ?1 AND clinic_id = ?2", job_id, clinic_id);
}

std::optional<Job> SqliteJobQueue::get_for_worker(Id job_id) {
  std::lock_guard lock(c_->mutex());
  return fetch("id = ?1", job_id, std::nullopt);
}

std::vector<Job> SqliteJobQueue::list(Id clinic_id, const JobFilter& filter) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      q("SELECT ", " FROM jobs WHERE clinic_id = ?1 AND (?2 IS NULL OR session_id = ?2) AND (?3 IS NULL OR state = ?3) "
                   "ORDER BY id DESC LIMIT ?4"));
  st.bind(1, clinic_id).bind(2, filter.session_id).bind(3, filter.state).bind(4, filter.limit);
  std::vector<Job> out;
  while (st.step()) out.push_back(read_job(st));
  return out;
}

std::optional<Job> SqliteJobQueue::claim_next() {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(q(std::string("UPDATE jobs SET state = 'running', attempts = attempts + 1, "
                                                "progress_stage = '', progress_done = 0, progress_total = 0, "
                                                "started_at = ") +
                                        kNow + ", updated_at = " + kNow +
                                        " WHERE id = (SELECT id FROM jobs WHERE state = 'queued' ORDER BY id LIMIT 1) "
                                        "RETURNING "));
  if (!st.step()) return std::nullopt;
  Job job = read_job(st);
  st.reset();
  return job;
}

void SqliteJobQueue::report_progress(Id job_id, const std::string& stage, std::int64_t done, std::int64_t total) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare(std::string("UPDATE jobs SET progress_stage = ?, progress_done = ?, progress_total = ?, updated_at = ") +
               kNow + " WHERE id = ? AND state = 'running'")
      .bind(1, stage)
      .bind(2, done)
      .bind(3, total)
      .bind(4, job_id)
      .run();
}

void SqliteJobQueue::succeed(Id job_id, const std::vector<NewArtifact>& artifacts) {
  std::lock_guard lock(c_->mutex());
  Database& db = c_->db();
  Transaction tx(db);
  Statement owner = db.prepare("SELECT clinic_id FROM jobs WHERE id = ? AND state = 'running'");
  owner.bind(1, job_id);
  if (!owner.step()) throw StorageError(StorageError::Code::kConflict, "job " + std::to_string(job_id) + " is not running");
  const Id clinic_id = owner.int64(0);
  for (const NewArtifact& a : artifacts) {
    db.prepare("INSERT OR IGNORE INTO blobs (hash, size) VALUES (?, ?)")
        .bind(1, a.blob.hash)
        .bind(2, static_cast<std::int64_t>(a.blob.size))
        .run();
    db.prepare(
          "INSERT INTO artifacts (clinic_id, job_id, kind, name, media_type, blob_hash, size) VALUES (?, ?, ?, ?, ?, ?, ?)")
        .bind(1, clinic_id)
        .bind(2, job_id)
        .bind(3, a.kind)
        .bind(4, a.name)
        .bind(5, a.media_type)
        .bind(6, a.blob.hash)
        .bind(7, static_cast<std::int64_t>(a.blob.size))
        .run();
  }
  db.prepare(std::string("UPDATE jobs SET state = 'succeeded', error = NULL, finished_at = ") + kNow +
             ", updated_at = " + kNow + " WHERE id = ?")
      .bind(1, job_id)
      .run();
  tx.commit();
}

void SqliteJobQueue::fail(Id job_id, const std::string& error) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare(std::string("UPDATE jobs SET state = 'failed', error = ?, finished_at = ") + kNow + ", updated_at = " +
               kNow + " WHERE id = ? AND state = 'running'")
      .bind(1, error)
      .bind(2, job_id)
      .run();
}

void SqliteJobQueue::mark_cancelled(Id job_id) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare(std::string("UPDATE jobs SET state = 'cancelled', finished_at = ") + kNow + ", updated_at = " + kNow +
               " WHERE id = ? AND state = 'running'")
      .bind(1, job_id)
      .run();
}

void SqliteJobQueue::release(Id job_id) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare(std::string("UPDATE jobs SET state = 'queued', attempts = MAX(attempts - 1, 0), started_at = NULL, "
                           "updated_at = ") +
               kNow + " WHERE id = ? AND state = 'running'")
      .bind(1, job_id)
      .run();
}

std::optional<Job> SqliteJobQueue::request_cancel(Id clinic_id, Id job_id) {
  std::lock_guard lock(c_->mutex());
  Transaction tx(c_->db());
  c_->db()
      .prepare(std::string("UPDATE jobs SET state = CASE state WHEN 'queued' THEN 'cancelled' ELSE state END, "
                           "finished_at = CASE state WHEN 'queued' THEN ") +
               kNow + " ELSE finished_at END, cancel_requested = CASE state WHEN 'running' THEN 1 ELSE "
                      "cancel_requested END, updated_at = " +
               kNow + " WHERE id = ? AND clinic_id = ?")
      .bind(1, job_id)
      .bind(2, clinic_id)
      .run();
  std::optional<Job> job = fetch("id = ?1 AND clinic_id = ?2", job_id, clinic_id);
  tx.commit();
  return job;
}

std::optional<Job> SqliteJobQueue::retry(Id clinic_id, Id job_id) {
  std::lock_guard lock(c_->mutex());
  Transaction tx(c_->db());
  std::optional<Job> job = fetch("id = ?1 AND clinic_id = ?2", job_id, clinic_id);
  if (!job) return std::nullopt;
  if (job->state != "failed" && job->state != "cancelled") {
    throw StorageError(StorageError::Code::kConflict,
                       "job " + std::to_string(job_id) + " is " + job->state + "; only failed or cancelled jobs retry");
  }
  c_->db()
      .prepare(std::string("UPDATE jobs SET state = 'queued', error = NULL, cancel_requested = 0, started_at = NULL, "
                           "finished_at = NULL, progress_stage = '', progress_done = 0, progress_total = 0, "
                           "updated_at = ") +
               kNow + " WHERE id = ?")
      .bind(1, job_id)
      .run();
  job = fetch("id = ?1", job_id, std::nullopt);
  tx.commit();
  return job;
}

std::size_t SqliteJobQueue::recover_interrupted(int max_attempts) {
  std::lock_guard lock(c_->mutex());
  Database& db = c_->db();
  Transaction tx(db);
  db.prepare(std::string("UPDATE jobs SET state = 'failed', error = 'interrupted ' || attempts || "
                         "' times by a server stop; retry to run it again', finished_at = ") +
             kNow + ", updated_at = " + kNow + " WHERE state = 'running' AND attempts >= ?")
      .bind(1, max_attempts)
      .run();
  // A cancel that was asked for while the process died is honoured, not re-run.
  db.exec(std::string("UPDATE jobs SET state = 'cancelled', finished_at = ") + kNow + ", updated_at = " + kNow +
          " WHERE state = 'running' AND cancel_requested = 1");
  db.exec(std::string("UPDATE jobs SET state = 'queued', started_at = NULL, updated_at = ") + kNow +
          " WHERE state = 'running'");
  const std::size_t requeued = static_cast<std::size_t>(db.changes());
  tx.commit();
  return requeued;
}

std::map<std::string, std::int64_t> SqliteJobQueue::counts_by_state() {
  std::lock_guard lock(c_->mutex());
  std::map<std::string, std::int64_t> counts = {
      {"queued", 0}, {"running", 0}, {"succeeded", 0}, {"failed", 0}, {"cancelled", 0}};
  Statement st = c_->db().prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state");
  while (st.step()) counts[st.text(0)] = st.int64(1);
  return counts;
}

}  // namespace skinmap::storage
