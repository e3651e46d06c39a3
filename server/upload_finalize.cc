#include "server/upload_finalize.h"

#include "engine/io/session_bundle.h"
#include "storage/sha256.h"
#include "storage/sqlite_db.h"

namespace fs = std::filesystem;

namespace skinmap::server {
namespace {

nlohmann::json manifest_of(const BundleCheck& check) {
  const Session& s = *check.session;
  return {{"session_id", s.session_id},
          {"patient_id", s.patient_id},
          {"body_site", s.body_site},
          {"acquired_at", s.acquired_at},
          {"frames", s.frames.size()},
          {"camera", {{"width", s.camera.width}, {"height", s.camera.height}, {"video", !s.camera_video.empty()}}},
          {"ultrasound",
           {{"width", s.ultrasound.width}, {"height", s.ultrasound.height}, {"video", !s.ultrasound_video.empty()}}},
          {"marker", s.marker.has_value()},
          {"ground_truth", check.ground_truth.has_value()}};
}

Response reject(App& app, const storage::Upload& upload, const std::string& code, const std::string& message,
                const nlohmann::json& problems) {
  app.store.storage->reject_upload(upload.id, problems.dump());
  std::error_code ec;
  fs::remove(app.upload_part_path(upload.id), ec);
  return error_response(http::status::unprocessable_entity, code, message, {{"problems", problems}});
}

}  // namespace

fs::path upload_bytes_path(App& app, const storage::Upload& upload) {
  const fs::path part = app.upload_part_path(upload.id);
  std::error_code ec;
  if (fs::exists(part, ec)) return part;
  if (upload.received_bytes == upload.declared_size && app.store.blobs->has(upload.declared_sha256)) {
    return app.store.blobs->path_of(upload.declared_sha256);
  }
  return part;
}

std::uint64_t upload_offset(App& app, const storage::Upload& upload) {
  if (upload.state == "ready") return upload.declared_size;
  if (upload.state != "receiving") return 0;
  std::error_code ec;
  const std::uint64_t size = fs::file_size(upload_bytes_path(app, upload), ec);
  return ec ? 0 : size;
}

Response finalize_upload(App& app, const storage::Upload& upload) {
  const fs::path bytes = upload_bytes_path(app, upload);
  const std::string hash = storage::sha256_file_hex(bytes);
  if (hash != upload.declared_sha256) {
    return reject(app, upload, "checksum_mismatch", "the received bytes do not have the declared SHA-256",
                  nlohmann::json::array({{{"location", "upload"},
                                          {"message", "SHA-256 of the received bytes is " + hash + ", declared " +
                                                          upload.declared_sha256}}}));
  }
  BundleOptions options;
  options.scratch_dir = app.store.data_dir / "scratch";
  fs::create_directories(options.scratch_dir);
  options.decode_images = app.options.decode_images_on_upload;
  const BundleCheck check = validate_bundle(bytes, options, Progress::none());
  if (!check.ok()) {
    nlohmann::json problems = nlohmann::json::array();
    for (const Problem& p : check.problems) problems.push_back({{"location", p.location}, {"message", p.message}});
    if (problems.empty()) problems.push_back({{"location", "session.json"}, {"message", "no session found"}});
    return reject(app, upload, "invalid_bundle",
                  "the bundle has " + std::to_string(problems.size()) + " problem" + (problems.size() == 1 ? "" : "s"),
                  problems);
  }
  const nlohmann::json manifest = manifest_of(check);
  const storage::BlobRef blob = bytes == app.upload_part_path(upload.id)
                                    ? app.store.blobs->adopt_file(bytes, hash)
                                    : storage::BlobRef{hash, upload.declared_size};
  const storage::SessionRecord session = app.store.storage->accept_upload(
      upload.id, blob, manifest.dump(), static_cast<std::int64_t>(check.session->frames.size()));
  nlohmann::json job = nullptr;
  if (upload.then_queue) {
    job = job_to_json(app.store.jobs->enqueue(upload.clinic_id, session.id, *upload.then_queue, "{}"));
    app.jobs->notify();
  }
  const storage::Upload done = *app.store.storage->get_upload(upload.clinic_id, upload.id);
  return json_response(http::status::created,
                       {{"upload", upload_to_json(done, done.declared_size)}, {"session", session_to_json(session)}, {"job", job}});
}

}  // namespace skinmap::server
