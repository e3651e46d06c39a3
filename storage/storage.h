// The metadata store behind the server's handlers. Every read that a request can reach
// takes the caller's clinic id and answers nothing for another clinic's rows.
// SqliteStorage is the embedded default; a multi-node backend implements the same
// interface without touching the engine or the handlers.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "storage/records.h"

namespace skinmap::storage {

class Storage {
 public:
  virtual ~Storage() = default;

  virtual Clinic create_clinic(const std::string& name) = 0;
  virtual void add_token(Id clinic_id, const std::string& token_sha256, const std::string& scopes,
                         const std::optional<std::string>& expires_at) = 0;
  // The grant of an unrevoked, unexpired token with this hash.
  virtual std::optional<TokenGrant> find_token(const std::string& token_sha256) = 0;

  // Throws StorageError(kConflict) when the clinic already has this identifier.
  virtual Patient create_patient(Id clinic_id, const std::string& external_id) = 0;
  virtual std::vector<Patient> list_patients(Id clinic_id) = 0;
  virtual std::optional<Patient> get_patient(Id clinic_id, Id patient_id) = 0;

  // Numbered after the patient's last visit. kNotFound for another clinic's patient.
  virtual Visit create_visit(Id clinic_id, Id patient_id, const std::string& label,
                             const std::optional<std::string>& scanned_at) = 0;
  virtual std::vector<Visit> list_visits(Id clinic_id, Id patient_id) = 0;
  virtual std::optional<Visit> get_visit(Id clinic_id, Id visit_id) = 0;

  virtual Upload create_upload(Id clinic_id, const NewUpload& upload) = 0;
  virtual std::optional<Upload> get_upload(Id clinic_id, Id upload_id) = 0;
  virtual void record_upload_progress(Id upload_id, std::uint64_t received_bytes) = 0;
  virtual void reject_upload(Id upload_id, const std::string& problems_json) = 0;
  // Records the blob and the session and marks the upload ready, in one transaction.
  virtual SessionRecord accept_upload(Id upload_id, const BlobRef& bundle, const std::string& manifest_json,
                                      std::int64_t frames) = 0;

  // Sessions of accepted uploads with then_queue but no job at all: left by a process
  // killed between accept_upload and enqueue. The server queues them at start, so an
  // accepted upload never ends without its job (the job queue may be another backend,
  // hence no shared transaction).
  virtual std::vector<AwaitingJob> sessions_awaiting_job() = 0;
  virtual std::vector<SessionRecord> list_sessions(Id clinic_id, Id visit_id) = 0;
  virtual std::optional<SessionRecord> get_session(Id clinic_id, Id session_id) = 0;

  virtual std::vector<Artifact> list_artifacts(Id clinic_id, Id job_id) = 0;
  virtual std::optional<Artifact> get_artifact(Id clinic_id, Id artifact_id) = 0;
  virtual std::optional<std::string> find_reslice(Id artifact_id, const std::string& params_key) = 0;
  virtual void put_reslice(Id artifact_id, const std::string& params_key, const BlobRef& png) = 0;

  virtual std::vector<SkinMapRecord> list_skin_maps(Id clinic_id, Id patient_id) = 0;
  virtual std::vector<VisitTransform> list_visit_transforms(Id clinic_id, Id patient_id) = 0;
  // Replace any earlier row of the same job (a retried or re-queued run).
  virtual void put_skin_map(const NewSkinMap& map) = 0;
  virtual void put_visit_transform(const NewVisitTransform& transform) = 0;

  // kNotFound for another clinic's visit.
  virtual RealignmentTarget create_realignment_target(Id clinic_id, const NewRealignmentTarget& target) = 0;
  virtual std::vector<RealignmentTarget> list_realignment_targets(Id clinic_id, Id visit_id) = 0;
  virtual std::optional<RealignmentTarget> get_realignment_target(Id clinic_id, Id target_id) = 0;

  // SQLite's integrity_check answer ("ok" when sound).
  virtual std::string integrity_check() = 0;
};

}  // namespace skinmap::storage
