// A scan session as defined by shared/spec/session-format.md (v1), as plain data.
//
// Plain values only (numbers as written in session.json), so storage and the server
// can carry a Session without the engine's maths; camera_model() and
// camera_from_image() turn it into engine types.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/camera/camera_model.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

inline constexpr const char* kSessionFormat = "skinmap-session";
inline constexpr int kSessionVersion = 1;

struct CameraBlock {
  int width = 0;
  int height = 0;
  std::array<double, 9> K{};         // row-major
  std::vector<double> distortion;    // OpenCV [k1, k2, p1, p2, k3]; empty means none
};

struct UltrasoundBlock {
  int width = 0;
  int height = 0;
  std::array<double, 2> spacing_mm{};      // [sx, sy]: pixel (c, r) is at (c*sx, r*sy, 0) mm
  std::array<double, 16> T_camera_image{};  // row-major, image frame -> camera frame
};

struct MarkerBlock {
  std::string type = "square";
  double size_mm = 3.0;
};

struct FrameEntry {
  double t = 0.0;                 // seconds from the session start
  std::string camera_file;        // bundle-relative; empty when the session has a camera video
  std::string ultrasound_file;    // bundle-relative; empty when it has an ultrasound video
};

struct Session {
  std::string session_id;
  std::string patient_id;
  std::string body_site;
  std::string acquired_at;  // ISO 8601
  CameraBlock camera;
  UltrasoundBlock ultrasound;
  std::optional<MarkerBlock> marker;
  std::string camera_video;      // bundle-relative video file, or empty
  std::string ultrasound_video;  // bundle-relative video file, or empty
  std::vector<FrameEntry> frames;
};

CameraModel camera_model(const Session& session);
Rigid3 camera_from_image(const Session& session);

// session.json for a session, with the fields in the spec's order.
nlohmann::json session_to_json(const Session& session);

// ground_truth.json: the simulator's (or an external tracker's) true poses. Fields the
// spec does not define (surface, marker pose, ...) travel in `extra`, unchanged.
struct GroundTruth {
  std::vector<Rigid3> world_from_camera;  // one per frame
  std::vector<Rigid3> world_from_image;   // empty, or one per frame
  nlohmann::json inclusions = nlohmann::json::array();
  nlohmann::json extra = nlohmann::json::object();
};

nlohmann::json ground_truth_to_json(const GroundTruth& truth);

}  // namespace skinmap
