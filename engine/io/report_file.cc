#include "engine/io/report_file.h"

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/io/session_write.h"

namespace skinmap {
namespace {

constexpr std::uint64_t kMaxReportBytes = 1ULL << 30;

template <typename T>
T field(const nlohmann::json& object, const char* key, const std::string& where) {
  try {
    return object.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorKind::kInvalidData, "read report", where + "/" + key, e.what());
  }
}

}  // namespace

nlohmann::json report_to_json(const Report& report) {
  nlohmann::json j = report.extra.is_object() ? report.extra : nlohmann::json::object();
  j["method"] = report.method;
  j["scale"] = report.scale;
  j["marker_fit_residual_mm"] = report.marker_fit_residual_mm ? nlohmann::json(*report.marker_fit_residual_mm)
                                                              : nlohmann::json(nullptr);
  nlohmann::json frames = nlohmann::json::array();
  int tracked = 0;
  for (const FrameQuality& f : report.frames) {
    tracked += f.tracked ? 1 : 0;
    frames.push_back({{"index", f.index},
                      {"tracked", f.tracked},
                      {"matches", f.matches},
                      {"inliers", f.inliers},
                      {"inlier_ratio", f.inlier_ratio},
                      {"reprojection_error_px", f.reprojection_error_px},
                      {"keyframe", f.keyframe}});
  }
  j["frames"] = std::move(frames);
  j["frames_tracked"] = tracked;
  nlohmann::json stages = nlohmann::json::array();
  double total = 0.0;
  for (const StageTime& s : report.stages) {
    stages.push_back({{"stage", s.stage}, {"seconds", s.seconds}});
    total += s.seconds;
  }
  j["stages"] = std::move(stages);
  j["total_seconds"] = total;
  return j;
}

Report report_from_json(const nlohmann::json& document) {
  if (!document.is_object()) throw Error(ErrorKind::kInvalidData, "read report", "report.json", "expected an object");
  Report report;
  report.method = field<std::string>(document, "method", "report.json:");
  report.scale = field<std::string>(document, "scale", "report.json:");
  if (document.contains("marker_fit_residual_mm") && !document["marker_fit_residual_mm"].is_null()) {
    report.marker_fit_residual_mm = field<double>(document, "marker_fit_residual_mm", "report.json:");
  }
  const auto& frames = field<nlohmann::json>(document, "frames", "report.json:");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string where = "report.json:/frames/" + std::to_string(i);
    const nlohmann::json& f = frames[i];
    report.frames.push_back({field<std::size_t>(f, "index", where), field<bool>(f, "tracked", where),
                             field<int>(f, "matches", where), field<int>(f, "inliers", where),
                             field<double>(f, "inlier_ratio", where), field<double>(f, "reprojection_error_px", where),
                             field<bool>(f, "keyframe", where)});
  }
  const auto& stages = field<nlohmann::json>(document, "stages", "report.json:");
  for (std::size_t i = 0; i < stages.size(); ++i) {
    const std::string where = "report.json:/stages/" + std::to_string(i);
    report.stages.push_back({field<std::string>(stages[i], "stage", where), field<double>(stages[i], "seconds", where)});
  }
  for (const auto& [key, value] : document.items()) {
    static const char* known[] = {"method", "scale", "marker_fit_residual_mm", "frames",
                                  "frames_tracked", "stages", "total_seconds"};
    if (std::find(std::begin(known), std::end(known), key) == std::end(known)) report.extra[key] = value;
  }
  return report;
}

void write_report_file(const std::filesystem::path& path, const Report& report) {
  write_json_file(path, report_to_json(report));
}

Report read_report_file(const std::filesystem::path& path) {
  try {
    return report_from_json(nlohmann::json::parse(read_file_limited(path, kMaxReportBytes)));
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(ErrorKind::kInvalidData, "read report", path.string(), e.what());
  }
}

}  // namespace skinmap
