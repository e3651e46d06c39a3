// report.json: per-frame and whole-session quality figures of a reconstruction.
//
// The spec fixes the subjects (inliers, reprojection error, the scale marker's fit
// residual, timing per stage); the layout below is ours, documented in README.md.
// Figures a stage adds beyond these go into `extra` and survive a round trip.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace skinmap {

struct FrameQuality {
  std::size_t index = 0;
  bool tracked = false;
  int matches = 0;                     // putative correspondences
  int inliers = 0;                     // correspondences consistent with the pose
  double inlier_ratio = 0.0;           // inliers / matches
  double reprojection_error_px = 0.0;  // RMS over inliers
  bool keyframe = false;
};

struct StageTime {
  std::string stage;
  double seconds = 0.0;
};

struct Report {
  std::string method;  // "planar", "slam", ...
  std::string scale;   // "metric" or "arbitrary"
  std::optional<double> marker_fit_residual_mm;
  std::vector<FrameQuality> frames;
  std::vector<StageTime> stages;
  nlohmann::json extra = nlohmann::json::object();
};

nlohmann::json report_to_json(const Report& report);
// Throws Error(kInvalidData) naming the first field that is missing or mistyped.
Report report_from_json(const nlohmann::json& document);

void write_report_file(const std::filesystem::path& path, const Report& report);
Report read_report_file(const std::filesystem::path& path);

}  // namespace skinmap
