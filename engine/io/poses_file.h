// poses.json: one pose per input frame, the reconstruction's main output
// (shared/spec/session-format.md, "Reconstruction outputs").
#pragma once

#include <filesystem>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/core/problems.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

enum class PoseScale { kMetric, kArbitrary };

struct FramePose {
  std::size_t index = 0;
  double t = 0.0;
  bool tracked = false;                       // false: no matrices are written
  std::optional<Rigid3> world_from_camera;    // T_world_camera
  std::optional<Rigid3> world_from_image;     // T_world_image
};

struct PosesFile {
  std::vector<FramePose> frames;
  PoseScale scale = PoseScale::kArbitrary;
};

nlohmann::json poses_to_json(const PosesFile& poses);
// Records every problem (location "poses.json:/frames/3/...") and returns nothing if any.
std::optional<PosesFile> poses_from_json(const nlohmann::json& document, ProblemList& problems);

void write_poses_file(const std::filesystem::path& path, const PosesFile& poses);
// Throws Error(kInvalidData) listing every problem.
PosesFile read_poses_file(const std::filesystem::path& path);

}  // namespace skinmap
