// How fast `skinmap simulate` writes the default session (issue 3 asks for 20 frames/s
// on 2 cores), against the floor set by writing the same number of frames of flat
// images with cv::imwrite at the session writer's PNG setting (measured in the same run),
// with the per-stage costs that explain the difference.
//
// Usage: bench_simulate [--runs R] [--results DIR]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bench/harness/bench_report.h"
#include "bench/harness/timing.h"
#include "engine/simulation/simulator.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 3;
  fs::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--runs") == 0) runs = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
  }
  if (runs < 1) {
    std::fprintf(stderr, "usage: bench_simulate [--runs R>=1] [--results DIR]\n");
    return 2;
  }
  char pattern[] = "/tmp/skinmap-bench-XXXXXX";
  const fs::path work = ::mkdtemp(pattern);
  const sim::SimulationOptions options;  // the default session: 80 mm, 154 frames
  const int threads = cv::getNumThreads();

  bench::BenchReport report("simulate",
                            "skinmap simulate writing the default session (natural skin, plane, linear 80 mm path), "
                            "against writing as many flat frames with cv::imwrite.");
  report.set_parameter("runs", runs);
  report.set_parameter("opencv_threads", threads);
  report.set_parameter("frame_workers", static_cast<int>(std::thread::hardware_concurrency()));
  report.set_parameter("camera", "640x480 BGR PNG");
  report.set_parameter("ultrasound", "300x400 grey PNG");

  // Per stage, on one scene: what a frame costs and where.
  const auto setup_start = std::chrono::steady_clock::now();
  const sim::SimulatedScene scene(options);
  const double setup_s = seconds_since(setup_start);
  const std::size_t frames = scene.frame_count();
  report.set_parameter("frames", frames);
  constexpr int kSample = 20;
  cv::Mat camera, ultrasound;
  const auto camera_t = bench::time_runs(runs, [&] {
    for (int i = 0; i < kSample; ++i) camera = scene.render_camera(static_cast<std::size_t>(i) * frames / kSample);
  });
  const auto ultrasound_t = bench::time_runs(runs, [&] {
    for (int i = 0; i < kSample; ++i) {
      ultrasound = scene.render_ultrasound(static_cast<std::size_t>(i) * frames / kSample);
    }
  });
  std::vector<std::uint8_t> bytes;
  const auto encode_t = bench::time_runs(runs, [&] {
    for (int i = 0; i < kSample; ++i) {
      cv::imencode(".png", camera, bytes);
      cv::imencode(".png", ultrasound, bytes);
    }
  });

  // Baseline: the same number of frames of flat images, written one after the other.
  const cv::Mat flat_camera(480, 640, CV_8UC3, cv::Scalar(90, 120, 170));
  const cv::Mat flat_us(400, 300, CV_8U, cv::Scalar(60));
  const auto floor_t = bench::time_runs(runs, [&] {
    const fs::path dir = work / "flat";
    fs::create_directories(dir);
    for (std::size_t i = 0; i < frames; ++i) {
      cv::imwrite((dir / ("c" + std::to_string(i) + ".png")).string(), flat_camera);
      cv::imwrite((dir / ("u" + std::to_string(i) + ".png")).string(), flat_us);
    }
    fs::remove_all(dir);
  });
  report.add({"write flat frames (baseline)", frames / floor_t.median_s, "frames/s", "",
              "cv::imwrite of a flat camera and ultrasound image per frame"});

  // One frame at a time (each frame still uses all OpenCV threads inside), then frames
  // rendered in parallel on all hardware threads (the default), both in this run.
  auto run_simulate = [&](int frame_threads, double& cpu_s) {
    return bench::time_runs(runs, [&] {
      const std::clock_t c0 = std::clock();
      sim::SimulationOptions o = options;
      o.overwrite = true;
      o.threads = frame_threads;
      sim::simulate(o, work / "session", Progress::none());
      cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    });
  };
  double serial_cpu_s = 0.0, cpu_s = 0.0;
  const auto serial_t = run_simulate(1, serial_cpu_s);
  report.add_with_ratio({"simulate default session, one frame at a time", frames / serial_t.median_s, "frames/s",
                         "write flat frames (baseline)", "wall time including the scene setup; --threads 1"});
  const auto simulate_t = run_simulate(0, cpu_s);
  report.add_with_ratio({"simulate default session", frames / simulate_t.median_s, "frames/s",
                         "write flat frames (baseline)",
                         "wall time including the scene setup; frames rendered in parallel (the default)"});
  report.add({"parallel frames speed-up", serial_t.median_s / simulate_t.median_s, "x", "",
              "wall time one frame at a time / in parallel, same run"});
  report.add({"simulate CPU time per frame", 1e3 * cpu_s / frames, "ms", "",
              "all threads, last run, setup included: what a frame costs a loaded machine"});
  report.add({"simulate frames/s CPU-bound on 2 cores", 2.0 * frames / cpu_s, "frames/s", "",
              "derived: 2 cores / CPU time per frame, the rate on an otherwise idle 2-core machine "
              "if both cores were kept busy; the wall-clock figure above is what the shared machine gave"});
  report.add({"scene setup", setup_s, "s", "", "skin texture and phantom built concurrently, gel, rays"});
  report.add({"camera render", 1e3 * camera_t.median_s / kSample, "ms", "", "per frame, all OpenCV threads"});
  report.add({"ultrasound render", 1e3 * ultrasound_t.median_s / kSample, "ms", "", "per frame, all OpenCV threads"});
  report.add({"PNG encode", 1e3 * encode_t.median_s / kSample, "ms", "",
              "per frame, camera + ultrasound, OpenCV's speed-tuned default (level 1, SUB filter, RLE); "
              "overlaps the next frame's rendering"});
  report.add({"scene memory", static_cast<double>(scene.bytes()) / (1 << 20), "MiB", "",
              "texture mip pyramid + phantom speckle tiles"});
  report.add({"peak resident memory", bench::peak_rss_mib(), "MiB", "", "whole benchmark process"});
  report.write(results);
  std::printf("%s\n", report.to_json()["figures"].dump(1).c_str());
  fs::remove_all(work);
  return 0;
}
