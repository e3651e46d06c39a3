#include "engine/io/session_parse.h"

#include <cstdio>
#include <regex>

#include "engine/core/file_util.h"
#include "engine/core/json_fields.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {
namespace {

constexpr const char* kSessionFile = "session.json:";
constexpr const char* kGroundTruthFile = "ground_truth.json:";

std::string line_and_column(const std::string& text, std::size_t byte) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// A 16-number transform that must be rigid; records why not.
std::optional<std::array<double, 16>> read_rigid16(const nlohmann::json& value, const std::string& pointer,
                                                   ProblemList& problems) {
  auto numbers = read_number_array(value, pointer, 16, problems);
  if (!numbers) return std::nullopt;
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = (*numbers)[static_cast<std::size_t>(r * 4 + c)];
  std::string why;
  if (!is_rigid_transform(m, kJsonRigidTolerance, &why)) {
    problems.add(pointer, "expected a rigid transform (rotation and translation): " + why);
    return std::nullopt;
  }
  std::array<double, 16> out{};
  std::copy(numbers->begin(), numbers->end(), out.begin());
  return out;
}

// A bundle-relative file name from JSON; records why it is unsafe.
std::optional<std::string> read_bundle_path(JsonFieldReader& reader, const std::string& key,
                                            Presence presence, ProblemList& problems) {
  auto path = reader.string(key, presence);
  if (!path) return std::nullopt;
  const std::string why = unsafe_relative_path_reason(*path);
  if (!why.empty()) {
    problems.add(reader.pointer_of(key), "refused file name '" + *path + "': " + why +
                                             " (files must lie inside the bundle)");
    return std::nullopt;
  }
  return path;
}

std::optional<CameraBlock> parse_camera(JsonFieldReader& root, const BundleLimits& limits,
                                        ProblemList& problems) {
  const nlohmann::json* node = root.object("camera", Presence::kRequired);
  if (node == nullptr) return std::nullopt;
  JsonFieldReader camera(*node, root.pointer_of("camera"), problems);
  const std::size_t before = problems.size();
  auto width = camera.integer_in("width", Presence::kRequired, 1, limits.max_image_side);
  auto height = camera.integer_in("height", Presence::kRequired, 1, limits.max_image_side);
  auto k = camera.numbers("K", Presence::kRequired, 9);
  auto distortion = camera.numbers("distortion", Presence::kRequired);
  if (k && width && height) {
    check_plausible_intrinsics(*k, static_cast<int>(*width), static_cast<int>(*height), camera.pointer_of("K"),
                               problems);
  }
  if (distortion) check_distortion(*distortion, camera.pointer_of("distortion"), problems);
  if (problems.size() != before || !width || !height || !k || !distortion) return std::nullopt;
  CameraBlock block;
  block.width = static_cast<int>(*width);
  block.height = static_cast<int>(*height);
  std::copy(k->begin(), k->end(), block.K.begin());
  block.distortion = *distortion;
  return block;
}

std::optional<UltrasoundBlock> parse_ultrasound(JsonFieldReader& root, const BundleLimits& limits,
                                                ProblemList& problems) {
  const nlohmann::json* node = root.object("ultrasound", Presence::kRequired);
  if (node == nullptr) return std::nullopt;
  JsonFieldReader us(*node, root.pointer_of("ultrasound"), problems);
  const std::size_t before = problems.size();
  auto width = us.integer_in("width", Presence::kRequired, 1, limits.max_image_side);
  auto height = us.integer_in("height", Presence::kRequired, 1, limits.max_image_side);
  auto spacing = us.numbers("spacing_mm", Presence::kRequired, 2);
  if (spacing) {
    for (std::size_t i = 0; i < 2; ++i) {
      const double s = (*spacing)[i];
      if (!(s > 0.0 && s <= 10.0)) {
        problems.add(json_pointer_append(us.pointer_of("spacing_mm"), i),
                     "expected a pixel spacing in (0, 10] mm, found " + std::to_string(s));
      }
    }
  }
  std::optional<std::array<double, 16>> transform;
  if (const nlohmann::json* t = us.array("T_camera_image", Presence::kRequired)) {
    transform = read_rigid16(*t, us.pointer_of("T_camera_image"), problems);
  }
  if (problems.size() != before || !width || !height || !spacing || !transform) return std::nullopt;
  UltrasoundBlock block;
  block.width = static_cast<int>(*width);
  block.height = static_cast<int>(*height);
  block.spacing_mm = {(*spacing)[0], (*spacing)[1]};
  block.T_camera_image = *transform;
  return block;
}

std::optional<MarkerBlock> parse_marker(JsonFieldReader& root, ProblemList& problems, bool* ok) {
  const nlohmann::json* node = root.object("marker", Presence::kOptional);
  if (node == nullptr) {
    *ok = !root.has("marker");
    return std::nullopt;
  }
  JsonFieldReader marker(*node, root.pointer_of("marker"), problems);
  auto type = marker.string("type", Presence::kRequired);
  auto size = marker.number_in("size_mm", Presence::kRequired, 0.1, 100.0);
  if (type && *type != "square") {
    problems.add(marker.pointer_of("type"), "expected \"square\" (the only marker type in v1), found \"" + *type + "\"");
    type.reset();
  }
  *ok = type && size;
  if (!*ok) return std::nullopt;
  return MarkerBlock{*type, *size};
}

bool parse_frames(JsonFieldReader& root, const BundleLimits& limits, Session& session,
                  ProblemList& problems) {
  const nlohmann::json* frames = root.array("frames", Presence::kRequired);
  if (frames == nullptr) return false;
  const std::string pointer = root.pointer_of("frames");
  if (frames->empty()) {
    problems.add(pointer, "expected at least one frame");
    return false;
  }
  if (frames->size() > limits.max_frames) {
    problems.add(pointer, "has " + std::to_string(frames->size()) + " frames, more than max_frames " +
                              std::to_string(limits.max_frames));
    return false;
  }
  const bool camera_video = !session.camera_video.empty();
  const bool ultrasound_video = !session.ultrasound_video.empty();
  const std::size_t before = problems.size();
  std::optional<double> previous_t;
  session.frames.reserve(frames->size());
  for (std::size_t i = 0; i < frames->size(); ++i) {
    JsonFieldReader frame((*frames)[i], json_pointer_append(pointer, i), problems);
    if (!frame.valid()) continue;
    FrameEntry entry;
    if (auto t = frame.number_in("t", Presence::kRequired, 0.0, 1e7)) {
      if (previous_t && *t < *previous_t) {
        problems.add(frame.pointer_of("t"), "timestamps must not decrease: " + std::to_string(*t) +
                                                " s follows " + std::to_string(*previous_t) + " s");
      }
      previous_t = t;
      entry.t = *t;
    }
    const auto stream = [&](const char* key, bool has_video, const char* video_key, std::string& out) {
      if (has_video) {
        if (frame.has(key)) {
          problems.add(frame.pointer_of(key), std::string("must not name a file when \"") + video_key +
                                                  "\" is given (frames then hold only t)");
        }
        return;
      }
      if (auto file = read_bundle_path(frame, key, Presence::kRequired, problems)) out = *file;
    };
    stream("camera", camera_video, "camera_video", entry.camera_file);
    stream("ultrasound", ultrasound_video, "ultrasound_video", entry.ultrasound_file);
    session.frames.push_back(std::move(entry));
  }
  return problems.size() == before;
}

}  // namespace

std::optional<nlohmann::json> parse_json_text(const std::string& text, const std::string& location,
                                              ProblemList& problems) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    std::string message = e.what();
    // Drop nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 2: " prefix.
    const auto colon = message.find(": ");
    if (colon != std::string::npos) message = message.substr(colon + 2);
    problems.add(location, "not valid JSON at " + line_and_column(text, e.byte == 0 ? 0 : e.byte - 1) +
                               ": " + message);
    return std::nullopt;
  }
}

bool is_iso8601_timestamp(const std::string& text) {
  static const std::regex pattern(
      R"(^(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(\.\d+)?(Z|[+-]\d{2}:\d{2})$)");
  std::smatch m;
  if (!std::regex_match(text, m, pattern)) return false;
  const int month = std::stoi(m[2]), day = std::stoi(m[3]);
  const int hour = std::stoi(m[4]), minute = std::stoi(m[5]), second = std::stoi(m[6]);
  return month >= 1 && month <= 12 && day >= 1 && day <= 31 && hour <= 23 && minute <= 59 && second <= 60;
}

std::optional<Session> parse_session(const nlohmann::json& document, const BundleLimits& limits,
                                     ProblemList& problems) {
  JsonFieldReader root(document, kSessionFile, problems);
  if (!root.valid()) return std::nullopt;
  const std::size_t before = problems.size();
  if (auto format = root.string("format", Presence::kRequired); format && *format != kSessionFormat) {
    problems.add(root.pointer_of("format"), std::string("expected \"") + kSessionFormat + "\", found \"" + *format + "\"");
  }
  if (auto version = root.integer_in("version", Presence::kRequired, 0, 1000000);
      version && *version != kSessionVersion) {
    problems.add(root.pointer_of("version"), "unsupported version " + std::to_string(*version) +
                                                 "; this build reads version " + std::to_string(kSessionVersion));
  }
  Session session;
  session.session_id = root.string("session_id", Presence::kOptional).value_or("");
  session.patient_id = root.string("patient_id", Presence::kOptional).value_or("");
  session.body_site = root.string("body_site", Presence::kOptional).value_or("");
  if (auto acquired = root.string("acquired_at", Presence::kOptional)) {
    if (is_iso8601_timestamp(*acquired)) {
      session.acquired_at = *acquired;
    } else {
      problems.add(root.pointer_of("acquired_at"),
                   "expected an ISO 8601 date-time like 2026-12-13T10:00:00Z, found \"" + *acquired + "\"");
    }
  }
  auto camera = parse_camera(root, limits, problems);
  auto ultrasound = parse_ultrasound(root, limits, problems);
  bool marker_ok = true;
  session.marker = parse_marker(root, problems, &marker_ok);
  session.camera_video = read_bundle_path(root, "camera_video", Presence::kOptional, problems).value_or("");
  session.ultrasound_video = read_bundle_path(root, "ultrasound_video", Presence::kOptional, problems).value_or("");
  parse_frames(root, limits, session, problems);
  if (problems.size() != before || !camera || !ultrasound || !marker_ok) return std::nullopt;
  session.camera = *camera;
  session.ultrasound = *ultrasound;
  return session;
}

std::optional<GroundTruth> parse_ground_truth(const nlohmann::json& document, std::size_t frame_count,
                                              ProblemList& problems) {
  JsonFieldReader root(document, kGroundTruthFile, problems);
  if (!root.valid()) return std::nullopt;
  const std::size_t before = problems.size();
  GroundTruth truth;
  const auto read_poses = [&](const char* key, Presence presence, std::vector<Rigid3>& out) {
    const nlohmann::json* poses = root.array(key, presence);
    if (poses == nullptr) return;
    const std::string pointer = root.pointer_of(key);
    if (poses->size() != frame_count) {
      problems.add(pointer, "expected one transform per frame (" + std::to_string(frame_count) + "), found " +
                                std::to_string(poses->size()));
      return;
    }
    for (std::size_t i = 0; i < poses->size(); ++i) {
      if (auto m = read_rigid16((*poses)[i], json_pointer_append(pointer, i), problems)) {
        out.push_back(Rigid3::from_row_major16(*m, kJsonRigidTolerance));
      }
    }
  };
  read_poses("T_world_camera", Presence::kRequired, truth.world_from_camera);
  read_poses("T_world_image", Presence::kOptional, truth.world_from_image);
  if (const nlohmann::json* inclusions = root.array("inclusions", Presence::kOptional)) {
    for (std::size_t i = 0; i < inclusions->size(); ++i) {
      JsonFieldReader inclusion((*inclusions)[i], json_pointer_append(root.pointer_of("inclusions"), i), problems);
      inclusion.string("type", Presence::kRequired);
      inclusion.numbers("center_mm", Presence::kRequired, 3);
    }
    truth.inclusions = *inclusions;
  }
  for (const auto& [key, value] : document.items()) {
    if (key != "T_world_camera" && key != "T_world_image" && key != "inclusions") truth.extra[key] = value;
  }
  if (problems.size() != before) return std::nullopt;
  return truth;
}

}  // namespace skinmap
