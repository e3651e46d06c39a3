// Storage on the embedded SQLite database (see sqlite_connection.h for its pragmas).
#pragma once

#include <memory>

#include "storage/sqlite_connection.h"
#include "storage/storage.h"

namespace skinmap::storage {

class SqliteStorage : public Storage {
 public:
  explicit SqliteStorage(std::shared_ptr<SqliteConnection> connection) : c_(std::move(connection)) {}

  Clinic create_clinic(const std::string& name) override;
  void add_token(Id clinic_id, const std::string& token_sha256, const std::string& scopes,
                 const std::optional<std::string>& expires_at) override;
  std::optional<TokenGrant> find_token(const std::string& token_sha256) override;
  Patient create_patient(Id clinic_id, const std::string& external_id) override;
  std::vector<Patient> list_patients(Id clinic_id) override;
  std::optional<Patient> get_patient(Id clinic_id, Id patient_id) override;
  Visit create_visit(Id clinic_id, Id patient_id, const std::string& label,
                     const std::optional<std::string>& scanned_at) override;
  std::vector<Visit> list_visits(Id clinic_id, Id patient_id) override;
  std::optional<Visit> get_visit(Id clinic_id, Id visit_id) override;
  Upload create_upload(Id clinic_id, const NewUpload& upload) override;
  std::optional<Upload> get_upload(Id clinic_id, Id upload_id) override;
  void record_upload_progress(Id upload_id, std::uint64_t received_bytes) override;
  void reject_upload(Id upload_id, const std::string& problems_json) override;
  SessionRecord accept_upload(Id upload_id, const BlobRef& bundle, const std::string& manifest_json,
                              std::int64_t frames) override;
  std::vector<SessionRecord> list_sessions(Id clinic_id, Id visit_id) override;
  std::optional<SessionRecord> get_session(Id clinic_id, Id session_id) override;
  std::vector<Artifact> list_artifacts(Id clinic_id, Id job_id) override;
  std::optional<Artifact> get_artifact(Id clinic_id, Id artifact_id) override;
  std::optional<std::string> find_reslice(Id artifact_id, const std::string& params_key) override;
  void put_reslice(Id artifact_id, const std::string& params_key, const BlobRef& png) override;
  std::vector<SkinMapRecord> list_skin_maps(Id clinic_id, Id patient_id) override;
  std::vector<VisitTransform> list_visit_transforms(Id clinic_id, Id patient_id) override;
  std::vector<AwaitingJob> sessions_awaiting_job() override;
  void put_skin_map(const NewSkinMap& map) override;
  void put_visit_transform(const NewVisitTransform& transform) override;
  RealignmentTarget create_realignment_target(Id clinic_id, const NewRealignmentTarget& target) override;
  std::vector<RealignmentTarget> list_realignment_targets(Id clinic_id, Id visit_id) override;
  std::optional<RealignmentTarget> get_realignment_target(Id clinic_id, Id target_id) override;
  std::string integrity_check() override;

 private:
  std::shared_ptr<SqliteConnection> c_;
};

}  // namespace skinmap::storage
