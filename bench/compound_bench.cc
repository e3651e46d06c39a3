// Freehand compounding speed on real frames: PLUS's SpinePhantomFreehand (820x616,
// full frame, no clip) replicated to 399 frames with small pose offsets, at 0.5 mm and
// 0.2 mm, nearest-neighbour and linear splatting with mean compounding, on 1 and 2
// threads, against a straightforward single-threaded splatter measured in the same run
// (a 4x4 transform per pixel, floor/round, bounds checks, float sums). Also STICK hole
// filling at 0.2 mm (IGSIO took 2.6-3.2 s on 2 threads on this machine kind) against
// IGSIO's per-voxel stick search written out straightforwardly, and the peak memory.
// The machine's load average is recorded before and after: shared machines are noisy.
// Each volume's digest (voxels and weights) is checked against the other thread count
// and against the digest the compounder gave before its updates were buffered per row
// (issue 7), so a speed-up that changes one bit shows in the notes.
//
// Frames are decoded once up front: this measures compounding, not zlib.
//
// Usage: bench_compound [--runs R] [--replicas N] [--plus DIR] [--results DIR] [--only CASE]
// --only "NN 0.2 mm" (mode and spacing as in the figure names) runs just that case and no
// hole filling, for profiling; nothing is written then. With it, --threads N runs only N
// threads, --baseline 0 skips the baseline, --phases 1 prints each compounding's split
// (construction, frames, finish).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "bench/harness/bench_report.h"
#include "bench/harness/timing.h"
#include "engine/volume/compounder.h"
#include "engine/volume/hole_filling.h"
#include "engine/volume/output_extent.h"
#include "engine/volume/plus_config.h"
#include "engine/volume/plus_sequence.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;

struct Frames {
  int width = 0, height = 0;
  std::vector<std::vector<std::uint8_t>> pixels;  // the sequence's own frames
  std::vector<Eigen::Matrix4d> poses;             // reference_from_pixel, replicated
  std::vector<int> source;                        // pixels index of each pose
  double input_pixels() const { return double(poses.size()) * width * height; }
};

// Replica r of the sweep is shifted by a fraction of a millimetre and turned by a
// fraction of a degree, like a second pass of a steady hand: the volume grows a little
// and voxels see many frames, as in a real dense sweep.
Frames load(const fs::path& plus, int replicas) {
  const PlusReconstructionConfig config =
      read_plus_config(plus / "configs/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml");
  PlusSequence seq(plus / "sequences/SpinePhantomFreehand.igs.mha");
  Frames f;
  f.width = seq.width();
  f.height = seq.height();
  const auto base = seq.image_to_reference(config.image_to_probe);
  std::vector<std::uint8_t> px;
  while (seq.read_next(px)) f.pixels.push_back(px);
  for (int r = 0; r < replicas; ++r) {
    Eigen::Affine3d offset = Eigen::Affine3d::Identity();
    offset.translate(Eigen::Vector3d(0.15 * std::sin(1.3 * r), 0.12 * std::cos(0.7 * r), 0.05 * r));
    offset.rotate(Eigen::AngleAxisd(0.004 * std::sin(2.1 * r), Eigen::Vector3d(0.3, 0.2, 1.0).normalized()));
    for (std::size_t i = 0; i < base.size(); ++i) {
      if (!base[i]) continue;
      f.poses.push_back(offset.matrix() * *base[i]);
      f.source.push_back(static_cast<int>(i));
    }
  }
  return f;
}

VolumeGrid grid_for(const Frames& f, double spacing) {
  return output_extent_from_frames(f.poses, f.width, f.height, ClipRectangle{}, spacing);
}

// The baseline: what one writes first. Same pixel rules as the Compounder (nearest
// voxel by rounding; linear spreads over the 8 neighbours and drops pixels whose cell
// leaves the grid), so the two produce the same volume.
void baseline(const Frames& f, const VolumeGrid& g, bool linear, std::vector<float>& sum, std::vector<float>& wt) {
  sum.assign(static_cast<std::size_t>(g.voxel_count()), 0.0f);
  wt.assign(sum.size(), 0.0f);
  const Eigen::Matrix4d vw = g.voxel_from_world();
  for (std::size_t n = 0; n < f.poses.size(); ++n) {
    const Eigen::Matrix4d m = vw * f.poses[n];
    const std::uint8_t* px = f.pixels[static_cast<std::size_t>(f.source[n])].data();
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x) {
        const Eigen::Vector4d p = m * Eigen::Vector4d(x, y, 0.0, 1.0);
        const float value = px[static_cast<std::size_t>(y) * f.width + x];
        if (!linear) {
          const int i = static_cast<int>(std::floor(p.x() + 0.5));
          const int j = static_cast<int>(std::floor(p.y() + 0.5));
          const int k = static_cast<int>(std::floor(p.z() + 0.5));
          if (i < 0 || j < 0 || k < 0 || i >= g.dims[0] || j >= g.dims[1] || k >= g.dims[2]) continue;
          const auto v = static_cast<std::size_t>(g.index(i, j, k));
          sum[v] += value;
          wt[v] += 1.0f;
          continue;
        }
        const int i0 = static_cast<int>(std::floor(p.x()));
        const int j0 = static_cast<int>(std::floor(p.y()));
        const int k0 = static_cast<int>(std::floor(p.z()));
        if (i0 < 0 || j0 < 0 || k0 < 0 || i0 + 1 >= g.dims[0] || j0 + 1 >= g.dims[1] || k0 + 1 >= g.dims[2]) continue;
        const double fx = p.x() - i0, fy = p.y() - j0, fz = p.z() - k0;
        for (int c = 0; c < 8; ++c) {
          const int a = c >> 2, b = (c >> 1) & 1, d = c & 1;
          const double w = (a ? fx : 1 - fx) * (b ? fy : 1 - fy) * (d ? fz : 1 - fz);
          const auto v = static_cast<std::size_t>(g.index(i0 + a, j0 + b, k0 + d));
          sum[v] += static_cast<float>(w * value);
          wt[v] += static_cast<float>(w);
        }
      }
  }
}

double now_s() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// With --phases, each compounding prints how its wall time splits (to stderr).
bool print_phases = false;

CompoundedVolume compound(const Frames& f, const VolumeGrid& g, Interpolation interp, int threads) {
  ReconstructionOptions o;
  o.interpolation = interp;
  o.compounding = Compounding::kMean;
  o.threads = threads;
  const double t0 = now_s();
  Compounder c(g, o, f.width, f.height);
  const double t1 = now_s();
  for (std::size_t n = 0; n < f.poses.size(); ++n)
    c.add_frame(f.pixels[static_cast<std::size_t>(f.source[n])].data(), f.poses[n]);
  const double t2 = now_s();
  CompoundedVolume v = c.finish();
  const double t3 = now_s();
  if (print_phases)
    std::fprintf(stderr, "  %d thread(s): construct %.3f s, frames %.3f s, finish %.3f s, total %.3f s, %d B/voxel\n",
                 threads, t1 - t0, t2 - t1, t3 - t2, t3 - t0, v.accumulator_bytes_per_voxel);
  return v;
}

// IGSIO's STICK search per hole, the straightforward way: walk each of the 13 sticks
// outwards until a hit voxel (the engine instead reads distance maps).
constexpr int kSticks[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1},  {1, 1, 0},  {1, 0, 1},
                                {0, 1, 1},  {1, -1, 0}, {1, 0, -1}, {0, 1, -1}, {1, 1, 1},
                                {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};

std::int64_t baseline_sticks(const VolumeGrid& g, std::vector<std::uint8_t>& voxels, const std::vector<std::uint8_t>& hit,
                             int limit) {
  const std::vector<std::uint8_t> in = voxels;
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  std::int64_t filled = 0;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        if (hit[static_cast<std::size_t>(g.index(x, y, z))]) continue;
        double best = 0.0, sum = 0.0, sum_w = 0.0;
        for (const auto& d : kSticks) {
          int ends[2] = {0, 0}, values[2] = {0, 0};
          for (int side = 0; side < 2; ++side) {
            const int sign = side == 0 ? 1 : -1;
            for (int j = 1; j + ends[0] + 1 <= limit; ++j) {
              const int xx = x + sign * j * d[0], yy = y + sign * j * d[1], zz = z + sign * j * d[2];
              if (xx < 0 || yy < 0 || zz < 0 || xx >= nx || yy >= ny || zz >= nz) break;
              const auto w = static_cast<std::size_t>(g.index(xx, yy, zz));
              if (hit[w]) {
                ends[side] = j;
                values[side] = in[w];
                break;
              }
            }
            if (ends[side] == 0) break;
          }
          if (ends[0] == 0 || ends[1] == 0) continue;
          const double total = ends[0] + ends[1] + 1;
          const double weight = 1.0 / (total * std::sqrt(double(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])));
          const double wf = (ends[1] + 1) / total;
          const auto value = static_cast<std::uint8_t>((1.0 - wf) * values[1] + wf * values[0]);
          if (weight > best) {
            best = weight;
            sum = sum_w = 0.0;
          }
          if (weight == best) {
            sum += value * weight;
            sum_w += weight;
          }
        }
        if (sum_w != 0.0) {
          voxels[static_cast<std::size_t>(g.index(x, y, z))] = static_cast<std::uint8_t>(sum / sum_w);
          ++filled;
        }
      }
  return filled;
}

// CPU seconds of the whole process (all threads): on a loaded machine wall time mostly
// measures the other processes; CPU time is closer to what the code costs.
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double load_average() {
  std::ifstream in("/proc/loadavg");
  double one = -1.0;
  in >> one;
  return one;
}

// FNV-1a over the voxels, then the weights' bytes.
std::uint64_t digest(const CompoundedVolume& v) {
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&h](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  mix(v.voxels.data(), v.voxels.size());
  mix(v.weight.data(), v.weight.size() * sizeof(float));
  return h;
}

// Digests of the unbuffered compounder (before issue 7) on this bench's 399 frames, on
// 1 and 2 threads alike.
std::uint64_t previous_digest(double spacing, bool linear) {
  if (spacing == 0.5) return linear ? 0x95b99cdbb435611full : 0x57a87a3eee49a4c9ull;
  if (spacing == 0.2) return linear ? 0xb4d567d43f4d9472ull : 0xf202f55495ed32a8ull;
  return 0;
}

// Fraction of voxels whose grey value (mean, rounded) differs from the baseline's.
double disagreement(const CompoundedVolume& ours, const std::vector<float>& sum, const std::vector<float>& wt) {
  std::int64_t differ = 0;
  for (std::size_t v = 0; v < sum.size(); ++v) {
    const int b = wt[v] > 0 ? static_cast<int>(std::min(255.0f, sum[v] / wt[v]) + 0.5f) : 0;
    differ += std::abs(b - int(ours.voxels[v])) > 1 || ((wt[v] > 0) != (ours.weight[v] > 0));
  }
  return double(differ) / double(sum.size());
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 3;
  int replicas = 19;  // 19 x 21 = 399 frames
  fs::path results = bench::default_results_dir();
  fs::path plus;
  std::string only;
  bool with_baseline = true;
  int only_threads = 0;
  if (const char* shared = std::getenv("SKINMAP_SHARED_DIR")) plus = fs::path(shared) / "data/plus";
  else plus = results.parent_path().parent_path().parent_path() / "shared/data/plus";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--runs") == 0) runs = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--replicas") == 0) replicas = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--plus") == 0) plus = argv[i + 1];
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
    else if (std::strcmp(argv[i], "--only") == 0) only = argv[i + 1];
    else if (std::strcmp(argv[i], "--phases") == 0) print_phases = std::strcmp(argv[i + 1], "0") != 0;
    else if (std::strcmp(argv[i], "--threads") == 0) only_threads = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--baseline") == 0) with_baseline = std::strcmp(argv[i + 1], "0") != 0;
  }
  if (only.empty()) {  // the recorded figures always have every case and baseline
    with_baseline = true;
    only_threads = 0;
  }
  if (runs < 1 || replicas < 1 || !fs::exists(plus / "sequences/SpinePhantomFreehand.igs.mha")) {
    std::fprintf(stderr,
                 "usage: bench_compound [--runs R>=1] [--replicas N>=1] [--plus DIR with sequences/ and configs/] "
                 "[--results DIR] [--only \"NN 0.2 mm\"]\n");
    return 2;
  }
  const Frames frames = load(plus, replicas);
  const double mpx = frames.input_pixels() / 1e6;

  bench::BenchReport report("compound",
                            "Freehand compounding (mean) of PLUS SpinePhantomFreehand, 820x616 full frame, replicated "
                            "with small pose offsets; input pixels per second against a straightforward "
                            "single-threaded splatter, and STICK hole filling.");
  report.set_parameter("frames", static_cast<int>(frames.poses.size()));
  report.set_parameter("frame", std::to_string(frames.width) + "x" + std::to_string(frames.height) + " u8");
  report.set_parameter("runs", runs);
  report.set_parameter("arithmetic", "exact (float sums)");
  report.set_parameter("load_average_1min_at_start", load_average());

  for (double spacing : {0.5, 0.2}) {
    const VolumeGrid g = grid_for(frames, spacing);
    char at[32];
    std::snprintf(at, sizeof at, "%.1f mm", spacing);
    std::printf("%s grid %dx%dx%d, %.0f MiB accumulators\n", at, g.dims[0], g.dims[1], g.dims[2],
                double(Compounder::memory_bytes(g)) / (1 << 20));
    report.add({std::string("accumulators at ") + at, double(Compounder::memory_bytes(g)) / (1 << 20), "MiB", "",
                std::to_string(g.dims[0]) + "x" + std::to_string(g.dims[1]) + "x" + std::to_string(g.dims[2]) +
                    " voxels, 9 bytes each"});
    for (Interpolation interp : {Interpolation::kNearestNeighbor, Interpolation::kLinear}) {
      const std::string mode = interp == Interpolation::kLinear ? "linear" : "NN";
      if (!only.empty() && only != mode + " " + at) continue;
      const std::string base_name = mode + " " + at + ", baseline 1 thread";
      std::vector<float> sum, wt;
      // The baseline is slow in linear mode; one run is enough to be far from noise.
      if (with_baseline) {
        const auto b = bench::time_runs(interp == Interpolation::kLinear ? 1 : runs,
                                        [&] { baseline(frames, g, interp == Interpolation::kLinear, sum, wt); });
        report.add({base_name, mpx / b.median_s, "M px/s", "", "input pixels per second"});
      }
      std::uint64_t one_thread_digest = 0;
      for (int threads : {1, 2}) {
        if (only_threads != 0 && threads != only_threads) continue;
        CompoundedVolume v;
        const double cpu0 = process_cpu_seconds();
        const auto t = bench::time_runs(runs, [&] { v = compound(frames, g, interp, threads); });
        const double cpu = (process_cpu_seconds() - cpu0) / runs;
        const double off = with_baseline ? disagreement(v, sum, wt) : 0.0;
        const std::uint64_t d = digest(v);
        if (threads == 1 || only_threads != 0) one_thread_digest = d;
        const bool same_as_before = d == previous_digest(spacing, interp == Interpolation::kLinear);
        char note[280];
        std::snprintf(note, sizeof note,
                      "input pixels per second; %.4f%% of voxels differ from the baseline by >1; digest %016llx, "
                      "%s 1 thread's, %s the unbuffered compounder's; %d-byte accumulators",
                      100.0 * off, static_cast<unsigned long long>(d),
                      d == one_thread_digest ? "same as" : "DIFFERS from", same_as_before ? "same as" : "DIFFERS from",
                      v.accumulator_bytes_per_voxel);
        if (d != one_thread_digest || !same_as_before)
          std::fprintf(stderr, "%s %s, %d threads: the volume changed (digest %016llx)\n", mode.c_str(), at, threads,
                       static_cast<unsigned long long>(d));
        const std::string name = mode + " " + at + ", " + std::to_string(threads) + " thread" + (threads > 1 ? "s" : "");
        if (with_baseline) report.add_with_ratio({name, mpx / t.median_s, "M px/s", base_name, note});
        else report.add({name, mpx / t.median_s, "M px/s", "", note});
        report.add({name + ", per CPU second", mpx / cpu, "M px/CPU-s", "",
                    "input pixels per CPU second of all threads (mean of the runs)"});
      }
    }
  }

  if (!only.empty()) {
    std::printf("%s\n", report.to_json()["figures"].dump(1).c_str());
    return 0;
  }
  // Hole filling at 0.2 mm on the sequence's own 21 frames, as IGSIO was timed (PLUS's
  // NN_MEAN config fills with STICK, length 9, 1 stick), and on the dense replicated sweep.
  for (int dense = 0; dense < 2; ++dense) {
    Frames f = frames;
    if (!dense) {
      f.poses.resize(frames.pixels.size());
      f.source.resize(frames.pixels.size());
    }
    const VolumeGrid g = grid_for(f, 0.2);
    const CompoundedVolume v = compound(f, g, Interpolation::kNearestNeighbor, 2);
    const std::vector<std::uint8_t> hit = hit_mask(v.weight);
    HoleFillOptions o;
    o.method = HoleFillMethod::kStick;
    o.stick_length = 9;
    o.sticks_to_use = 1;
    const std::string what = dense ? "399 frames" : "21 frames";
    const std::string base_name = "STICK 0.2 mm, " + what + ", baseline search 1 thread";
    std::vector<std::uint8_t> expected = v.voxels;
    std::int64_t base_filled = 0;
    const auto b = bench::time_runs(1, [&] {
      expected = v.voxels;
      base_filled = baseline_sticks(g, expected, hit, o.stick_length);
    });
    report.add({base_name, b.median_s, "s", "", std::to_string(base_filled) + " filled"});
    for (int threads : {1, 2}) {
      HoleFillResult r;
      std::vector<std::uint8_t> voxels;
      const auto t = bench::time_runs(runs, [&] {
        voxels = v.voxels;
        r = fill_holes(g, voxels, hit, o, threads, Progress::none());
      });
      char note[160];
      std::snprintf(note, sizeof note, "%lld holes, %lld filled, %s the baseline's volume; IGSIO: 2.6-3.2 s on 2 threads",
                    static_cast<long long>(r.holes), static_cast<long long>(r.filled),
                    voxels == expected ? "identical to" : "DIFFERS from");
      report.add_with_ratio({"STICK hole filling 0.2 mm, " + what + ", " + std::to_string(threads) + " thread" +
                                 (threads > 1 ? "s" : ""),
                             t.median_s, "s", base_name, note});
    }
  }
  report.set_parameter("load_average_1min_at_end", load_average());
  report.add({"peak resident memory", bench::peak_rss_mib(), "MiB", "",
              "whole benchmark process (decoded frames, the baseline's and the compounder's buffers at 0.2 mm)"});
  report.write(results);
  std::printf("%s\n", report.to_json()["figures"].dump(1).c_str());
  return 0;
}
