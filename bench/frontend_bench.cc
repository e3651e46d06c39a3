// Per-frame tracking front end (grey, CLAHE, features, matching to the previous frame) on
// natural skin at 640x480, one thread, per stage; the naive pipeline (OpenCV grey +
// full-resolution SIFT + brute-force matching) is the baseline measured in the same
// run. Accuracy of each design is the planar tracking error on the same session
// against the full-SIFT front end in the same run, so a faster design cannot hide a
// loss. Sessions: the independent planar sample and simulated planar skin of a light
// and a dark tone.
//
// Usage: bench_frontend [--session DIR] [--frames N] [--length-mm L] [--results DIR]
//   tuning runs: [--tones 14 (simulated tones, one digit each; 0: none)] [--designs 134 (their numbers; the
//   first is always run, it is the accuracy reference)] [--cell-px N] [--min-per-cell N]
//   [--max-new N (keyframe_max_new_points)] [--relink-candidates N (relink_max_candidates)] [--flow-highpass PX (flow_highpass_px)]
//   [--pyramid-levels N (pyramid_levels)] [--baseline-mm MM (the simulated sweeps' first step)]
//   [--print-keyframes 1 (stage figures of each keyframe)]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/harness/bench_report.h"
#include "engine/features/feature_track_front_end.h"
#include "engine/features/thread_cpu_clock.h"
#include "engine/io/session_bundle.h"
#include "engine/planar/planar_tracker.h"
#include "engine/simulation/simulator.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;
// Stage times are the thread's CPU time: the machine is shared, and the budget is one
// core's work. Wall-clock time per frame is reported too.
using Clock = ThreadCpuClock;
using Wall = std::chrono::steady_clock;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }
double ms_since(Wall::time_point t) { return std::chrono::duration<double, std::milli>(Wall::now() - t).count(); }

// One natural-skin session held in memory, with its true image poses.
struct BenchSession {
  std::string name;
  CameraModel camera;
  std::vector<cv::Mat> frames;
  std::vector<Rigid3> world_from_image;  // truth
  Rigid3 camera_from_image;
  double marker_size_mm = 0.0;
};

class MemoryFrames : public CameraFrameSource {
 public:
  explicit MemoryFrames(const std::vector<cv::Mat>& frames) : frames_(frames) {}
  std::size_t size() const override { return frames_.size(); }
  cv::Mat camera_frame(std::size_t index) override { return frames_[index]; }

 private:
  const std::vector<cv::Mat>& frames_;
};

BenchSession load_bundle(const fs::path& dir) {
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  BenchSession s{dir.filename().string(), camera_model(bundle.session()), {}, {}, camera_from_image(bundle.session()),
                 bundle.session().marker ? bundle.session().marker->size_mm : 0.0};
  for (std::size_t i = 0; i < bundle.frame_count(); ++i) {
    s.frames.push_back(bundle.camera_frame(i));
    s.world_from_image.push_back(bundle.ground_truth()->world_from_camera[i] * s.camera_from_image);
  }
  return s;
}

BenchSession simulate_tone(int tone, double length_mm, double baseline_mm) {
  sim::SimulationOptions options;
  options.texture.tone = tone;
  options.path.length_mm = length_mm;
  if (baseline_mm > 0.0) options.path.first_baseline_mm = baseline_mm;
  const sim::SimulatedScene scene(options);
  BenchSession s{"simulated tone " + std::to_string(tone), scene.camera(), {}, {}, scene.camera_from_image(),
                 options.marker_size_mm};
  for (std::size_t i = 0; i < scene.frame_count(); ++i) {
    s.frames.push_back(scene.render_camera(i));
    s.world_from_image.push_back(scene.world_from_image(i));
  }
  return s;
}

// Per-frame stage times of one design.
struct FrameTimes {
  std::vector<double> grey, clahe, features, matching, total, wall;
  std::vector<bool> keyframe;
  void add(double g, double c, double f, double m, bool key, double wall_ms) {
    wall.push_back(wall_ms);
    grey.push_back(g);
    clahe.push_back(c);
    features.push_back(f);
    matching.push_back(m);
    total.push_back(g + c + f + m);
    keyframe.push_back(key);
  }
};

double mean(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
}
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}

FrameTimes time_naive(const std::vector<cv::Mat>& frames) {
  const auto sift = cv::SIFT::create();
  FrameTimes t;
  cv::Mat previous;
  for (const cv::Mat& frame : frames) {
    const auto wall = Wall::now();
    auto start = Clock::now();
    cv::Mat grey, descriptors;
    std::vector<cv::KeyPoint> keypoints;
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    const double g = ms_since(start);
    start = Clock::now();
    sift->detectAndCompute(grey, cv::noArray(), keypoints, descriptors);
    const double f = ms_since(start);
    start = Clock::now();
    if (!previous.empty() && descriptors.rows > 1) {
      std::vector<std::vector<cv::DMatch>> knn;
      cv::BFMatcher(cv::NORM_L2).knnMatch(previous, descriptors, knn, 2);
    }
    t.add(g, 0.0, f, ms_since(start), true, ms_since(wall));
    previous = descriptors;
  }
  return t;
}

FrameTimes time_sift(const std::vector<cv::Mat>& frames, const CameraModel& camera, const FeatureOptions& options) {
  const FeatureExtractor extractor(options, camera);
  FrameTimes t;
  FrameFeatures previous;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto wall = Wall::now();
    auto start = Clock::now();
    const cv::Mat grey = to_grey(frames[i], options.grey);
    const double g = ms_since(start);
    start = Clock::now();
    const cv::Mat enhanced = enhance_contrast(grey, options.clahe);
    const double c = ms_since(start);
    start = Clock::now();
    FrameFeatures features = extractor.extract_prepared(enhanced);
    const double f = ms_since(start);
    start = Clock::now();
    if (i > 0) match_descriptors(previous.descriptors, features.descriptors, MatchOptions{});
    t.add(g, c, f, ms_since(start), true, ms_since(wall));
    previous = std::move(features);
  }
  return t;
}

// Features = flow + keyframe SIFT; matching = keyframe association and re-linking,
// keypoint undistortion, and the correspondences by track id a consumer takes.
FrameTimes time_klt(const std::vector<cv::Mat>& frames, const CameraModel& camera, const FeatureOptions& options,
                    const FeatureTrackOptions& tracking, double& mean_tracks, std::vector<double>& keyframe_areas,
                    bool print_keyframes) {
  FeatureTrackFrontEnd front_end(options, tracking, camera);
  FrameTimes t;
  std::vector<std::int64_t> previous;
  mean_tracks = 0.0;
  for (const cv::Mat& frame : frames) {
    const auto wall = Wall::now();
    TrackedFeatures f = front_end.next(frame);
    const auto start = Clock::now();
    if (!previous.empty()) match_track_ids(previous, f.track_ids);
    t.add(f.grey_ms, f.clahe_ms, f.flow_ms + f.sift_ms + f.describe_ms, f.association_ms + ms_since(start), f.keyframe,
          ms_since(wall));
    if (print_keyframes && f.keyframe) {
      std::printf("  keyframe %zu: area %.2f, %d detected, %d described; %d carried, %d born, %d relinked | flow %.1f "
                  "detect %.1f describe %.1f association %.1f ms\n",
                  t.total.size() - 1, f.sift_area, f.detected, f.described, f.carried, f.born, f.relinked, f.flow_ms,
                  f.sift_ms, f.describe_ms, f.association_ms);
    }
    mean_tracks += static_cast<double>(f.track_ids.size()) / static_cast<double>(frames.size());
    if (f.keyframe) keyframe_areas.push_back(f.sift_area);
    previous = std::move(f.track_ids);
  }
  return t;
}

struct Accuracy {
  double mean_mm = 0.0, max_mm = 0.0;
  int tracked = 0, keyframes = 0;
};

// Image poses relative to the first tracked one against ground truth (thesis 6.3.2).
Accuracy planar_accuracy(const BenchSession& s, const FeatureOptions& features, PlanarFrontEnd front_end,
                         const FeatureTrackOptions& tracking) {
  MemoryFrames frames(s.frames);
  PlanarTrackerOptions options;
  options.features = features;
  options.front_end = front_end;
  options.tracking = tracking;
  options.marker_size_mm = s.marker_size_mm;
  const auto result = track_planar(frames, s.camera, options, Progress::none());
  Accuracy a;
  a.keyframes = result.keyframes;
  std::size_t first = 0;
  while (first < result.frames.size() && !result.frames[first].tracked) ++first;
  if (first == result.frames.size()) return {1e9, 1e9, 0, a.keyframes};
  const Rigid3 est0 = result.frames[first].world_from_camera * s.camera_from_image, true0 = s.world_from_image[first];
  for (std::size_t i = first; i < result.frames.size(); ++i) {
    if (!result.frames[i].tracked) continue;
    const double mm = translation_distance(est0.inverse() * (result.frames[i].world_from_camera * s.camera_from_image),
                                           true0.inverse() * s.world_from_image[i]);
    a.mean_mm += mm;
    a.max_mm = std::max(a.max_mm, mm);
    ++a.tracked;
  }
  a.mean_mm /= a.tracked;
  return a;
}

struct Design {
  std::string name;
  double sift_scale;
  bool klt;
  bool uncovered_only;  // keyframe SIFT only where tracks are missing
};

}  // namespace

int main(int argc, char** argv) {
  fs::path session = fs::path(SKINMAP_SOURCE_DIR) / ".." / "shared" / "data" / "sessions" / "plane-natural-linear";
  fs::path results = bench::default_results_dir();
  std::size_t timed_frames = 40;
  double length_mm = 20.0;
  double baseline_mm = 0.0;  // the simulator's first step (0: its default)
  std::string tones = "14";  // simulated skin tones, one digit each ("0": none)
  UncoveredRegionOptions uncovered;
  std::string design_filter;  // design numbers to run, e.g. "134" (default: all)
  bool print_keyframes = false;
  FeatureTrackOptions tuned;  // the KLT designs' options but for what each design sets
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--session") == 0) session = argv[i + 1];
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
    else if (std::strcmp(argv[i], "--frames") == 0) timed_frames = static_cast<std::size_t>(std::atoi(argv[i + 1]));
    else if (std::strcmp(argv[i], "--length-mm") == 0) length_mm = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--tones") == 0) tones = argv[i + 1];
    else if (std::strcmp(argv[i], "--cell-px") == 0) uncovered.cell_px = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--min-per-cell") == 0) uncovered.min_tracks_per_cell = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--designs") == 0) design_filter = argv[i + 1];
    else if (std::strcmp(argv[i], "--print-keyframes") == 0) print_keyframes = std::atoi(argv[i + 1]) != 0;
    else if (std::strcmp(argv[i], "--max-new") == 0) tuned.keyframe_max_new_points = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--relink-candidates") == 0) tuned.relink_max_candidates = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--flow-highpass") == 0) tuned.flow_highpass_px = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--pyramid-levels") == 0) tuned.pyramid_levels = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--baseline-mm") == 0) baseline_mm = std::atof(argv[i + 1]);
  }
  cv::setNumThreads(1);  // the target is per core

  std::vector<BenchSession> sessions;
  if (fs::exists(session)) sessions.push_back(load_bundle(session));
  for (const char tone : tones)
    if (tone >= '1' && tone <= '4') sessions.push_back(simulate_tone(tone - '0', length_mm, baseline_mm));

  bench::BenchReport report(
      "frontend_speed",
      "Per-frame tracking front end on natural skin, 640x480, one thread (ms of the thread's CPU time per frame: "
      "mean, 95th percentile, worst; keyframe frames included; wall-clock means too), and the planar tracking error each design gives on the same session against the "
      "full-SIFT front end of the same run. Target: 30 fps (33 ms) without losing accuracy. The machine is shared "
      "and was loaded by other builds.");
  report.set_parameter("frames_timed_per_session", timed_frames);
  report.set_parameter("simulated_length_mm", length_mm);
  std::string names;
  for (const auto& s : sessions) names += (names.empty() ? "" : ", ") + s.name;
  report.set_parameter("sessions", names);

  const std::vector<Design> designs = {{"full SIFT every frame", 1.0, false, false},
                                       {"SIFT at half resolution", 0.5, false, false},
                                       {"KLT between full SIFT keyframes", 1.0, true, false},
                                       {"KLT, keyframe SIFT only where tracks are missing", 1.0, true, true},
                                       {"KLT between half-resolution SIFT keyframes", 0.5, true, false}};
  for (const BenchSession& s : sessions) {
    const std::vector<cv::Mat> frames(s.frames.begin(), s.frames.begin() + static_cast<std::ptrdiff_t>(std::min(timed_frames, s.frames.size())));
    const std::string prefix = s.name + ": ";
    const std::string baseline_name = prefix + "naive pipeline (baseline): mean";
    const FrameTimes naive = time_naive(frames);
    report.add({baseline_name, mean(naive.total), "ms/frame", "", "OpenCV grey + full SIFT + brute-force kNN"});
    report.add({prefix + "naive pipeline (baseline): frames per second", 1000.0 / mean(naive.total), "fps", "", ""});
    report.add({prefix + "naive pipeline (baseline): wall-clock mean", mean(naive.wall), "ms/frame", "",
                "elapsed time, including waits for a core on the shared machine"});
    std::printf("%-22s %-44s mean %6.1f ms (%5.1f fps)\n", s.name.c_str(), "naive pipeline (baseline)", mean(naive.total),
                1000.0 / mean(naive.total));
    Accuracy reference;
    for (const Design& d : designs) {
      const char number = static_cast<char>('1' + (&d - designs.data()));
      if (&d != &designs.front() && !design_filter.empty() && design_filter.find(number) == std::string::npos) continue;
      FeatureOptions options;
      options.sift.image_scale = d.sift_scale;
      FeatureTrackOptions tracking = tuned;
      tracking.keyframe_uncovered_only = d.uncovered_only;
      tracking.uncovered = uncovered;
      double tracks = 0.0;
      std::vector<double> areas;
      const FrameTimes t =
          d.klt ? time_klt(frames, s.camera, options, tracking, tracks, areas, print_keyframes) : time_sift(frames, s.camera, options);
      const Accuracy a =
          planar_accuracy(s, options, d.klt ? PlanarFrontEnd::kKlt : PlanarFrontEnd::kSift, tracking);
      if (&d == &designs.front()) reference = a;
      std::vector<double> key_totals;
      for (std::size_t i = 0; i < t.total.size(); ++i)
        if (t.keyframe[i]) key_totals.push_back(t.total[i]);
      const std::string n = prefix + d.name + ": ";
      report.add({n + "grey (Y of YIQ)", mean(t.grey), "ms/frame", "", ""});
      report.add({n + "CLAHE", mean(t.clahe), "ms/frame", "", ""});
      report.add({n + "features", mean(t.features), "ms/frame", "", d.klt ? "Lucas-Kanade + keyframe SIFT" : "SIFT"});
      report.add({n + "matching", mean(t.matching), "ms/frame", "",
                  d.klt ? "keyframe association, undistortion, ids" : "ratio + mutual descriptor matching"});
      report.add_with_ratio({n + "mean", mean(t.total), "ms/frame", baseline_name, ""});
      report.add({n + "95th percentile", percentile(t.total, 0.95), "ms/frame", "", ""});
      report.add({n + "worst frame", percentile(t.total, 1.0), "ms/frame", "", ""});
      const std::vector<double> after_first(t.total.begin() + 1, t.total.end());
      report.add({n + "worst frame after the first", percentile(after_first, 1.0), "ms/frame", "",
                  "the first frame is a whole-image SIFT for every design"});
      report.add({n + "frames per second (mean)", 1000.0 / mean(t.total), "fps", "", ""});
      report.add({n + "wall-clock mean", mean(t.wall), "ms/frame", "",
                  "elapsed time, including waits for a core on the shared machine"});
      report.add({n + "wall-clock worst frame after the first", percentile({t.wall.begin() + 1, t.wall.end()}, 1.0),
                  "ms/frame", "", ""});
      if (d.klt) {
        report.add({n + "keyframe frames: mean", mean(key_totals), "ms/frame", "",
                    std::to_string(key_totals.size()) + " keyframes of " + std::to_string(t.total.size()) + " frames"});
        report.add({n + "tracks per frame", tracks, "tracks", "", ""});
        const std::vector<double> later_areas(areas.begin() + (areas.empty() ? 0 : 1), areas.end());
        report.add({n + "keyframe SIFT area after the first", mean(later_areas), "fraction of the image", "",
                    "mean over " + std::to_string(later_areas.size()) + " keyframes"});
      }
      report.add({n + "planar tracking mean error", a.mean_mm, "mm", "",
                  "image poses relative to the first, against ground truth; " + std::to_string(a.tracked) + " of " +
                      std::to_string(s.frames.size()) + " frames tracked, " + std::to_string(a.keyframes) + " SIFT frames"});
      report.add({n + "planar tracking max error", a.max_mm, "mm", "", ""});
      report.add({n + "planar mean error minus full SIFT's", a.mean_mm - reference.mean_mm, "mm", "",
                  "negative: more accurate than the full-SIFT front end"});
      std::printf("%-22s %-44s grey %.1f clahe %.1f feat %.1f match %.1f | mean %6.1f p95 %6.1f max %6.1f ms (%5.1f fps)"
                  "%s worst-after-first %.1f wall %.1f | planar mean %.3f max %.3f mm, %d/%zu tracked, %d SIFT frames\n",
                  s.name.c_str(), d.name.c_str(), mean(t.grey), mean(t.clahe), mean(t.features), mean(t.matching),
                  mean(t.total), percentile(t.total, 0.95), percentile(t.total, 1.0), 1000.0 / mean(t.total),
                  d.klt ? (" key " + std::to_string(mean(key_totals)).substr(0, 5) + " ms").c_str() : "",
                  percentile(after_first, 1.0), mean(t.wall), a.mean_mm,
                  a.max_mm, a.tracked, s.frames.size(), a.keyframes);
      std::fflush(stdout);
    }
  }
  report.write(results);
  return 0;
}
