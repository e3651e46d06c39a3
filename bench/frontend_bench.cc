// Per-frame tracking front end (grey, CLAHE, SIFT, matching to the previous frame) on
// natural skin at 640x480, one thread, per stage; the naive pipeline (OpenCV grey +
// full-resolution SIFT + brute-force matching) is the baseline measured in the same
// run. Accuracy of each design is the planar tracking error on the same session, so a
// faster design cannot hide a loss.
//
// Usage: bench_frontend [--session DIR] [--results DIR]
#include <chrono>
#include <cstdio>
#include <cstring>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/harness/bench_report.h"
#include "engine/io/session_bundle.h"
#include "engine/planar/planar_tracker.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

struct StageTimes {
  double grey = 0, clahe = 0, sift = 0, match = 0;
  double total() const { return grey + clahe + sift + match; }
};

StageTimes time_design(const std::vector<cv::Mat>& frames, const CameraModel& camera, const FeatureOptions& options) {
  const FeatureExtractor extractor(options, camera);
  StageTimes t;
  FrameFeatures previous;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    auto start = Clock::now();
    const cv::Mat grey = to_grey(frames[i], options.grey);
    t.grey += ms_since(start);
    start = Clock::now();
    const cv::Mat enhanced = enhance_contrast(grey, options.clahe);
    t.clahe += ms_since(start);
    start = Clock::now();
    FrameFeatures features = extractor.extract_prepared(enhanced);
    t.sift += ms_since(start);
    start = Clock::now();
    if (i > 0) match_descriptors(previous.descriptors, features.descriptors, MatchOptions{});
    t.match += ms_since(start);
    previous = std::move(features);
  }
  const double n = static_cast<double>(frames.size());
  return {t.grey / n, t.clahe / n, t.sift / n, t.match / n};
}

double planar_error_mm(SessionBundle& bundle, const FeatureOptions& features) {
  BundleCameraFrames frames(bundle);
  PlanarTrackerOptions options;
  options.features = features;
  options.marker_size_mm = bundle.session().marker ? bundle.session().marker->size_mm : 0.0;
  const auto result = track_planar(frames, camera_model(bundle.session()), options, Progress::none());
  const Rigid3 image = camera_from_image(bundle.session());
  const GroundTruth& truth = *bundle.ground_truth();
  double sum = 0.0;
  int n = 0;
  const Rigid3 est0 = result.frames[0].world_from_camera * image, true0 = truth.world_from_camera[0] * image;
  for (std::size_t i = 0; i < result.frames.size(); ++i) {
    if (!result.frames[i].tracked) continue;
    sum += translation_distance(est0.inverse() * (result.frames[i].world_from_camera * image),
                                true0.inverse() * (truth.world_from_camera[i] * image));
    ++n;
  }
  return n > 0 ? sum / n : 1e9;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session = fs::path(SKINMAP_SOURCE_DIR) / ".." / "shared" / "data" / "sessions" / "plane-natural-linear";
  fs::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--session") == 0) session = argv[i + 1];
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
  }
  cv::setNumThreads(1);  // the target is per core
  SessionBundle bundle = SessionBundle::open(session, {}, Progress::none());
  std::vector<cv::Mat> frames;
  for (std::size_t i = 0; i < std::min<std::size_t>(20, bundle.frame_count()); ++i) frames.push_back(bundle.camera_frame(i));
  const CameraModel camera = camera_model(bundle.session());

  bench::BenchReport report("frontend_speed",
                            "Per-frame tracking front end on natural skin, 640x480, one thread (ms per frame), and the "
                            "planar tracking error each design gives on the same session. Target: 30 fps (33 ms).");
  report.set_parameter("session", session.filename().string());
  report.set_parameter("frames_timed", frames.size());

  // Baseline: the naive pipeline.
  double naive_ms = 0.0;
  {
    const auto sift = cv::SIFT::create();
    cv::Mat previous;
    const auto start = Clock::now();
    for (const cv::Mat& frame : frames) {
      cv::Mat grey, descriptors;
      std::vector<cv::KeyPoint> keypoints;
      cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
      sift->detectAndCompute(grey, cv::noArray(), keypoints, descriptors);
      if (!previous.empty() && descriptors.rows > 1) {
        std::vector<std::vector<cv::DMatch>> knn;
        cv::BFMatcher(cv::NORM_L2).knnMatch(previous, descriptors, knn, 2);
      }
      previous = descriptors;
    }
    naive_ms = ms_since(start) / static_cast<double>(frames.size());
  }
  report.add({"naive pipeline (baseline)", naive_ms, "ms/frame", "", "grey + full SIFT + brute-force kNN"});

  struct Design {
    const char* name;
    double image_scale;
  };
  for (const Design design : {Design{"full resolution", 1.0}, Design{"SIFT at half resolution", 0.5}}) {
    FeatureOptions options;
    options.sift.image_scale = design.image_scale;
    const StageTimes t = time_design(frames, camera, options);
    const std::string n = design.name;
    report.add({n + ": grey (Y of YIQ)", t.grey, "ms/frame", "", ""});
    report.add({n + ": CLAHE", t.clahe, "ms/frame", "", ""});
    report.add({n + ": SIFT", t.sift, "ms/frame", "", ""});
    report.add({n + ": matching", t.match, "ms/frame", "", ""});
    report.add_with_ratio({n + ": total", t.total(), "ms/frame", "naive pipeline (baseline)", ""});
    report.add({n + ": frames per second", 1000.0 / t.total(), "fps", "", ""});
    if (bundle.ground_truth()) {
      report.add({n + ": planar tracking mean error", planar_error_mm(bundle, options), "mm", "",
                  "image poses relative to the first, against ground truth"});
    }
    std::printf("%-24s grey %.1f clahe %.1f sift %.1f match %.1f total %.1f ms (naive %.1f)\n", design.name, t.grey,
                t.clahe, t.sift, t.match, t.total(), naive_ms);
  }
  report.write(results);
  return 0;
}
