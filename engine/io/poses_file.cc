#include "engine/io/poses_file.h"

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/core/json_fields.h"
#include "engine/io/session_parse.h"
#include "engine/io/session_write.h"

namespace skinmap {
namespace {

constexpr const char* kLocation = "poses.json:";
constexpr std::uint64_t kMaxPosesBytes = 1ULL << 30;

nlohmann::json matrix(const Rigid3& t) {
  const auto m = t.to_row_major16();
  return std::vector<double>(m.begin(), m.end());
}

std::optional<Rigid3> read_pose(JsonFieldReader& frame, const char* key, ProblemList& problems) {
  auto numbers = frame.numbers(key, Presence::kRequired, 16);
  if (!numbers) return std::nullopt;
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = (*numbers)[static_cast<std::size_t>(i)];
  std::string why;
  if (!is_rigid_transform(m, kJsonRigidTolerance, &why)) {
    problems.add(frame.pointer_of(key), "expected a rigid transform: " + why);
    return std::nullopt;
  }
  return Rigid3::from_matrix4(m, kJsonRigidTolerance);
}

}  // namespace

nlohmann::json poses_to_json(const PosesFile& poses) {
  nlohmann::json frames = nlohmann::json::array();
  for (const FramePose& f : poses.frames) {
    nlohmann::json entry = {{"index", f.index}, {"t", f.t}, {"tracked", f.tracked}};
    if (f.tracked && f.world_from_camera) entry["T_world_camera"] = matrix(*f.world_from_camera);
    if (f.tracked && f.world_from_image) entry["T_world_image"] = matrix(*f.world_from_image);
    frames.push_back(std::move(entry));
  }
  return {{"frames", std::move(frames)}, {"scale", poses.scale == PoseScale::kMetric ? "metric" : "arbitrary"}};
}

std::optional<PosesFile> poses_from_json(const nlohmann::json& document, ProblemList& problems) {
  JsonFieldReader root(document, kLocation, problems);
  if (!root.valid()) return std::nullopt;
  const std::size_t before = problems.size();
  PosesFile poses;
  if (auto scale = root.string("scale", Presence::kRequired)) {
    if (*scale == "metric") poses.scale = PoseScale::kMetric;
    else if (*scale != "arbitrary")
      problems.add(root.pointer_of("scale"), "expected \"metric\" or \"arbitrary\", found \"" + *scale + "\"");
  }
  if (const nlohmann::json* frames = root.array("frames", Presence::kRequired)) {
    for (std::size_t i = 0; i < frames->size(); ++i) {
      JsonFieldReader frame((*frames)[i], json_pointer_append(root.pointer_of("frames"), i), problems);
      if (!frame.valid()) continue;
      FramePose pose;
      if (auto index = frame.integer_in("index", Presence::kRequired, 0, 1LL << 40)) {
        pose.index = static_cast<std::size_t>(*index);
        if (pose.index != i) problems.add(frame.pointer_of("index"), "frames must be in input order, one per frame");
      }
      pose.t = frame.number("t", Presence::kRequired).value_or(0.0);
      const nlohmann::json* tracked = frame.has("tracked") ? &(*frames)[i]["tracked"] : nullptr;
      if (tracked == nullptr || !tracked->is_boolean()) {
        problems.add(frame.pointer_of("tracked"), "expected true or false");
      } else {
        pose.tracked = tracked->get<bool>();
      }
      if (pose.tracked) {
        pose.world_from_camera = read_pose(frame, "T_world_camera", problems);
        pose.world_from_image = read_pose(frame, "T_world_image", problems);
      } else if (frame.has("T_world_camera") || frame.has("T_world_image")) {
        problems.add(frame.pointer_of("tracked"), "an untracked frame must not carry matrices");
      }
      poses.frames.push_back(std::move(pose));
    }
  }
  if (problems.size() != before) return std::nullopt;
  return poses;
}

void write_poses_file(const std::filesystem::path& path, const PosesFile& poses) {
  write_json_file(path, poses_to_json(poses));
}

PosesFile read_poses_file(const std::filesystem::path& path) {
  ProblemList problems;
  auto document = parse_json_text(read_file_limited(path, kMaxPosesBytes), path.string(), problems);
  std::optional<PosesFile> poses;
  if (document) poses = poses_from_json(*document, problems);
  if (!poses) throw Error(ErrorKind::kInvalidData, "read poses", path.string(), problems.to_text());
  return *poses;
}

}  // namespace skinmap
