// Homography accuracy on the Oxford VGG planar scenes with published ground truth:
// mean and max transfer error of the image corners, for our estimator (seeded RANSAC +
// LM refinement) and for OpenCV's default RANSAC on the same SIFT matches (baseline,
// same run).
//
// Usage: bench_homography [--data DIR] [--results DIR]   (DIR defaults to ../shared/data)
#include <cstdio>
#include <cstring>
#include <fstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bench/harness/bench_report.h"
#include "engine/estimators/homography.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;

cv::Mat read_image(const fs::path& dir, int index) {
  // Colour scenes are .ppm, grey ones (boat) .pgm.
  const fs::path ppm = dir / ("img" + std::to_string(index) + ".ppm");
  const fs::path path = fs::exists(ppm) ? ppm : dir / ("img" + std::to_string(index) + ".pgm");
  return cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
}

struct CornerErrors {
  double mean = 0.0, max = 0.0;
};

CornerErrors corner_errors(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth, cv::Size size) {
  CornerErrors e;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(size.width - 1, 0),
                                   Eigen::Vector2d(0, size.height - 1), Eigen::Vector2d(size.width - 1, size.height - 1)}) {
    const double d = (apply_homography(estimate, c) - apply_homography(truth, c)).norm();
    e.mean += d / 4.0;
    e.max = std::max(e.max, d);
  }
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data = fs::path(SKINMAP_SOURCE_DIR) / ".." / "shared" / "data";
  fs::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--data") == 0) data = argv[i + 1];
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
  }
  if (!fs::exists(data / "oxford")) {
    std::fprintf(stderr, "bench_homography: needs %s (real data; see shared/data/PROVENANCE.md)\n",
                 (data / "oxford").c_str());
    return 1;
  }
  bench::BenchReport report("homography_accuracy",
                            "Corner transfer error (px) against the Oxford VGG ground-truth homographies, img1 to imgN, "
                            "SIFT + ratio test 0.8; ours (seeded RANSAC 2 px + LM) vs OpenCV findHomography RANSAC 3 px "
                            "(baseline) on the same matches. VGG quote ~1 px ground-truth accuracy.");
  const auto sift = cv::SIFT::create();
  for (const char* scene : {"graf", "boat", "bikes", "wall"}) {
    const fs::path dir = data / "oxford" / scene;
    const cv::Mat first = read_image(dir, 1);
    std::vector<cv::KeyPoint> k1;
    cv::Mat d1;
    sift->detectAndCompute(first, cv::noArray(), k1, d1);
    for (int pair = 2; pair <= 6; ++pair) {
      const cv::Mat second = read_image(dir, pair);
      std::vector<cv::KeyPoint> k2;
      cv::Mat d2;
      sift->detectAndCompute(second, cv::noArray(), k2, d2);
      std::vector<std::vector<cv::DMatch>> knn;
      cv::BFMatcher(cv::NORM_L2).knnMatch(d1, d2, knn, 2);
      std::vector<Eigen::Vector2d> src, dst;
      std::vector<cv::Point2f> cv_src, cv_dst;
      for (const auto& m : knn) {
        if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) {
          const cv::Point2f a = k1[static_cast<std::size_t>(m[0].queryIdx)].pt, b = k2[static_cast<std::size_t>(m[0].trainIdx)].pt;
          src.emplace_back(a.x, a.y);
          dst.emplace_back(b.x, b.y);
          cv_src.push_back(a);
          cv_dst.push_back(b);
        }
      }
      Eigen::Matrix3d truth;
      std::ifstream in(dir / ("H1to" + std::to_string(pair) + "p"));
      for (int i = 0; i < 9; ++i) in >> truth(i / 3, i % 3);
      const std::string name = std::string(scene) + " 1-" + std::to_string(pair);
      CornerErrors baseline{1e9, 1e9}, ours{1e9, 1e9};
      const cv::Mat cv_h = cv_src.size() >= 4 ? cv::findHomography(cv_src, cv_dst, cv::RANSAC, 3.0) : cv::Mat();
      if (!cv_h.empty()) {
        Eigen::Matrix3d h;
        for (int i = 0; i < 9; ++i) h(i / 3, i % 3) = cv_h.at<double>(i / 3, i % 3);
        baseline = corner_errors(h, truth, first.size());
      }
      if (const auto estimate = estimate_homography(src, dst, RansacOptions{})) {
        ours = corner_errors(estimate->H, truth, first.size());
      }
      report.add({name + ": OpenCV RANSAC mean (baseline)", baseline.mean, "px", "", std::to_string(src.size()) + " matches"});
      report.add({name + ": ours mean", ours.mean, "px", name + ": OpenCV RANSAC mean (baseline)", ""});
      report.add({name + ": ours max", ours.max, "px", "", ""});
      std::printf("%-10s %5zu matches  baseline mean %7.2f  ours mean %7.2f max %7.2f px\n", name.c_str(), src.size(),
                  baseline.mean, ours.mean, ours.max);
    }
  }
  report.write(results);
  return 0;
}
