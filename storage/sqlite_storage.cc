#include "storage/sqlite_storage.h"

namespace skinmap::storage {
namespace {

constexpr const char* kPatientColumns = "id, clinic_id, external_id, created_at";
constexpr const char* kVisitColumns = "id, clinic_id, patient_id, visit_number, label, scanned_at, created_at";
constexpr const char* kUploadColumns =
    "u.id, u.clinic_id, u.visit_id, u.state, u.declared_size, u.declared_sha256, u.received_bytes, u.filename, "
    "u.then_queue, u.problems_json, s.id, u.created_at, u.updated_at";
constexpr const char* kSessionColumns =
    "id, clinic_id, visit_id, upload_id, bundle_hash, bundle_size, manifest_json, frames, created_at";
constexpr const char* kArtifactColumns = "id, clinic_id, job_id, kind, name, media_type, blob_hash, size, created_at";

Patient read_patient(const Statement& s) { return {s.int64(0), s.int64(1), s.text(2), s.text(3)}; }

Visit read_visit(const Statement& s) {
  return {s.int64(0), s.int64(1), s.int64(2), static_cast<int>(s.int64(3)), s.text(4), s.optional_text(5), s.text(6)};
}

Upload read_upload(const Statement& s) {
  Upload u;
  u.id = s.int64(0);
  u.clinic_id = s.int64(1);
  u.visit_id = s.int64(2);
  u.state = s.text(3);
  u.declared_size = static_cast<std::uint64_t>(s.int64(4));
  u.declared_sha256 = s.text(5);
  u.received_bytes = static_cast<std::uint64_t>(s.int64(6));
  u.filename = s.text(7);
  u.then_queue = s.optional_text(8);
  u.problems_json = s.optional_text(9);
  u.session_id = s.optional_int64(10);
  u.created_at = s.text(11);
  u.updated_at = s.text(12);
  return u;
}

SessionRecord read_session(const Statement& s) {
  return {s.int64(0), s.int64(1), s.int64(2), s.optional_int64(3), s.text(4), static_cast<std::uint64_t>(s.int64(5)),
          s.text(6), s.int64(7), s.text(8)};
}

Artifact read_artifact(const Statement& s) {
  return {s.int64(0), s.int64(1), s.int64(2), s.text(3), s.text(4), s.text(5), s.text(6),
          static_cast<std::uint64_t>(s.int64(7)), s.text(8)};
}

std::string sql(const char* head, const char* columns, const char* tail) {
  return std::string(head) + columns + tail;
}

}  // namespace

Clinic SqliteStorage::create_clinic(const std::string& name) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare("INSERT INTO clinics (name) VALUES (?) RETURNING id, name, created_at");
  st.bind(1, name);
  st.step();
  return {st.int64(0), st.text(1), st.text(2)};
}

void SqliteStorage::add_token(Id clinic_id, const std::string& token_sha256, const std::string& scopes,
                              const std::optional<std::string>& expires_at) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare("INSERT INTO api_tokens (clinic_id, token_sha256, scopes, expires_at) VALUES (?, ?, ?, ?)")
      .bind(1, clinic_id)
      .bind(2, token_sha256)
      .bind(3, scopes)
      .bind(4, expires_at)
      .run();
}

std::optional<TokenGrant> SqliteStorage::find_token(const std::string& token_sha256) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      "SELECT clinic_id, scopes FROM api_tokens WHERE token_sha256 = ? AND revoked = 0 AND "
      "(expires_at IS NULL OR expires_at > strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))");
  st.bind(1, token_sha256);
  if (!st.step()) return std::nullopt;
  return TokenGrant{st.int64(0), st.text(1)};
}

Patient SqliteStorage::create_patient(Id clinic_id, const std::string& external_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(sql("INSERT INTO patients (clinic_id, external_id) VALUES (?, ?) RETURNING ",
                                      kPatientColumns, ""));
  st.bind(1, clinic_id).bind(2, external_id);
  st.step();
  return read_patient(st);
}

std::vector<Patient> SqliteStorage::list_patients(Id clinic_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(sql("SELECT ", kPatientColumns, " FROM patients WHERE clinic_id = ? ORDER BY id"));
  st.bind(1, clinic_id);
  std::vector<Patient> out;
  while (st.step()) out.push_back(read_patient(st));
  return out;
}

std::optional<Patient> SqliteStorage::get_patient(Id clinic_id, Id patient_id) {
  std::lock_guard lock(c_->mutex());
  Statement st =
      c_->db().prepare(sql("SELECT ", kPatientColumns, " FROM patients WHERE id = ? AND clinic_id = ?"));
  st.bind(1, patient_id).bind(2, clinic_id);
  if (!st.step()) return std::nullopt;
  return read_patient(st);
}

Visit SqliteStorage::create_visit(Id clinic_id, Id patient_id, const std::string& label,
                                  const std::optional<std::string>& scanned_at) {
  std::lock_guard lock(c_->mutex());
  Transaction tx(c_->db());
  Statement owner = c_->db().prepare("SELECT 1 FROM patients WHERE id = ? AND clinic_id = ?");
  owner.bind(1, patient_id).bind(2, clinic_id);
  if (!owner.step()) throw StorageError(StorageError::Code::kNotFound, "no patient " + std::to_string(patient_id));
  Statement st = c_->db().prepare(sql(
      "INSERT INTO visits (clinic_id, patient_id, visit_number, label, scanned_at) VALUES (?1, ?2, "
      "(SELECT COALESCE(MAX(visit_number), 0) + 1 FROM visits WHERE patient_id = ?2), ?3, ?4) RETURNING ",
      kVisitColumns, ""));
  st.bind(1, clinic_id).bind(2, patient_id).bind(3, label).bind(4, scanned_at);
  st.step();
  Visit v = read_visit(st);
  st.reset();
  tx.commit();
  return v;
}

std::vector<Visit> SqliteStorage::list_visits(Id clinic_id, Id patient_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      sql("SELECT ", kVisitColumns, " FROM visits WHERE clinic_id = ? AND patient_id = ? ORDER BY visit_number"));
  st.bind(1, clinic_id).bind(2, patient_id);
  std::vector<Visit> out;
  while (st.step()) out.push_back(read_visit(st));
  return out;
}

std::optional<Visit> SqliteStorage::get_visit(Id clinic_id, Id visit_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(sql("SELECT ", kVisitColumns, " FROM visits WHERE id = ? AND clinic_id = ?"));
  st.bind(1, visit_id).bind(2, clinic_id);
  if (!st.step()) return std::nullopt;
  return read_visit(st);
}

Upload SqliteStorage::create_upload(Id clinic_id, const NewUpload& upload) {
  std::lock_guard lock(c_->mutex());
  Statement owner = c_->db().prepare("SELECT 1 FROM visits WHERE id = ? AND clinic_id = ?");
  owner.bind(1, upload.visit_id).bind(2, clinic_id);
  if (!owner.step()) throw StorageError(StorageError::Code::kNotFound, "no visit " + std::to_string(upload.visit_id));
  c_->db()
      .prepare(
          "INSERT INTO uploads (clinic_id, visit_id, state, declared_size, declared_sha256, filename, then_queue) "
          "VALUES (?, ?, 'receiving', ?, ?, ?, ?)")
      .bind(1, clinic_id)
      .bind(2, upload.visit_id)
      .bind(3, static_cast<std::int64_t>(upload.declared_size))
      .bind(4, upload.declared_sha256)
      .bind(5, upload.filename)
      .bind(6, upload.then_queue)
      .run();
  const Id id = c_->db().last_insert_id();
  Statement st = c_->db().prepare(
      sql("SELECT ", kUploadColumns, " FROM uploads u LEFT JOIN sessions s ON s.upload_id = u.id WHERE u.id = ?"));
  st.bind(1, id);
  st.step();
  return read_upload(st);
}

std::optional<Upload> SqliteStorage::get_upload(Id clinic_id, Id upload_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(sql("SELECT ", kUploadColumns,
                                      " FROM uploads u LEFT JOIN sessions s ON s.upload_id = u.id "
                                      "WHERE u.id = ? AND u.clinic_id = ?"));
  st.bind(1, upload_id).bind(2, clinic_id);
  if (!st.step()) return std::nullopt;
  return read_upload(st);
}

void SqliteStorage::record_upload_progress(Id upload_id, std::uint64_t received_bytes) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare(
          "UPDATE uploads SET received_bytes = ?, updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
          "WHERE id = ? AND state = 'receiving'")
      .bind(1, static_cast<std::int64_t>(received_bytes))
      .bind(2, upload_id)
      .run();
}

void SqliteStorage::reject_upload(Id upload_id, const std::string& problems_json) {
  std::lock_guard lock(c_->mutex());
  c_->db()
      .prepare(
          "UPDATE uploads SET state = 'rejected', problems_json = ?, updated_at = "
          "strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ? AND state = 'receiving'")
      .bind(1, problems_json)
      .bind(2, upload_id)
      .run();
}

SessionRecord SqliteStorage::accept_upload(Id upload_id, const BlobRef& bundle, const std::string& manifest_json,
                                           std::int64_t frames) {
  std::lock_guard lock(c_->mutex());
  Database& db = c_->db();
  Transaction tx(db);
  Statement up = db.prepare("SELECT clinic_id, visit_id FROM uploads WHERE id = ? AND state = 'receiving'");
  up.bind(1, upload_id);
  if (!up.step()) {
    throw StorageError(StorageError::Code::kConflict, "upload " + std::to_string(upload_id) + " is not receiving");
  }
  const Id clinic_id = up.int64(0);
  const Id visit_id = up.int64(1);
  db.prepare("INSERT OR IGNORE INTO blobs (hash, size) VALUES (?, ?)")
      .bind(1, bundle.hash)
      .bind(2, static_cast<std::int64_t>(bundle.size))
      .run();
  db.prepare(
        "UPDATE uploads SET state = 'ready', received_bytes = declared_size, updated_at = "
        "strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?")
      .bind(1, upload_id)
      .run();
  Statement st = db.prepare(sql(
      "INSERT INTO sessions (clinic_id, visit_id, upload_id, bundle_hash, bundle_size, manifest_json, frames) "
      "VALUES (?, ?, ?, ?, ?, ?, ?) RETURNING ",
      kSessionColumns, ""));
  st.bind(1, clinic_id)
      .bind(2, visit_id)
      .bind(3, upload_id)
      .bind(4, bundle.hash)
      .bind(5, static_cast<std::int64_t>(bundle.size))
      .bind(6, manifest_json)
      .bind(7, frames);
  st.step();
  SessionRecord record = read_session(st);
  st.reset();
  tx.commit();
  return record;
}

std::vector<AwaitingJob> SqliteStorage::sessions_awaiting_job() {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      "SELECT s.clinic_id, s.id, u.then_queue FROM sessions s JOIN uploads u ON u.id = s.upload_id "
      "WHERE u.state = 'ready' AND u.then_queue IS NOT NULL "
      "AND NOT EXISTS (SELECT 1 FROM jobs j WHERE j.session_id = s.id) ORDER BY s.id");
  std::vector<AwaitingJob> out;
  while (st.step()) out.push_back({st.int64(0), st.int64(1), st.text(2)});
  return out;
}

std::vector<SessionRecord> SqliteStorage::list_sessions(Id clinic_id, Id visit_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      sql("SELECT ", kSessionColumns, " FROM sessions WHERE clinic_id = ? AND visit_id = ? ORDER BY id"));
  st.bind(1, clinic_id).bind(2, visit_id);
  std::vector<SessionRecord> out;
  while (st.step()) out.push_back(read_session(st));
  return out;
}

std::optional<SessionRecord> SqliteStorage::get_session(Id clinic_id, Id session_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(sql("SELECT ", kSessionColumns, " FROM sessions WHERE id = ? AND clinic_id = ?"));
  st.bind(1, session_id).bind(2, clinic_id);
  if (!st.step()) return std::nullopt;
  return read_session(st);
}

std::vector<Artifact> SqliteStorage::list_artifacts(Id clinic_id, Id job_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      sql("SELECT ", kArtifactColumns, " FROM artifacts WHERE clinic_id = ? AND job_id = ? ORDER BY id"));
  st.bind(1, clinic_id).bind(2, job_id);
  std::vector<Artifact> out;
  while (st.step()) out.push_back(read_artifact(st));
  return out;
}

std::optional<Artifact> SqliteStorage::get_artifact(Id clinic_id, Id artifact_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(sql("SELECT ", kArtifactColumns, " FROM artifacts WHERE id = ? AND clinic_id = ?"));
  st.bind(1, artifact_id).bind(2, clinic_id);
  if (!st.step()) return std::nullopt;
  return read_artifact(st);
}

std::optional<std::string> SqliteStorage::find_reslice(Id artifact_id, const std::string& params_key) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare("SELECT blob_hash FROM reslice_cache WHERE artifact_id = ? AND params_key = ?");
  st.bind(1, artifact_id).bind(2, params_key);
  if (!st.step()) return std::nullopt;
  return st.text(0);
}

void SqliteStorage::put_reslice(Id artifact_id, const std::string& params_key, const BlobRef& png) {
  std::lock_guard lock(c_->mutex());
  Transaction tx(c_->db());
  c_->db()
      .prepare("INSERT OR IGNORE INTO blobs (hash, size) VALUES (?, ?)")
      .bind(1, png.hash)
      .bind(2, static_cast<std::int64_t>(png.size))
      .run();
  c_->db()
      .prepare("INSERT OR IGNORE INTO reslice_cache (artifact_id, params_key, blob_hash) VALUES (?, ?, ?)")
      .bind(1, artifact_id)
      .bind(2, params_key)
      .bind(3, png.hash)
      .run();
  tx.commit();
}

std::vector<SkinMapRecord> SqliteStorage::list_skin_maps(Id clinic_id, Id patient_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      "SELECT m.id, m.clinic_id, m.patient_id, m.visit_id, m.job_id, m.points_hash, m.descriptors_hash, "
      "m.point_count, m.keyframes_json, m.created_at FROM skin_maps m JOIN visits v ON v.id = m.visit_id "
      "JOIN jobs j ON j.id = m.job_id AND j.state = 'succeeded' WHERE m.clinic_id = ? AND m.patient_id = ? ORDER BY v.visit_number, m.id");
  st.bind(1, clinic_id).bind(2, patient_id);
  std::vector<SkinMapRecord> out;
  while (st.step()) {
    out.push_back({st.int64(0), st.int64(1), st.int64(2), st.int64(3), st.int64(4), st.text(5), st.text(6),
                   st.int64(7), st.text(8), st.text(9)});
  }
  return out;
}

std::vector<VisitTransform> SqliteStorage::list_visit_transforms(Id clinic_id, Id patient_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(
      "SELECT t.id, t.from_visit_id, t.to_visit_id, t.job_id, t.transform_json, t.residual_mm, t.created_at "
      "FROM visit_transforms t JOIN visits v ON v.id = t.to_visit_id "
      "JOIN jobs j ON j.id = t.job_id AND j.state = 'succeeded' WHERE t.clinic_id = ? AND v.patient_id = ? ORDER BY t.id");
  st.bind(1, clinic_id).bind(2, patient_id);
  std::vector<VisitTransform> out;
  while (st.step()) {
    std::optional<double> residual;
    if (!st.is_null(5)) residual = st.real(5);
    out.push_back({st.int64(0), st.int64(1), st.int64(2), st.int64(3), st.text(4), residual, st.text(6)});
  }
  return out;
}

void SqliteStorage::put_skin_map(const NewSkinMap& m) {
  std::lock_guard lock(c_->mutex());
  Database& db = c_->db();
  Transaction tx(db);
  for (const BlobRef* b : {&m.points, &m.descriptors}) {
    db.prepare("INSERT OR IGNORE INTO blobs (hash, size) VALUES (?, ?)")
        .bind(1, b->hash)
        .bind(2, static_cast<std::int64_t>(b->size))
        .run();
  }
  db.prepare("DELETE FROM skin_maps WHERE job_id = ?").bind(1, m.job_id).run();
  db.prepare(
        "INSERT INTO skin_maps (clinic_id, patient_id, visit_id, job_id, points_hash, descriptors_hash, point_count, "
        "keyframes_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, m.clinic_id)
      .bind(2, m.patient_id)
      .bind(3, m.visit_id)
      .bind(4, m.job_id)
      .bind(5, m.points.hash)
      .bind(6, m.descriptors.hash)
      .bind(7, m.point_count)
      .bind(8, m.keyframes_json)
      .run();
  tx.commit();
}

void SqliteStorage::put_visit_transform(const NewVisitTransform& t) {
  std::lock_guard lock(c_->mutex());
  Database& db = c_->db();
  Transaction tx(db);
  db.prepare("DELETE FROM visit_transforms WHERE job_id = ? AND from_visit_id = ? AND to_visit_id = ?")
      .bind(1, t.job_id)
      .bind(2, t.from_visit_id)
      .bind(3, t.to_visit_id)
      .run();
  Statement st = db.prepare(
      "INSERT INTO visit_transforms (clinic_id, from_visit_id, to_visit_id, job_id, transform_json, residual_mm) "
      "VALUES (?, ?, ?, ?, ?, ?)");
  st.bind(1, t.clinic_id).bind(2, t.from_visit_id).bind(3, t.to_visit_id).bind(4, t.job_id).bind(5, t.transform_json);
  if (t.residual_mm) st.bind(6, *t.residual_mm); else st.bind_null(6);
  st.run();
  tx.commit();
}

namespace {

constexpr const char* kTargetColumns =
    "SELECT id, clinic_id, visit_id, name, pose_json, camera_frame_hash, ultrasound_hash, created_at "
    "FROM realignment_targets ";

RealignmentTarget target_row(Statement& st) {
  return {st.int64(0), st.int64(1), st.int64(2), st.text(3), st.text(4), st.text(5), st.text(6), st.text(7)};
}

}  // namespace

RealignmentTarget SqliteStorage::create_realignment_target(Id clinic_id, const NewRealignmentTarget& t) {
  std::lock_guard lock(c_->mutex());
  Database& db = c_->db();
  Transaction tx(db);
  Statement visit = db.prepare("SELECT 1 FROM visits WHERE id = ? AND clinic_id = ?");
  visit.bind(1, t.visit_id).bind(2, clinic_id);
  if (!visit.step()) throw StorageError(StorageError::Code::kNotFound, "visit " + std::to_string(t.visit_id));
  for (const BlobRef* b : {&t.camera_frame, &t.ultrasound}) {
    db.prepare("INSERT OR IGNORE INTO blobs (hash, size) VALUES (?, ?)")
        .bind(1, b->hash)
        .bind(2, static_cast<std::int64_t>(b->size))
        .run();
  }
  db.prepare(
        "INSERT INTO realignment_targets (clinic_id, visit_id, name, pose_json, camera_frame_hash, ultrasound_hash) "
        "VALUES (?, ?, ?, ?, ?, ?)")
      .bind(1, clinic_id)
      .bind(2, t.visit_id)
      .bind(3, t.name)
      .bind(4, t.pose_json)
      .bind(5, t.camera_frame.hash)
      .bind(6, t.ultrasound.hash)
      .run();
  Statement st = db.prepare(std::string(kTargetColumns) + "WHERE id = last_insert_rowid()");
  st.step();
  RealignmentTarget out = target_row(st);
  tx.commit();
  return out;
}

std::vector<RealignmentTarget> SqliteStorage::list_realignment_targets(Id clinic_id, Id visit_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(std::string(kTargetColumns) + "WHERE clinic_id = ? AND visit_id = ? ORDER BY id");
  st.bind(1, clinic_id).bind(2, visit_id);
  std::vector<RealignmentTarget> out;
  while (st.step()) out.push_back(target_row(st));
  return out;
}

std::optional<RealignmentTarget> SqliteStorage::get_realignment_target(Id clinic_id, Id target_id) {
  std::lock_guard lock(c_->mutex());
  Statement st = c_->db().prepare(std::string(kTargetColumns) + "WHERE clinic_id = ? AND id = ?");
  st.bind(1, clinic_id).bind(2, target_id);
  if (!st.step()) return std::nullopt;
  return target_row(st);
}

std::string SqliteStorage::integrity_check() {
  std::lock_guard lock(c_->mutex());
  return c_->db().integrity_check();
}

}  // namespace skinmap::storage
