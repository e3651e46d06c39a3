#include "storage/migrations.h"

#include "storage/sqlite_db.h"

namespace skinmap::storage {
namespace {

// Every row that belongs to a clinic carries clinic_id, and composite foreign keys
// make the database itself refuse a visit, session, job or artifact whose clinic
// differs from its parent's: isolation does not rest on handler code alone.
const char* kInitialSchema = R"SQL(
CREATE TABLE clinics (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE CHECK (length(name) BETWEEN 1 AND 200),
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE api_tokens (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL REFERENCES clinics(id) ON DELETE CASCADE,
  token_sha256 TEXT NOT NULL UNIQUE CHECK (length(token_sha256) = 64),
  scopes TEXT NOT NULL,
  expires_at TEXT,
  revoked INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE patients (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL REFERENCES clinics(id) ON DELETE CASCADE,
  external_id TEXT NOT NULL CHECK (length(external_id) BETWEEN 1 AND 200),
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (clinic_id, external_id),
  UNIQUE (id, clinic_id)
);
CREATE TABLE visits (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  patient_id INTEGER NOT NULL,
  visit_number INTEGER NOT NULL CHECK (visit_number >= 1),
  label TEXT NOT NULL DEFAULT '',
  scanned_at TEXT,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (patient_id, visit_number),
  UNIQUE (id, clinic_id),
  FOREIGN KEY (patient_id, clinic_id) REFERENCES patients(id, clinic_id) ON DELETE CASCADE
);
CREATE TABLE blobs (
  hash TEXT PRIMARY KEY CHECK (length(hash) = 64),
  size INTEGER NOT NULL CHECK (size >= 0),
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE uploads (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  visit_id INTEGER NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('receiving', 'ready', 'rejected')),
  declared_size INTEGER NOT NULL CHECK (declared_size > 0),
  declared_sha256 TEXT NOT NULL CHECK (length(declared_sha256) = 64),
  received_bytes INTEGER NOT NULL DEFAULT 0,
  filename TEXT NOT NULL DEFAULT '',
  then_queue TEXT,
  problems_json TEXT,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  updated_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (id, clinic_id),
  FOREIGN KEY (visit_id, clinic_id) REFERENCES visits(id, clinic_id) ON DELETE CASCADE
);
CREATE TABLE sessions (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  visit_id INTEGER NOT NULL,
  upload_id INTEGER UNIQUE REFERENCES uploads(id),
  bundle_hash TEXT NOT NULL REFERENCES blobs(hash),
  bundle_size INTEGER NOT NULL,
  manifest_json TEXT NOT NULL,
  frames INTEGER NOT NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (id, clinic_id),
  FOREIGN KEY (visit_id, clinic_id) REFERENCES visits(id, clinic_id) ON DELETE CASCADE
);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  session_id INTEGER NOT NULL,
  kind TEXT NOT NULL,
  params_json TEXT NOT NULL DEFAULT '{}',
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  progress_stage TEXT NOT NULL DEFAULT '',
  progress_done INTEGER NOT NULL DEFAULT 0,
  progress_total INTEGER NOT NULL DEFAULT 0,
  attempts INTEGER NOT NULL DEFAULT 0,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  error TEXT,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  started_at TEXT,
  finished_at TEXT,
  updated_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (id, clinic_id),
  FOREIGN KEY (session_id, clinic_id) REFERENCES sessions(id, clinic_id) ON DELETE CASCADE
);
CREATE INDEX jobs_by_state ON jobs (state, id);
CREATE TABLE artifacts (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  job_id INTEGER NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('poses', 'report', 'volume', 'surface', 'skin_map', 'other')),
  name TEXT NOT NULL,
  media_type TEXT NOT NULL,
  blob_hash TEXT NOT NULL REFERENCES blobs(hash),
  size INTEGER NOT NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (job_id, name),
  FOREIGN KEY (job_id, clinic_id) REFERENCES jobs(id, clinic_id) ON DELETE CASCADE
);
CREATE TABLE reslice_cache (
  artifact_id INTEGER NOT NULL REFERENCES artifacts(id) ON DELETE CASCADE,
  params_key TEXT NOT NULL,
  blob_hash TEXT NOT NULL REFERENCES blobs(hash),
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  PRIMARY KEY (artifact_id, params_key)
);
CREATE TABLE skin_maps (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  patient_id INTEGER NOT NULL,
  visit_id INTEGER NOT NULL,
  job_id INTEGER NOT NULL,
  points_hash TEXT NOT NULL REFERENCES blobs(hash),
  descriptors_hash TEXT NOT NULL REFERENCES blobs(hash),
  point_count INTEGER NOT NULL,
  keyframes_json TEXT NOT NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (job_id),
  FOREIGN KEY (patient_id, clinic_id) REFERENCES patients(id, clinic_id) ON DELETE CASCADE,
  FOREIGN KEY (visit_id, clinic_id) REFERENCES visits(id, clinic_id) ON DELETE CASCADE,
  FOREIGN KEY (job_id, clinic_id) REFERENCES jobs(id, clinic_id) ON DELETE CASCADE
);
CREATE TABLE visit_transforms (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  from_visit_id INTEGER NOT NULL,
  to_visit_id INTEGER NOT NULL,
  job_id INTEGER NOT NULL,
  transform_json TEXT NOT NULL,
  residual_mm REAL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (from_visit_id, to_visit_id, job_id),
  FOREIGN KEY (from_visit_id, clinic_id) REFERENCES visits(id, clinic_id) ON DELETE CASCADE,
  FOREIGN KEY (to_visit_id, clinic_id) REFERENCES visits(id, clinic_id) ON DELETE CASCADE,
  FOREIGN KEY (job_id, clinic_id) REFERENCES jobs(id, clinic_id) ON DELETE CASCADE
);
CREATE TABLE realignment_targets (
  id INTEGER PRIMARY KEY,
  clinic_id INTEGER NOT NULL,
  visit_id INTEGER NOT NULL,
  name TEXT NOT NULL,
  pose_json TEXT NOT NULL,
  camera_frame_hash TEXT NOT NULL REFERENCES blobs(hash),
  ultrasound_hash TEXT NOT NULL REFERENCES blobs(hash),
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  FOREIGN KEY (visit_id, clinic_id) REFERENCES visits(id, clinic_id) ON DELETE CASCADE
);
)SQL";

void ensure_history_table(Database& db) {
  db.exec(
      "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, name TEXT NOT NULL, "
      "applied_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')))");
}

}  // namespace

const std::vector<Migration>& schema_migrations() {
  static const std::vector<Migration> migrations = {
      {1, "initial schema: clinics, tokens, patients, visits, uploads, sessions, jobs, artifacts, skin maps",
       kInitialSchema},
  };
  return migrations;
}

int current_schema_version(Database& db) {
  ensure_history_table(db);
  Statement st = db.prepare("SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
  st.step();
  return static_cast<int>(st.int64(0));
}

std::vector<Migration> apply_migrations(Database& db) {
  const std::vector<Migration>& all = schema_migrations();
  const int have = current_schema_version(db);
  if (have > all.back().version) {
    throw StorageError(StorageError::Code::kInvalid,
                       "database schema version " + std::to_string(have) + " is newer than this build knows (" +
                           std::to_string(all.back().version) + "); use a newer skinmap");
  }
  std::vector<Migration> applied;
  for (const Migration& m : all) {
    if (m.version <= have) continue;
    Transaction tx(db);
    db.exec(m.sql);
    db.prepare("INSERT INTO schema_migrations (version, name) VALUES (?, ?)").bind(1, m.version).bind(2, m.name).run();
    tx.commit();
    applied.push_back(m);
  }
  return applied;
}

}  // namespace skinmap::storage
