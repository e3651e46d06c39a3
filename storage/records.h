// The rows storage hands out: plain values, JSON kept as text, times as ISO 8601 UTC.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "storage/blob_store.h"

namespace skinmap::storage {

using Id = std::int64_t;

struct Clinic {
  Id id = 0;
  std::string name;
  std::string created_at;
};

// What a valid bearer token grants.
struct TokenGrant {
  Id clinic_id = 0;
  std::string scopes;  // space-separated: "read write"
};

struct Patient {
  Id id = 0;
  Id clinic_id = 0;
  std::string external_id;  // the clinic's own patient identifier
  std::string created_at;
};

struct Visit {
  Id id = 0;
  Id clinic_id = 0;
  Id patient_id = 0;
  int visit_number = 0;  // 1 for the first visit of the patient
  std::string label;
  std::optional<std::string> scanned_at;
  std::string created_at;
};

struct NewUpload {
  Id visit_id = 0;
  std::uint64_t declared_size = 0;
  std::string declared_sha256;
  std::string filename;
  std::optional<std::string> then_queue;  // a job kind to queue once the bundle is accepted
};

struct Upload {
  Id id = 0;
  Id clinic_id = 0;
  Id visit_id = 0;
  std::string state;  // receiving, ready, rejected
  std::uint64_t declared_size = 0;
  std::string declared_sha256;
  std::uint64_t received_bytes = 0;
  std::string filename;
  std::optional<std::string> then_queue;
  std::optional<std::string> problems_json;  // the validator's list when rejected
  std::optional<Id> session_id;               // set when ready
  std::string created_at;
  std::string updated_at;
};

struct SessionRecord {
  Id id = 0;
  Id clinic_id = 0;
  Id visit_id = 0;
  std::optional<Id> upload_id;
  std::string bundle_hash;
  std::uint64_t bundle_size = 0;
  std::string manifest_json;
  std::int64_t frames = 0;
  std::string created_at;
};

// A session whose upload asked for a job (then_queue) that was never queued.
struct AwaitingJob {
  Id clinic_id = 0;
  Id session_id = 0;
  std::string kind;
};

struct Job {
  Id id = 0;
  Id clinic_id = 0;
  Id session_id = 0;
  std::string kind;
  std::string params_json = "{}";
  std::string state;  // queued, running, succeeded, failed, cancelled
  std::string progress_stage;
  std::int64_t progress_done = 0;
  std::int64_t progress_total = 0;
  int attempts = 0;
  bool cancel_requested = false;
  std::optional<std::string> error;
  std::string created_at;
  std::optional<std::string> started_at;
  std::optional<std::string> finished_at;
  std::string updated_at;
};

struct NewArtifact {
  std::string kind;  // poses, report, volume, surface, skin_map, other
  std::string name;  // file name, unique per job
  std::string media_type;
  BlobRef blob;
};

struct Artifact {
  Id id = 0;
  Id clinic_id = 0;
  Id job_id = 0;
  std::string kind;
  std::string name;
  std::string media_type;
  std::string blob_hash;
  std::uint64_t size = 0;
  std::string created_at;
};

struct SkinMapRecord {
  Id id = 0;
  Id clinic_id = 0;
  Id patient_id = 0;
  Id visit_id = 0;
  Id job_id = 0;
  std::string points_hash;
  std::string descriptors_hash;
  std::int64_t point_count = 0;
  std::string keyframes_json;
  std::string created_at;
};

// Written by the job that produced it, before the job succeeds; the lists show only rows
// of succeeded jobs, so a crash between the two never exposes a half-finished result.
struct NewSkinMap {
  Id clinic_id = 0;
  Id patient_id = 0;
  Id visit_id = 0;
  Id job_id = 0;
  BlobRef points;
  BlobRef descriptors;
  std::int64_t point_count = 0;
  std::string keyframes_json = "[]";
};

struct NewVisitTransform {
  Id clinic_id = 0;
  Id from_visit_id = 0;
  Id to_visit_id = 0;
  Id job_id = 0;
  std::string transform_json;  // 16 numbers, row-major, to_visit_from_from_visit
  std::optional<double> residual_mm;
};

struct VisitTransform {
  Id id = 0;
  Id from_visit_id = 0;
  Id to_visit_id = 0;
  Id job_id = 0;
  std::string transform_json;  // 16 numbers, row-major, to_visit_from_from_visit
  std::optional<double> residual_mm;
  std::string created_at;
};

// A stored probe pose to return to at a later visit, with what the probe saw there.
struct NewRealignmentTarget {
  Id visit_id = 0;
  std::string name;
  std::string pose_json;  // {"T_world_image": 16 numbers} in the visit's world frame (mm)
  BlobRef camera_frame;   // PNG
  BlobRef ultrasound;     // PNG
};

struct RealignmentTarget {
  Id id = 0;
  Id clinic_id = 0;
  Id visit_id = 0;
  std::string name;
  std::string pose_json;
  std::string camera_frame_hash;
  std::string ultrasound_hash;
  std::string created_at;
};

}  // namespace skinmap::storage
