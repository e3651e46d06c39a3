#include "engine/io/session.h"

#include "engine/io/session_parse.h"

namespace skinmap {
namespace {

nlohmann::json matrix_json(const Rigid3& transform) {
  const auto m = transform.to_row_major16();
  return nlohmann::json(std::vector<double>(m.begin(), m.end()));
}

}  // namespace

CameraModel camera_model(const Session& session) {
  const CameraBlock& c = session.camera;
  return CameraModel::from_k(std::vector<double>(c.K.begin(), c.K.end()), c.distortion, c.width, c.height);
}

Rigid3 camera_from_image(const Session& session) {
  return Rigid3::from_row_major16(session.ultrasound.T_camera_image, kJsonRigidTolerance);
}

nlohmann::json session_to_json(const Session& session) {
  nlohmann::json j = nlohmann::json::object();
  j["format"] = kSessionFormat;
  j["version"] = kSessionVersion;
  if (!session.session_id.empty()) j["session_id"] = session.session_id;
  if (!session.patient_id.empty()) j["patient_id"] = session.patient_id;
  if (!session.body_site.empty()) j["body_site"] = session.body_site;
  if (!session.acquired_at.empty()) j["acquired_at"] = session.acquired_at;
  j["camera"] = {{"width", session.camera.width},
                 {"height", session.camera.height},
                 {"K", session.camera.K},
                 {"distortion", session.camera.distortion}};
  j["ultrasound"] = {{"width", session.ultrasound.width},
                     {"height", session.ultrasound.height},
                     {"spacing_mm", session.ultrasound.spacing_mm},
                     {"T_camera_image", session.ultrasound.T_camera_image}};
  if (session.marker) j["marker"] = {{"type", session.marker->type}, {"size_mm", session.marker->size_mm}};
  if (!session.camera_video.empty()) j["camera_video"] = session.camera_video;
  if (!session.ultrasound_video.empty()) j["ultrasound_video"] = session.ultrasound_video;
  nlohmann::json frames = nlohmann::json::array();
  for (const FrameEntry& f : session.frames) {
    nlohmann::json frame = {{"t", f.t}};
    if (!f.camera_file.empty()) frame["camera"] = f.camera_file;
    if (!f.ultrasound_file.empty()) frame["ultrasound"] = f.ultrasound_file;
    frames.push_back(std::move(frame));
  }
  j["frames"] = std::move(frames);
  return j;
}

nlohmann::json ground_truth_to_json(const GroundTruth& truth) {
  nlohmann::json j = truth.extra.is_object() ? truth.extra : nlohmann::json::object();
  nlohmann::json cameras = nlohmann::json::array();
  for (const Rigid3& t : truth.world_from_camera) cameras.push_back(matrix_json(t));
  j["T_world_camera"] = std::move(cameras);
  if (!truth.world_from_image.empty()) {
    nlohmann::json images = nlohmann::json::array();
    for (const Rigid3& t : truth.world_from_image) images.push_back(matrix_json(t));
    j["T_world_image"] = std::move(images);
  }
  j["inclusions"] = truth.inclusions;
  return j;
}

}  // namespace skinmap
