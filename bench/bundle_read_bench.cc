// How long checking a session bundle takes, per container, against the floor set by
// decoding its images with OpenCV alone (measured in the same run).
//
// Usage: bench_bundle_read [--frames N] [--runs R] [--results DIR]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/harness/bench_report.h"
#include "bench/harness/timing.h"
#include "engine/io/archive_write.h"
#include "engine/io/session_bundle.h"
#include "engine/io/session_write.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;

// Skin-like camera frames (smooth mottling plus fine grain) and speckle-like
// ultrasound, so PNG sizes and decode times resemble real sessions.
void write_session(const fs::path& dir, int frames) {
  Session header;
  header.camera = {640, 480, {617, 0, 320, 0, 617, 240, 0, 0, 1}, {-0.05, 0, 0, 0, 0}};
  header.ultrasound.width = 300;
  header.ultrasound.height = 400;
  header.ultrasound.spacing_mm = {0.1, 0.1};
  header.ultrasound.T_camera_image = {1, 0, 0, -14.95, 0, 0, -1, 42, 0, 1, 0, 27.5, 0, 0, 0, 1};
  SessionWriter writer(dir, header);
  cv::RNG rng(42);
  cv::Mat mottling(480, 640, CV_32F), grain(480, 640, CV_32F), speckle(400, 300, CV_32F);
  for (int i = 0; i < frames; ++i) {
    rng.fill(mottling, cv::RNG::NORMAL, 0, 1);
    cv::GaussianBlur(mottling, mottling, {0, 0}, 8);
    rng.fill(grain, cv::RNG::NORMAL, 0, 4);
    cv::Mat grey = 150 + 400 * mottling + grain, camera;
    grey.convertTo(grey, CV_8U);
    cv::cvtColor(grey, camera, cv::COLOR_GRAY2BGR);
    rng.fill(speckle, cv::RNG::NORMAL, 0, 1);
    cv::GaussianBlur(speckle, speckle, {0, 0}, 1.2);
    cv::Mat ultrasound;
    cv::Mat(cv::abs(speckle) * 120).convertTo(ultrasound, CV_8U);
    writer.add_frame(0.1 * i, camera, ultrasound);
  }
  writer.finish();
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 100;
  int runs = 3;
  fs::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--frames") == 0) frames = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--runs") == 0) runs = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
  }
  if (frames < 1 || runs < 1) {
    std::fprintf(stderr, "usage: bench_bundle_read [--frames N>=1] [--runs R>=1] [--results DIR]\n");
    return 2;
  }
  char pattern[] = "/tmp/skinmap-bench-XXXXXX";
  const fs::path work = ::mkdtemp(pattern);
  const fs::path session = work / "session";
  write_session(session, frames);
  for (const char* name : {"s.tar", "s.tar.gz", "s.zip"}) {
    write_bundle_archive(session, work / name, archive_format_for(work / name));
  }

  bench::BenchReport report("bundle_read",
                            "Full validation of a session bundle (every frame decoded and checked) per container, "
                            "against decoding the same PNGs with cv::imread alone.");
  report.set_parameter("frames", frames);
  report.set_parameter("camera", "640x480 BGR PNG");
  report.set_parameter("ultrasound", "300x400 grey PNG");
  report.set_parameter("runs", runs);

  // Baseline: the decoding any reader must do, on as many threads as validation uses.
  const auto decode = bench::time_runs(runs, [&] {
    cv::parallel_for_(cv::Range(0, frames), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "%06d.png", i);
        cv::imread((session / "camera" / name).string(), cv::IMREAD_UNCHANGED);
        cv::imread((session / "ultrasound" / name).string(), cv::IMREAD_UNCHANGED);
      }
    });
  });
  report.add({"decode PNGs (baseline)", decode.median_s, "s", "", "cv::imread of every frame, parallel"});

  const auto validate = [&](const fs::path& bundle, bool decode_images) {
    BundleOptions options;
    options.decode_images = decode_images;
    return bench::time_runs(runs, [&] {
      const BundleCheck check = validate_bundle(bundle, options, Progress::none());
      if (!check.ok()) {
        std::fprintf(stderr, "benchmark bundle is invalid:\n%s", check.problems.to_text().c_str());
        std::exit(1);
      }
    });
  };
  const auto folder = validate(session, true);
  report.add_with_ratio({"validate folder", folder.median_s, "s", "decode PNGs (baseline)", ""});
  report.add({"validate folder, frames per second", frames / folder.median_s, "frames/s", "", ""});
  report.add_with_ratio({"validate folder, headers only", validate(session, false).median_s, "s",
                         "decode PNGs (baseline)", ""});
  for (const char* name : {"s.tar", "s.tar.gz", "s.zip"}) {
    report.add_with_ratio({std::string("validate ") + (std::strchr(name, '.') + 1), validate(work / name, true).median_s,
                           "s", "decode PNGs (baseline)", "includes safe extraction to a scratch folder"});
  }
  report.add({"bundle size (tar.gz)", static_cast<double>(fs::file_size(work / "s.tar.gz")) / (1 << 20), "MiB", "", ""});
  report.add({"peak resident memory", bench::peak_rss_mib(), "MiB", "", "whole benchmark process"});
  report.write(results);
  std::printf("%s\n", report.to_json()["figures"].dump(1).c_str());
  fs::remove_all(work);
  return 0;
}
