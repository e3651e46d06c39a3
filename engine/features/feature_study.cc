#include "engine/features/feature_study.h"

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/estimators/relative_pose.h"

namespace skinmap {
namespace {

void mean_std(const std::vector<double>& values, double& mean, double& stddev) {
  mean = stddev = 0.0;
  if (values.empty()) return;
  for (double v : values) mean += v;
  mean /= static_cast<double>(values.size());
  for (double v : values) stddev += (v - mean) * (v - mean);
  stddev = std::sqrt(stddev / static_cast<double>(values.size()));
}

}  // namespace

std::string FeatureStudyOptions::check() const {
  if (channels.empty()) return "channels must not be empty";
  if (pair_step < 1) return "pair_step must be at least 1";
  if (max_pairs < 1) return "max_pairs must be at least 1";
  if (std::string bad = features.check(); !bad.empty()) return "features." + bad;
  if (std::string bad = matching.check(); !bad.empty()) return "matching." + bad;
  if (std::string bad = ransac.check(); !bad.empty()) return "ransac." + bad;
  return {};
}

std::vector<FeatureStudyRow> run_feature_study(CameraFrameSource& frames, const CameraModel& camera,
                                               const FeatureStudyOptions& options, Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "run feature study", "FeatureStudyOptions", bad);
  }
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t i = 0; i + static_cast<std::size_t>(options.pair_step) < frames.size() &&
                          static_cast<int>(pairs.size()) < options.max_pairs;
       i += static_cast<std::size_t>(options.pair_step)) {
    pairs.emplace_back(i, i + static_cast<std::size_t>(options.pair_step));
  }
  if (pairs.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "run feature study", "pair_step",
                "the session has " + std::to_string(frames.size()) + " frames, too few for pairs " +
                    std::to_string(options.pair_step) + " apart");
  }
  std::vector<bool> clahe_settings = {true};
  if (options.with_and_without_clahe) clahe_settings.push_back(false);
  std::vector<FeatureStudyRow> rows;
  for (GreyChannel channel : options.channels) {
    for (bool clahe : clahe_settings) {
      FeatureStudyRow row;
      row.channel = channel;
      row.clahe = clahe;
      rows.push_back(row);
    }
  }
  std::vector<std::vector<double>> matches(rows.size()), inliers(rows.size()), ratios(rows.size());
  progress.begin("feature study", static_cast<std::int64_t>(pairs.size()));
  for (const auto& [a, b] : pairs) {
    progress.check_cancelled();
    const cv::Mat first = frames.camera_frame(a), second = frames.camera_frame(b);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      FeatureOptions feature_options = options.features;
      feature_options.grey = rows[r].channel;
      feature_options.clahe.enabled = rows[r].clahe;
      const FeatureExtractor extractor(feature_options, camera);
      const FrameFeatures fa = extractor.extract(first), fb = extractor.extract(second);
      const auto m = match_descriptors(fa.descriptors, fb.descriptors, options.matching);
      std::vector<Eigen::Vector2d> pa, pb;
      for (const cv::DMatch& d : m) {
        pa.push_back(fa.undistorted[static_cast<std::size_t>(d.queryIdx)]);
        pb.push_back(fb.undistorted[static_cast<std::size_t>(d.trainIdx)]);
      }
      const auto pose = estimate_relative_pose(pa, pb, camera.K(), options.ransac);
      const double count = static_cast<double>(m.size());
      const double in = pose ? pose->inlier_count : 0.0;
      matches[r].push_back(count);
      inliers[r].push_back(in);
      ratios[r].push_back(count > 0 ? in / count : 0.0);
    }
    progress.advance();
  }
  progress.end();
  for (std::size_t r = 0; r < rows.size(); ++r) {
    rows[r].pairs = static_cast<int>(pairs.size());
    mean_std(matches[r], rows[r].matches_mean, rows[r].matches_std);
    mean_std(inliers[r], rows[r].inliers_mean, rows[r].inliers_std);
    mean_std(ratios[r], rows[r].ratio_mean, rows[r].ratio_std);
  }
  return rows;
}

nlohmann::json feature_study_to_json(const std::vector<FeatureStudyRow>& rows) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : rows) {
    out.push_back({{"channel", to_string(r.channel)}, {"clahe", r.clahe}, {"pairs", r.pairs},
                   {"matches_mean", r.matches_mean}, {"matches_std", r.matches_std},
                   {"inliers_mean", r.inliers_mean}, {"inliers_std", r.inliers_std},
                   {"inlier_ratio_mean", r.ratio_mean}, {"inlier_ratio_std", r.ratio_std}});
  }
  return out;
}

std::string feature_study_table(const std::vector<FeatureStudyRow>& rows) {
  std::string table = "| channel | CLAHE | pairs | correspondences | inliers (5-point, 2 px) | inlier ratio |\n"
                      "|---|---|---:|---:|---:|---:|\n";
  for (const auto& r : rows) {
    char line[200];
    std::snprintf(line, sizeof line, "| %s | %s | %d | %.0f +- %.0f | %.0f +- %.0f | %.3f +- %.3f |\n",
                  to_string(r.channel), r.clahe ? "on" : "off", r.pairs, r.matches_mean, r.matches_std, r.inliers_mean,
                  r.inliers_std, r.ratio_mean, r.ratio_std);
    table += line;
  }
  return table;
}

cv::Mat feature_study_plot(const std::vector<FeatureStudyRow>& rows) {
  const int panel_w = 420, panel_h = 260, margin = 40;
  cv::Mat plot(panel_h + 2 * margin, 3 * panel_w, CV_8UC3, cv::Scalar::all(255));
  double max_matches = 1.0;
  for (const auto& r : rows) max_matches = std::max(max_matches, r.matches_mean + r.matches_std);
  const char* titles[3] = {"correspondences", "inliers", "inlier ratio"};
  const int bar_w = std::max(4, (panel_w - 2 * margin) / static_cast<int>(std::max<std::size_t>(1, rows.size())));
  for (int p = 0; p < 3; ++p) {
    const int x0 = p * panel_w + margin;
    cv::putText(plot, titles[p], {x0, margin - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar::all(0), 1, cv::LINE_AA);
    cv::line(plot, {x0, margin + panel_h}, {x0 + panel_w - 2 * margin, margin + panel_h}, cv::Scalar::all(0));
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const double value = p == 0 ? rows[r].matches_mean : p == 1 ? rows[r].inliers_mean : rows[r].ratio_mean;
      const double scale = p == 2 ? 1.0 : max_matches;
      const int h = static_cast<int>(panel_h * std::clamp(value / scale, 0.0, 1.0));
      const int x = x0 + static_cast<int>(r) * bar_w;
      const cv::Scalar colour = rows[r].clahe ? cv::Scalar(180, 100, 30) : cv::Scalar(60, 160, 240);
      cv::rectangle(plot, {x + 1, margin + panel_h - h}, {x + bar_w - 2, margin + panel_h}, colour, cv::FILLED);
      if (!rows[r].clahe || !(r + 1 < rows.size() && !rows[r + 1].clahe)) {
        cv::putText(plot, to_string(rows[r].channel), {x, margin + panel_h + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar::all(0), 1, cv::LINE_AA);
      }
    }
  }
  cv::putText(plot, "blue: CLAHE on, orange: off", {margin, panel_h + 2 * margin - 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar::all(0), 1, cv::LINE_AA);
  return plot;
}

}  // namespace skinmap
