#include "engine/volume/compounder.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>

#include <Eigen/Geometry>
#include <Eigen/LU>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "engine/core/error.h"
#include "engine/volume/huge_pages.h"
#include "engine/volume/packed_runs.h"
#include "engine/volume/pixel_count_bound.h"
#include "engine/volume/row_runs.h"

namespace skinmap {
namespace {

// IGSIO's fixed-point format: 14 fractional bits in an int.
constexpr int kFixedOne = 1 << 14;
constexpr int kFixedHalf = 1 << 13;
inline int to_fixed(double v) { return static_cast<int>(std::nearbyint(v * kFixedOne)); }
inline int fixed_multiply(int a, int b) { return (a * b + kFixedHalf) >> 14; }

// floor() without a libm call; callers keep |v| far inside int range.
inline int fast_floor(double v) {
  const int i = static_cast<int>(v);
  return i - (v < i ? 1 : 0);
}

// Packed NN mean voxel: pixel count in the top 12 bits, pixel sum in the low 20 (a sum
// of 4095 pixels of 255 still fits), so adding a run's packed (count, sum) is one
// integer add.
constexpr int kCountShift = kPackedCountShift;
constexpr std::uint32_t kSumMask = (std::uint32_t{1} << kCountShift) - 1;
constexpr std::int64_t kMostPackedCount = (std::int64_t{1} << (32 - kCountShift)) - 1;
static_assert(255 * kMostPackedCount <= kSumMask, "a packed sum must not reach the count bits");

inline std::uint32_t load_packed(const float* p) {
  std::uint32_t v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store_packed(float* p, std::uint32_t v) { std::memcpy(p, &v, sizeof v); }

// prefix[k] = sum of row[first .. first + k - 1], k = 0 .. last - first + 1: a run's
// pixel sum is then one subtraction.
inline void row_prefix_sums(const std::uint8_t* row, int first, int last, std::vector<std::uint32_t>& prefix) {
  const std::size_t n = static_cast<std::size_t>(last - first + 2);
  if (prefix.size() < n) prefix.resize(n);
  std::uint32_t sum = 0;
  prefix[0] = 0;
  for (int x = first; x <= last; ++x) prefix[static_cast<std::size_t>(x - first + 1)] = sum += row[x];
}

// How many image rows ahead prefetch_row runs.
constexpr int kPrefetchRows = 3;

constexpr float kAccMultiplier = 256.0f;   // IGSIO ACCUMULATION_MULTIPLIER
constexpr float kAccMaximum = 65535.0f;    // IGSIO ACCUMULATION_MAXIMUM
constexpr float kAccThreshold = 65279.0f;  // IGSIO ACCUMULATION_THRESHOLD

// A frame placed in voxel coordinates: voxel position of pixel (x, y) is
// origin + x * step_x + y * step_y.
struct FramePlacement {
  double origin[3];
  double step_x[3];
  double step_y[3];
  int origin_fixed[3];
  int step_x_fixed[3];
  int step_y_fixed[3];
  std::int64_t origin_run[3];  // 32.32 fixed point (row_runs.h)
  std::int64_t step_x_run[3];
  std::int64_t step_y_run[3];
  double inverse_step_x_run[3];
  int slab_axis = 2;
};

// The voxel box one thread may write: [lo, hi] per axis.
struct Box {
  int lo[3];
  int hi[3];
};

// Runs task(t) for t in [0, n) on n threads (the caller is thread 0) and waits.
class WorkerPool {
 public:
  explicit WorkerPool(int threads) {
    for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { loop(t); });
  }
  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    start_.notify_all();
    for (std::thread& w : workers_) w.join();
  }
  int size() const { return static_cast<int>(workers_.size()) + 1; }

  void run(const std::function<void(int)>& task) {
    if (workers_.empty()) {
      task(0);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = &task;
      pending_ = static_cast<int>(workers_.size());
      ++generation_;
    }
    start_.notify_all();
    task(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    task_ = nullptr;
  }

 private:
  void loop(int index) {
    std::int64_t seen = 0;
    for (;;) {
      const std::function<void(int)>* task = nullptr;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        start_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        task = task_;
      }
      (*task)(index);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        --pending_;
      }
      done_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_;
  std::condition_variable done_;
  const std::function<void(int)>* task_ = nullptr;
  std::int64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
};

}  // namespace

struct Compounder::Impl {
  VolumeGrid grid;
  ReconstructionOptions options;
  int width = 0;
  int height = 0;
  ClipMask mask;
  // Interleaved (value, weight) per voxel: one cache line serves both channels of a
  // voxel, which halves the cache misses of a scattered splat. While `packed`, NN mean
  // instead keeps one packed (count, sum) integer per voxel in the float slots (4 bytes:
  // half the lines a frame touches), as long as `bound` proves no count can pass
  // kMostPackedCount; before a frame that could, widen() converts to the pairs.
  std::vector<float> acc;
  bool packed = false;
  std::unique_ptr<PixelCountBound> bound;
  PackedRowWalk walk = packed_row_walk();
  // Exact mean splats are buffered per image row and applied afterwards (flush): walking
  // the runs, each fresh accumulator line stalled the walk (at 0.2 mm a frame touches
  // ~2 MB of lines, past the 1 MB L2); a tight loop over the row's updates keeps many
  // misses in flight and prefetches ahead. Updates are applied in the order they were
  // made, so every voxel sums its contributions in the same order as unbuffered.
  struct CellAdd {  // NN: one run's sum and pixel count, made float when applied
    std::int64_t cell;  // float offset of the voxel's value in acc
    std::uint32_t sum;
    std::uint32_t count;
  };
  struct CornerAdds {  // linear: one run's sums for the 8 corners of its cell
    std::int64_t cell;  // float offset of corner 0's value in acc
    unsigned corners;   // bit k: corner k lies in the thread's box
    float value[8];     // corner k: x from bit 2, y from bit 1, z from bit 0
    float weight[8];
  };
  // Per-thread scratch: row prefix sums (NN mean), run boundaries, buffered updates (at
  // most one per pixel of a row).
  struct Scratch {
    std::vector<std::uint32_t> prefix;
    std::vector<std::uint64_t> bits;
    std::vector<CellAdd> adds;
    // Packed NN mean runs (packed_runs.h), counted by adds_pending too (one kind per frame).
    std::vector<std::uint32_t> run_voxel;
    std::vector<std::uint32_t> run_start;
    std::uint32_t running = 0;
    std::vector<CornerAdds> corner_adds;
    std::size_t adds_pending = 0;
    std::size_t corners_pending = 0;
  };
  std::vector<Scratch> scratch;
  std::int64_t frames = 0;
  std::unique_ptr<WorkerPool> pool;
  Eigen::Matrix4d voxel_from_world;

  // Columns [first, last] of `span` whose voxel coordinates may fall inside `box`;
  // exact tests follow per pixel. The margin is two voxels: a linear splat reaches one
  // voxel, and IGSIO-compatible positions are fixed-point, up to ~0.05 voxel away from
  // the double positions tested here. With one voxel, a pixel whose fixed-point cell
  // touched a slab while its double position lay just outside was dropped by that
  // slab's thread only, so 1 and 2 threads differed (1 voxel of LN_MEAN on the spine).
  bool restrict_span(const PixelSpan& span, const double row_origin[3], const double step[3], const Box& box,
                     int& first, int& last) const {
    double lo_x = span.begin;
    double hi_x = span.end;
    for (int a = 0; a < 3; ++a) {
      const double lo_c = box.lo[a] - 2.0;
      const double hi_c = box.hi[a] + 2.0;
      if (std::fabs(step[a]) < 1e-12) {
        if (row_origin[a] < lo_c || row_origin[a] > hi_c) return false;
        continue;
      }
      double t0 = (lo_c - row_origin[a]) / step[a];
      double t1 = (hi_c - row_origin[a]) / step[a];
      if (t0 > t1) std::swap(t0, t1);
      lo_x = std::max(lo_x, std::floor(t0) - 1.0);
      hi_x = std::min(hi_x, std::ceil(t1) + 1.0);
      if (lo_x > hi_x) return false;
    }
    first = static_cast<int>(lo_x);
    last = static_cast<int>(hi_x);
    return first <= last;
  }

  // Whether the cell of every pixel in [first, last] lies in `box`. Cells only grow or
  // only shrink along a row, so the ends decide.
  static bool cells_inside(const RowLine& line, int first, int last, const Box& box) {
    for (int a = 0; a < 3; ++a) {
      const int c0 = run_cell(line.at(a, first)), c1 = run_cell(line.at(a, last));
      if (std::min(c0, c1) < box.lo[a] || std::max(c0, c1) > box.hi[a]) return false;
    }
    return true;
  }

  // Narrows [first, last] to the pixels whose cell lies in `box`. Cells only grow or
  // only shrink along a row, so those pixels form one interval, found per axis and
  // bound by bisection on exact integer cells. False when none is left.
  static bool clip_to_box(const RowLine& line, const Box& box, int& first, int& last) {
    // Smallest x in [lo, hi] with pred(x) (false then true along the row), or hi + 1.
    const auto first_true = [](int lo, int hi, const auto& pred) {
      ++hi;
      while (lo < hi) {
        const int mid = lo + (hi - lo) / 2;
        if (pred(mid)) hi = mid;
        else lo = mid + 1;
      }
      return lo;
    };
    for (int a = 0; a < 3 && first <= last; ++a) {
      const auto cell = [&](int x) { return run_cell(line.at(a, x)); };
      if (line.step[a] == 0) {
        if (cell(first) < box.lo[a] || cell(first) > box.hi[a]) return false;
        continue;
      }
      const int f = first, l = last;
      if (line.step[a] > 0) {
        first = first_true(f, l, [&](int x) { return cell(x) >= box.lo[a]; });
        last = first_true(f, l, [&](int x) { return cell(x) > box.hi[a]; }) - 1;
      } else {
        first = first_true(f, l, [&](int x) { return cell(x) <= box.hi[a]; });
        last = first_true(f, l, [&](int x) { return cell(x) < box.lo[a]; }) - 1;
      }
    }
    return first <= last;
  }

  // Short runs (fine grids): finding run ends costs more than computing every pixel's
  // voxel, so runs are found pixel by pixel without branches: each pixel stores the
  // current run's update and the cursor only advances when the voxel changes. Same
  // runs, in the same order, as for_each_run.
  static bool by_pixel(const RowLine& line) {
    std::int64_t major = 0;
    for (int a = 0; a < 3; ++a) major = std::max(major, std::abs(line.step[a]));
    return major * kByPixelRunLength > kRunOne;
  }
  static constexpr int kByPixelRunLength = 4;  // pixels per run below which by_pixel wins
  // Needs room for one update past the row's runs.
  void nn_mean_by_pixel(const std::uint8_t* row, int first, int last, const RowLine& line, CellAdd*& out) const {
    const std::int64_t nx = grid.dims[0], nxy = nx * grid.dims[1];
    std::int64_t q0 = line.at(0, first), q1 = line.at(1, first), q2 = line.at(2, first);
    const std::int64_t s0 = line.step[0], s1 = line.step[1], s2 = line.step[2];
    std::int64_t previous = (q2 >> kRunFracBits) * nxy + (q1 >> kRunFracBits) * nx + (q0 >> kRunFracBits);
    std::uint32_t sum = 0, count = 0;
    CellAdd* o = out;
    for (int x = first; x <= last; ++x) {
      const std::int64_t v = (q2 >> kRunFracBits) * nxy + (q1 >> kRunFracBits) * nx + (q0 >> kRunFracBits);
      q0 += s0;
      q1 += s1;
      q2 += s2;
      const std::uint32_t change = v != previous;
      o->cell = 2 * previous;
      o->sum = sum;
      o->count = count;
      o += change;
      const std::uint32_t keep = change - 1u;  // all ones unless the voxel changed
      sum = (sum & keep) + row[x];
      count = (count & keep) + 1u;
      previous = v;
    }
    o->cell = 2 * previous;
    o->sum = sum;
    o->count = count;
    out = o + 1;
  }

  // Nearest neighbour: each run of pixels rounding to one voxel is summed from the
  // row's prefix sums and written once. Sums of uint8 values are exact integers in
  // float below 2^24 (65793 full-scale pixels in one voxel), so grouping pixels into
  // runs changes no sum.
  template <Compounding C>
  void nn_fixed(const std::uint8_t* row, int first, int last, const RowLine& line, const Box& box,
                Scratch& scratch_space) {
    std::vector<std::uint32_t>& prefix = scratch_space.prefix;
    const std::int64_t nx = grid.dims[0];
    const std::int64_t nxy = nx * grid.dims[1];
    float* a = acc.data();
    if constexpr (C == Compounding::kMean) {
      if (packed) {
        nn_mean_packed(row, first, last, line, box, scratch_space);
        return;
      }
      if (by_pixel(line)) {
        int lo = first, hi = last;
        if (!clip_to_box(line, box, lo, hi)) return;
        CellAdd* out = scratch_space.adds.data() + scratch_space.adds_pending;
        nn_mean_by_pixel(row, lo, hi, line, out);
        scratch_space.adds_pending = static_cast<std::size_t>(out - scratch_space.adds.data());
        return;
      }
      row_prefix_sums(row, first, last, prefix);
    }
    const std::uint32_t* pre = prefix.data();
    // A local cursor: CellAdd's int64 stores may alias adds_pending (a size_t), which
    // would then be reloaded for every run.
    CellAdd* out = scratch_space.adds.data() + scratch_space.adds_pending;
    if constexpr (C == Compounding::kMean) {
      if (cells_inside(line, first, last, box)) {  // most rows: no test per run
        for_each_run(line, first, last, scratch_space.bits, [&](int b, int e, const int* c) {
          out->cell = 2 * (c[2] * nxy + c[1] * nx + c[0]);
          out->sum = pre[e - first] - pre[b - first];
          out->count = static_cast<std::uint32_t>(e - b);
          ++out;
        });
        scratch_space.adds_pending = static_cast<std::size_t>(out - scratch_space.adds.data());
        return;
      }
    }
    for_each_run(line, first, last, scratch_space.bits, [&](int b, int e, const int* c) {
      if (c[0] < box.lo[0] || c[0] > box.hi[0] || c[1] < box.lo[1] || c[1] > box.hi[1] || c[2] < box.lo[2] ||
          c[2] > box.hi[2])
        return;
      if constexpr (C == Compounding::kMean) {
        out->cell = 2 * (c[2] * nxy + c[1] * nx + c[0]);
        out->sum = pre[e - first] - pre[b - first];
        out->count = static_cast<std::uint32_t>(e - b);
        ++out;
        return;
      }
      float* cell = a + 2 * (c[2] * nxy + c[1] * nx + c[0]);
      if constexpr (C == Compounding::kMaximum) {
        int best = 0;
        for (int x = b; x < e; ++x) best = std::max(best, static_cast<int>(row[x]));
        cell[0] = std::max(cell[0], static_cast<float>(best));
      } else {
        cell[0] = static_cast<float>(row[e - 1]);
      }
      cell[1] += static_cast<float>(e - b);
    });
    scratch_space.adds_pending = static_cast<std::size_t>(out - scratch_space.adds.data());
  }

  // nn_mean_by_pixel and the run walk of nn_fixed for packed voxels, as run lists
  // (packed_runs.h).
  void nn_mean_packed(const std::uint8_t* row, int first, int last, const RowLine& line, const Box& box,
                      Scratch& scratch_space) {
    const std::int64_t nx = grid.dims[0], nxy = nx * grid.dims[1];
    std::uint32_t* voxel = scratch_space.run_voxel.data() + scratch_space.adds_pending;
    std::uint32_t* start = scratch_space.run_start.data() + scratch_space.adds_pending;
    if (by_pixel(line)) {
      int lo = first, hi = last;
      if (!clip_to_box(line, box, lo, hi)) return;
      PackedRow r;
      r.pixels = row + lo;
      r.count = hi - lo + 1;
      for (int a = 0; a < 3; ++a) {
        r.q[a] = line.at(a, lo);
        r.step[a] = line.step[a];
      }
      r.nx = static_cast<std::uint32_t>(nx);
      r.nxy = static_cast<std::uint32_t>(nxy);
      scratch_space.adds_pending += walk(r, voxel, start, scratch_space.running);
      return;
    }
    std::vector<std::uint32_t>& prefix = scratch_space.prefix;
    row_prefix_sums(row, first, last, prefix);
    const std::uint32_t* pre = prefix.data();
    std::uint32_t running = scratch_space.running;
    std::size_t k = 0;
    const auto emit = [&](int b, int e, const int* c) {
      voxel[k] = static_cast<std::uint32_t>(c[2] * nxy + c[1] * nx + c[0]);
      start[k] = running;
      running += (static_cast<std::uint32_t>(e - b) << kCountShift) + (pre[e - first] - pre[b - first]);
      ++k;
    };
    if (cells_inside(line, first, last, box)) {
      for_each_run(line, first, last, scratch_space.bits, emit);
    } else {
      for_each_run(line, first, last, scratch_space.bits, [&](int b, int e, const int* c) {
        if (c[0] >= box.lo[0] && c[0] <= box.hi[0] && c[1] >= box.lo[1] && c[1] <= box.hi[1] && c[2] >= box.lo[2] &&
            c[2] <= box.hi[2])
          emit(b, e, c);
      });
    }
    scratch_space.running = running;
    scratch_space.adds_pending += k;
  }

  // flush_adds for packed voxels: run k adds start[k + 1] - start[k].
  void flush_packed(Scratch& scratch_space, std::size_t keep) {
    float* a = acc.data();
    std::uint32_t* voxel = scratch_space.run_voxel.data();
    std::uint32_t* start = scratch_space.run_start.data();
    const std::size_t n = scratch_space.adds_pending;
    if (n <= keep) return;
    start[n] = scratch_space.running;
    const std::size_t apply = n - keep;
    for (std::size_t i = 0; i < apply; ++i) {
      if (i + kAddsAhead < n) __builtin_prefetch(a + voxel[i + kAddsAhead], 1, 3);
      float* cell = a + voxel[i];
      store_packed(cell, load_packed(cell) + (start[i + 1] - start[i]));
    }
    std::copy(voxel + apply, voxel + n, voxel);
    std::copy(start + apply, start + n, start);
    scratch_space.adds_pending = keep;
  }

  // Packed (count, sum) integers to (value, weight) float pairs, in place, from the top
  // down (voxel v's pair lands at or above v, on voxels already read). Exact: packed sums
  // are below 2^24.
  void widen() {
    const std::size_t n = acc.size();
    acc.resize(2 * n);  // within the capacity reserved up front
    for (std::size_t v = n; v-- > 0;) {
      const std::uint32_t p = load_packed(&acc[v]);
      acc[2 * v] = static_cast<float>(p & kSumMask);
      acc[2 * v + 1] = static_cast<float>(p >> kCountShift);
    }
    packed = false;
    bound.reset();
  }

  // Applies the buffered NN updates but the last `keep`, which move to the front: each
  // update's line is prefetched kAddsAhead updates before it is written, across row
  // ends too (flushing whole rows, each row's first lines were fetched cold).
  static constexpr std::size_t kAddsAhead = 192;
  void flush_adds(Scratch& scratch_space, std::size_t keep) {
    float* a = acc.data();
    CellAdd* u = scratch_space.adds.data();
    const std::size_t n = scratch_space.adds_pending;
    if (n <= keep) return;
    const std::size_t apply = n - keep;
    for (std::size_t i = 0; i < apply; ++i) {
      if (i + kAddsAhead < n) __builtin_prefetch(a + u[i + kAddsAhead].cell, 1, 3);
      float* cell = a + u[i].cell;
      cell[0] += static_cast<float>(u[i].sum);
      cell[1] += static_cast<float>(u[i].count);
    }
    std::copy(u + apply, u + n, u);
    scratch_space.adds_pending = keep;
  }

  void flush_corners(Scratch& scratch_space) {
    float* a = acc.data();
    const std::int64_t sx = 2, sy = 2 * static_cast<std::int64_t>(grid.dims[0]), sz = sy * grid.dims[1];
    const std::int64_t offset[8] = {0, sz, sy, sy + sz, sx, sx + sz, sx + sy, sx + sy + sz};
    const CornerAdds* u = scratch_space.corner_adds.data();
    const std::size_t n = scratch_space.corners_pending;
    constexpr std::size_t kAhead = 16;
    for (std::size_t i = 0; i < n; ++i) {
      if (i + kAhead < n) {  // a cell's corners lie on (mostly) 4 lines
        const float* p = a + u[i + kAhead].cell;
        __builtin_prefetch(p, 1, 3);
        __builtin_prefetch(p + sy, 1, 3);
        __builtin_prefetch(p + sz, 1, 3);
        __builtin_prefetch(p + sy + sz, 1, 3);
      }
      float* base = a + u[i].cell;
      const unsigned corners = u[i].corners;
      for (int k = 0; k < 8; ++k) {
        if (!(corners >> k & 1u)) continue;
        float* cell = base + offset[k];
        cell[0] += u[i].value[k];
        cell[1] += u[i].weight[k];
      }
    }
    scratch_space.corners_pending = 0;
  }

  // Linear mean: within a run all pixels share one cell, so its 8 corner sums are
  // gathered in registers and written once. Runs whose cell reaches the volume's edge
  // go pixel by pixel, since there IGSIO's rule drops some of their pixels.
  void linear_mean_fixed(const std::uint8_t* row, int first, int last, const RowLine& line, const Box& box,
                         Scratch& scratch_space) {
    const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
    const std::int64_t sx = 2, sy = 2 * static_cast<std::int64_t>(nx), sz = sy * ny;
    CornerAdds* out = scratch_space.corner_adds.data() + scratch_space.corners_pending;
    for_each_run(line, first, last, scratch_space.bits, [&](int b, int e, const int* c) {
      if (c[0] + 1 < box.lo[0] || c[0] > box.hi[0] || c[1] + 1 < box.lo[1] || c[1] > box.hi[1] ||
          c[2] + 1 < box.lo[2] || c[2] > box.hi[2])
        return;
      if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] + 1 >= nx || c[1] + 1 >= ny || c[2] + 1 >= nz) {
        // These pixels go straight to acc, so what is buffered goes first.
        scratch_space.corners_pending = static_cast<std::size_t>(out - scratch_space.corner_adds.data());
        flush_corners(scratch_space);
        out = scratch_space.corner_adds.data();
        linear_edge_pixels<Compounding::kMean>(row, b, e - 1, line, box);
        return;
      }
      float sv[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      float sw[8] = {0, 0, 0, 0, 0, 0, 0, 0};
#ifdef __SSE2__
      // The 8 corners in two 4-lane registers (corners 0-3, then 4-7), each lane
      // summing its corner in pixel order with the scalar loop's products and no fused
      // multiply-add: the same bits, at a fraction of the instructions.
      __m128 sv_low = _mm_setzero_ps(), sv_high = _mm_setzero_ps();
      __m128 sw_low = _mm_setzero_ps(), sw_high = _mm_setzero_ps();
      for (int x = b; x < e; ++x) {
        const float fx = run_fraction(line.at(0, x));
        const float fy = run_fraction(line.at(1, x));
        const float fz = run_fraction(line.at(2, x));
        const __m128 wy = _mm_set_ps(fy, fy, 1.0f - fy, 1.0f - fy);  // lane k: y from bit 1
        const __m128 wz = _mm_set_ps(fz, 1.0f - fz, fz, 1.0f - fz);  // lane k: z from bit 0
        const __m128 w_low = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(1.0f - fx), wy), wz);
        const __m128 w_high = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(fx), wy), wz);
        const __m128 g = _mm_set1_ps(static_cast<float>(row[x]));
        sv_low = _mm_add_ps(sv_low, _mm_mul_ps(w_low, g));
        sv_high = _mm_add_ps(sv_high, _mm_mul_ps(w_high, g));
        sw_low = _mm_add_ps(sw_low, w_low);
        sw_high = _mm_add_ps(sw_high, w_high);
      }
      _mm_storeu_ps(sv, sv_low);
      _mm_storeu_ps(sv + 4, sv_high);
      _mm_storeu_ps(sw, sw_low);
      _mm_storeu_ps(sw + 4, sw_high);
#else
      for (int x = b; x < e; ++x) {
        const float fx = run_fraction(line.at(0, x));
        const float fy = run_fraction(line.at(1, x));
        const float fz = run_fraction(line.at(2, x));
        const float wx[2] = {1.0f - fx, fx}, wy[2] = {1.0f - fy, fy}, wz[2] = {1.0f - fz, fz};
        const float g = row[x];
        for (int k = 0; k < 8; ++k) {
          const float w = wx[k >> 2] * wy[(k >> 1) & 1] * wz[k & 1];
          sv[k] += w * g;
          sw[k] += w;
        }
      }
#endif
      const bool whole = c[0] >= box.lo[0] && c[0] + 1 <= box.hi[0] && c[1] >= box.lo[1] && c[1] + 1 <= box.hi[1] &&
                         c[2] >= box.lo[2] && c[2] + 1 <= box.hi[2];
      unsigned corners = 0xffu;
      if (!whole) {
        corners = 0;
        for (int k = 0; k < 8; ++k) {
          const int i = c[0] + (k >> 2), j = c[1] + ((k >> 1) & 1), kk = c[2] + (k & 1);
          if (i >= box.lo[0] && i <= box.hi[0] && j >= box.lo[1] && j <= box.hi[1] && kk >= box.lo[2] && kk <= box.hi[2])
            corners |= 1u << k;
        }
      }
      out->cell = c[2] * sz + c[1] * sy + c[0] * sx;
      out->corners = corners;
      for (int k = 0; k < 8; ++k) {
        out->value[k] = sv[k];
        out->weight[k] = sw[k];
      }
      ++out;
    });
    scratch_space.corners_pending = static_cast<std::size_t>(out - scratch_space.corner_adds.data());
  }

  // Linear, pixel by pixel: maximum and latest (whose rule looks at each pixel's own
  // weight), and mean runs at the volume's edge.
  template <Compounding C>
  void linear_edge_pixels(const std::uint8_t* row, int first, int last, const RowLine& line, const Box& box) {
    const int nx = grid.dims[0];
    const int ny = grid.dims[1];
    const int nz = grid.dims[2];
    const std::int64_t nxy = static_cast<std::int64_t>(nx) * ny;
    float* val = acc.data();
    float* wt = acc.data() + 1;
    for (int x = first; x <= last; ++x) {
      const std::int64_t qx = line.at(0, x), qy = line.at(1, x), qz = line.at(2, x);
      const int i0 = run_cell(qx), j0 = run_cell(qy), k0 = run_cell(qz);
      const float fx = run_fraction(qx), fy = run_fraction(qy), fz = run_fraction(qz);
      const int i1 = i0 + (fx != 0.0f);
      const int j1 = j0 + (fy != 0.0f);
      const int k1 = k0 + (fz != 0.0f);
      // Like IGSIO, a pixel is dropped unless all its neighbours are in the volume.
      if (i0 < 0 || j0 < 0 || k0 < 0 || i1 >= nx || j1 >= ny || k1 >= nz) continue;
      const float in = row[x];
      const int ci[2] = {i0, i1};
      const int cj[2] = {j0, j1};
      const int ck[2] = {k0, k1};
      const float wx[2] = {1.0f - fx, fx};
      const float wy[2] = {1.0f - fy, fy};
      const float wz[2] = {1.0f - fz, fz};
      for (int c = 0; c < 8; ++c) {
        const int a = c >> 2, b = (c >> 1) & 1, d = c & 1;
        const float w = wx[a] * wy[b] * wz[d];
        if (w == 0.0f) continue;
        const int i = ci[a], j = cj[b], k = ck[d];
        if (i < box.lo[0] || i > box.hi[0] || j < box.lo[1] || j > box.hi[1] || k < box.lo[2] || k > box.hi[2])
          continue;
        const std::int64_t v = k * nxy + static_cast<std::int64_t>(j) * nx + i;
        if constexpr (C == Compounding::kMean) {
          val[2 * v] += w * in;
          wt[2 * v] += w;
        } else {
          // A pixel in the middle of 8 voxels (weight 1/8 each) still counts for all of
          // them; below that it only counts for nearer voxels (IGSIO's rule).
          if (w < 0.125f) continue;
          if constexpr (C == Compounding::kMaximum) {
            val[2 * v] = std::max(val[2 * v], in);
          } else {
            val[2 * v] = in;
          }
          wt[2 * v] += w;
        }
      }
    }
  }
  template <Compounding C>
  void nn_igsio(const std::uint8_t* row, int first, int last, const int p[3], const int s[3], const Box& box) {
    const int nx = grid.dims[0];
    const std::int64_t nxy = static_cast<std::int64_t>(nx) * grid.dims[1];
    float* val = acc.data();
    float* buf = acc.data() + 1;
    for (int x = first; x <= last; ++x) {
      const int i = (p[0] + x * s[0] + kFixedHalf) >> 14;
      const int j = (p[1] + x * s[1] + kFixedHalf) >> 14;
      const int k = (p[2] + x * s[2] + kFixedHalf) >> 14;
      if (i < box.lo[0] || i > box.hi[0] || j < box.lo[1] || j > box.hi[1] || k < box.lo[2] || k > box.hi[2])
        continue;
      const std::int64_t v = k * nxy + static_cast<std::int64_t>(j) * nx + i;
      const int in = row[x];
      if constexpr (C == Compounding::kMean) {
        const int a = static_cast<int>(buf[2 * v]);
        if (a <= kAccThreshold) {
          const int newa = a + 256;
          val[2 * v] = static_cast<float>((in * 256 + static_cast<int>(val[2 * v]) * a) / newa);
          buf[2 * v] = static_cast<float>(std::min(newa, 65535));
        } else {
          // IGSIO's saturated mode: a recursive filter, truncated to uint8.
          val[2 * v] = static_cast<float>(static_cast<std::uint8_t>(in * (1.0 / 256) + val[2 * v] * (255.0 / 256)));
        }
      } else {
        if constexpr (C == Compounding::kMaximum) {
          val[2 * v] = std::max(val[2 * v], static_cast<float>(in));
        } else {
          val[2 * v] = static_cast<float>(in);
        }
        buf[2 * v] = kAccMultiplier;
      }
    }
  }

  template <Compounding C>
  void linear_igsio(const std::uint8_t* row, int first, int last, const int p[3], const int s[3],
                    const Box& box) {
    const int nx = grid.dims[0];
    const int ny = grid.dims[1];
    const int nz = grid.dims[2];
    const std::int64_t nxy = static_cast<std::int64_t>(nx) * ny;
    float* val = acc.data();
    float* buf = acc.data() + 1;
    for (int x = first; x <= last; ++x) {
      const int px = p[0] + x * s[0];
      const int py = p[1] + x * s[1];
      const int pz = p[2] + x * s[2];
      const int i0 = px >> 14, j0 = py >> 14, k0 = pz >> 14;
      const int fx = px - (i0 << 14), fy = py - (j0 << 14), fz = pz - (k0 << 14);
      const int i1 = i0 + (fx != 0), j1 = j0 + (fy != 0), k1 = k0 + (fz != 0);
      if (i0 < 0 || j0 < 0 || k0 < 0 || i1 >= nx || j1 >= ny || k1 >= nz) continue;
      const int rx = kFixedOne - fx, ry = kFixedOne - fy, rz = kFixedOne - fz;
      const int ryrz = fixed_multiply(ry, rz), ryfz = fixed_multiply(ry, fz);
      const int fyrz = fixed_multiply(fy, rz), fyfz = fixed_multiply(fy, fz);
      const int fdx[8] = {fixed_multiply(rx, ryrz), fixed_multiply(rx, ryfz), fixed_multiply(rx, fyrz),
                          fixed_multiply(rx, fyfz), fixed_multiply(fx, ryrz), fixed_multiply(fx, ryfz),
                          fixed_multiply(fx, fyrz), fixed_multiply(fx, fyfz)};
      // Corner j: x from bit 2, y from bit 1, z from bit 0 (IGSIO's idx[] order).
      const int in = row[x];
      for (int c = 7; c >= 0; --c) {
        const int f = fdx[c];
        if (f == 0) continue;
        const int i = (c & 4) ? i1 : i0, j = (c & 2) ? j1 : j0, k = (c & 1) ? k1 : k0;
        if (i < box.lo[0] || i > box.hi[0] || j < box.lo[1] || j > box.hi[1] || k < box.lo[2] || k > box.hi[2])
          continue;
        const std::int64_t v = k * nxy + static_cast<std::int64_t>(j) * nx + i;
        const std::int64_t a_old = static_cast<std::int64_t>(buf[2 * v]);
        std::int64_t a_fixed = a_old * 64;  // acc / 256 in fixed point
        if constexpr (C == Compounding::kMean) {
          const std::int64_t r = a_fixed;
          a_fixed = f + r;
          const std::int64_t num = static_cast<std::int64_t>(f) * in + r * static_cast<std::int64_t>(val[2 * v]);
          const std::int64_t ratio =
              static_cast<std::int64_t>(std::nearbyint(static_cast<double>(num) / static_cast<double>(a_fixed) * kFixedOne));
          val[2 * v] = static_cast<float>((ratio + kFixedHalf) >> 14);
        } else {
          if (f < 2048) continue;  // weight 0.125 in fixed point
          if constexpr (C == Compounding::kMaximum) {
            if (in <= static_cast<int>(val[2 * v])) continue;
          }
          val[2 * v] = static_cast<float>(in);
          a_fixed = f;
        }
        const std::int64_t newa = a_fixed * 256;  // fixed; value newa / 2^14
        if (newa >= static_cast<std::int64_t>(65535) << 14) {
          buf[2 * v] = kAccMaximum;
        } else {
          buf[2 * v] = static_cast<float>((newa + kFixedHalf) >> 14);
        }
      }
    }
  }

  // Touches, ahead of time, the accumulator cells that row y will splat into. A frame
  // sweeps fresh volume (at 0.2 mm each frame covers ~2 MB of cells, consecutive frames
  // ~8 voxels apart), so without this every new cache line is a stall on memory.
  void prefetch_row(const FramePlacement& f, int y, const Box& box) const {
    if (y >= height) return;
    const RowSpans& spans = mask.rows[static_cast<std::size_t>(y)];
    if (spans.count == 0) return;
    const std::int64_t nx = grid.dims[0], nxy = nx * grid.dims[1];
    constexpr int kEvery = 4;  // pixels; below a cache line of cells at any spacing we use
    std::int64_t q[3], d[3];
    const int begin = spans.spans[0].begin, end = spans.spans[spans.count - 1].end;
    for (int a = 0; a < 3; ++a) {
      q[a] = f.origin_run[a] + y * f.step_y_run[a] + begin * f.step_x_run[a] + kRunOne / 2;
      d[a] = kEvery * f.step_x_run[a];
    }
    const float* a = acc.data();
    for (int x = begin; x <= end; x += kEvery) {
      const int i = run_cell(q[0]), j = run_cell(q[1]), k = run_cell(q[2]);
      if (i >= box.lo[0] && i <= box.hi[0] && j >= box.lo[1] && j <= box.hi[1] && k >= box.lo[2] && k <= box.hi[2])
        __builtin_prefetch(a + 2 * (k * nxy + j * nx + i), 1, 3);
      q[0] += d[0];
      q[1] += d[1];
      q[2] += d[2];
    }
  }

  void paste(const std::uint8_t* pixels, const FramePlacement& f, const Box& box, Scratch& scratch_space) {
    const bool linear = options.interpolation == Interpolation::kLinear;
    const bool igsio = options.arithmetic == Arithmetic::kIgsioCompatible;
    // Buffered updates prefetch their own lines.
    const bool buffered = !igsio && options.compounding == Compounding::kMean;
    // NN rounds to the nearest voxel: floor of the position plus half a voxel.
    const std::int64_t shift = linear ? 0 : kRunOne / 2;
    for (int y = 0; y < height; ++y) {
      const RowSpans& spans = mask.rows[static_cast<std::size_t>(y)];
      if (spans.count == 0) continue;
      const double p[3] = {f.origin[0] + y * f.step_y[0], f.origin[1] + y * f.step_y[1],
                           f.origin[2] + y * f.step_y[2]};
      const int pi[3] = {f.origin_fixed[0] + y * f.step_y_fixed[0], f.origin_fixed[1] + y * f.step_y_fixed[1],
                         f.origin_fixed[2] + y * f.step_y_fixed[2]};
      RowLine line;
      for (int a = 0; a < 3; ++a) {
        line.origin[a] = f.origin_run[a] + y * f.step_y_run[a] + shift;
        line.step[a] = f.step_x_run[a];
        line.inverse_step[a] = f.inverse_step_x_run[a];
      }
      if (!igsio && !buffered) prefetch_row(f, y + kPrefetchRows, box);
      const std::uint8_t* row = pixels + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
      for (int s = 0; s < spans.count; ++s) {
        int first = 0, last = -1;
        if (!restrict_span(spans.spans[s], p, f.step_x, box, first, last)) continue;
        // One body for every compounding mode; the mode stays a template argument so the
        // inner loops are specialised.
        const auto splat = [&](auto mode_constant) {
          constexpr Compounding mode = decltype(mode_constant)::value;
          if (igsio) {
            linear ? linear_igsio<mode>(row, first, last, pi, f.step_x_fixed, box)
                   : nn_igsio<mode>(row, first, last, pi, f.step_x_fixed, box);
          } else if (linear) {
            if constexpr (mode == Compounding::kMean) {
              linear_mean_fixed(row, first, last, line, box, scratch_space);
            } else {
              linear_edge_pixels<mode>(row, first, last, line, box);
            }
          } else {
            nn_fixed<mode>(row, first, last, line, box, scratch_space);
          }
        };
        switch (options.compounding) {
          case Compounding::kMean: splat(std::integral_constant<Compounding, Compounding::kMean>{}); break;
          case Compounding::kMaximum: splat(std::integral_constant<Compounding, Compounding::kMaximum>{}); break;
          case Compounding::kLatest: splat(std::integral_constant<Compounding, Compounding::kLatest>{}); break;
        }
      }
      if (scratch_space.adds_pending > 2 * kAddsAhead)
        packed ? flush_packed(scratch_space, kAddsAhead) : flush_adds(scratch_space, kAddsAhead);
      if (scratch_space.corners_pending != 0) flush_corners(scratch_space);
    }
    packed ? flush_packed(scratch_space, 0) : flush_adds(scratch_space, 0);
  }
};

std::uint64_t Compounder::memory_bytes(const VolumeGrid& grid) {
  return static_cast<std::uint64_t>(std::max<std::int64_t>(0, grid.voxel_count())) *
         (2 * sizeof(float) + sizeof(std::uint8_t));
}

Compounder::Compounder(const VolumeGrid& grid, const ReconstructionOptions& options, int width, int height)
    : impl_(std::make_unique<Impl>()) {
  if (const std::string bad = options.check(); !bad.empty())
    throw Error(ErrorKind::kInvalidArgument, "start compounding", "options", bad);
  if (grid.dims[0] < 1 || grid.dims[1] < 1 || grid.dims[2] < 1)
    throw Error(ErrorKind::kInvalidArgument, "start compounding", "grid", "the output grid has no voxels");
  if (width < 1 || height < 1)
    throw Error(ErrorKind::kInvalidArgument, "start compounding", "frame size", "frames have no pixels");
  const std::uint64_t bytes = memory_bytes(grid);
  if (bytes > options.max_memory_bytes)
    throw Error(ErrorKind::kLimitExceeded, "start compounding",
                "grid " + std::to_string(grid.dims[0]) + "x" + std::to_string(grid.dims[1]) + "x" +
                    std::to_string(grid.dims[2]),
                "needs " + std::to_string(bytes >> 20) + " MiB, above the limit of " +
                    std::to_string(options.max_memory_bytes >> 20) + " MiB; use a coarser spacing or raise the limit");
  Impl& s = *impl_;
  s.grid = grid;
  s.options = options;
  s.width = width;
  s.height = height;
  s.mask = make_clip_mask(width, height, options.clip, options.fan);
  const auto n = static_cast<std::size_t>(grid.voxel_count());
  s.packed = options.interpolation == Interpolation::kNearestNeighbor && options.compounding == Compounding::kMean &&
             options.arithmetic == Arithmetic::kExact && n <= std::numeric_limits<std::uint32_t>::max();
  if (s.packed) s.bound = std::make_unique<PixelCountBound>(grid.dims.data());
  s.acc.reserve(2 * n);
  advise_huge_pages(s.acc.data(), 2 * n * sizeof(float));
  s.acc.assign(s.packed ? n : 2 * n, 0.0f);
  s.scratch.resize(static_cast<std::size_t>(std::max(1, options.threads)));
  for (Impl::Scratch& t : s.scratch) {
    if (s.packed) {  // a row's runs, the walk's 16 spare entries and the final start
      t.run_voxel.resize(static_cast<std::size_t>(width) + 2 * Impl::kAddsAhead + 32);
      t.run_start.resize(t.run_voxel.size());
    }
    t.adds.resize(static_cast<std::size_t>(width) + 2 * Impl::kAddsAhead);
    t.corner_adds.resize(static_cast<std::size_t>(width));
  }
  s.voxel_from_world = grid.voxel_from_world();
  s.pool = std::make_unique<WorkerPool>(options.threads);
}

Compounder::~Compounder() = default;

std::int64_t Compounder::frames_added() const { return impl_->frames; }
const ClipMask& Compounder::mask() const { return impl_->mask; }

void Compounder::add_frame(const std::uint8_t* pixels, const Eigen::Matrix4d& reference_from_pixel) {
  Impl& s = *impl_;
  if (!reference_from_pixel.allFinite())
    throw Error(ErrorKind::kInvalidArgument, "paste frame", "frame " + std::to_string(s.frames),
                "its pose is not finite");
  const Eigen::Matrix4d m = s.voxel_from_world * reference_from_pixel;
  FramePlacement f;
  for (int a = 0; a < 3; ++a) {
    f.step_x[a] = m(a, 0);
    f.step_y[a] = m(a, 1);
    f.origin[a] = m(a, 3);
    f.step_x_fixed[a] = to_fixed(m(a, 0));
    f.step_y_fixed[a] = to_fixed(m(a, 1));
    f.origin_fixed[a] = to_fixed(m(a, 3));
    f.origin_run[a] = to_run_fixed(m(a, 3));
    f.step_x_run[a] = to_run_fixed(m(a, 0));
    f.step_y_run[a] = to_run_fixed(m(a, 1));
    f.inverse_step_x_run[a] = f.step_x_run[a] == 0 ? 0.0 : 1.0 / std::fabs(static_cast<double>(f.step_x_run[a]));
  }
  // Fixed-point positions must fit an int for every pixel; frames that far off the
  // grid cannot contribute anyway.
  const double reach = std::fabs(m(0, 3)) + std::fabs(m(1, 3)) + std::fabs(m(2, 3)) +
                       s.width * (std::fabs(m(0, 0)) + std::fabs(m(1, 0)) + std::fabs(m(2, 0))) +
                       s.height * (std::fabs(m(0, 1)) + std::fabs(m(1, 1)) + std::fabs(m(2, 1)));
  if (reach > 100000.0) {
    ++s.frames;
    return;
  }
  if (s.packed) {
    // The proof that packed counts cannot overflow, extended to this frame, on the
    // fixed-point positions the walk uses (so the bound is exact for them).
    double origin[3], step_x[3], step_y[3];
    for (int a = 0; a < 3; ++a) {
      origin[a] = static_cast<double>(f.origin_run[a]) / static_cast<double>(kRunOne);
      step_x[a] = static_cast<double>(f.step_x_run[a]) / static_cast<double>(kRunOne);
      step_y[a] = static_cast<double>(f.step_y_run[a]) / static_cast<double>(kRunOne);
    }
    const std::int64_t per_voxel = most_pixels_per_voxel(step_x, step_y, s.width, s.height);
    // Coarse grids (more than 15 pixels of a frame in a voxel) walk long runs, where
    // packing measured ~6% slower (0.5 mm on PLUS's spine frames: 42 per frame, the
    // bound failing at frame 359 of 399): floats from the first frame on the grid.
    if ((s.bound->most() == 0 && per_voxel > kMostPackedCount / 256) ||
        s.bound->add(origin, step_x, step_y, s.width, s.height, per_voxel) > kMostPackedCount)
      s.widen();
  }
  // Slabs along the volume axis most parallel to the frame keep threads equally busy.
  const Eigen::Vector3d normal = m.block<3, 1>(0, 0).cross(m.block<3, 1>(0, 1));
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (std::fabs(normal[a]) < std::fabs(normal[axis])) axis = a;
  f.slab_axis = axis;
  const int threads = s.pool->size();
  const int extent = s.grid.dims[axis];
  s.pool->run([&](int t) {
    Box box;
    for (int a = 0; a < 3; ++a) {
      box.lo[a] = 0;
      box.hi[a] = s.grid.dims[a] - 1;
    }
    box.lo[axis] = static_cast<int>(static_cast<std::int64_t>(extent) * t / threads);
    box.hi[axis] = static_cast<int>(static_cast<std::int64_t>(extent) * (t + 1) / threads) - 1;
    if (box.lo[axis] > box.hi[axis]) return;
    s.paste(pixels, f, box, s.scratch[static_cast<std::size_t>(t)]);
  });
  ++s.frames;
}

CompoundedVolume Compounder::finish() {
  Impl& s = *impl_;
  CompoundedVolume out;
  out.grid = s.grid;
  const std::size_t n = s.packed ? s.acc.size() : s.acc.size() / 2;
  // Fresh memory: with 4 KiB pages its page faults took ~75 ms at 0.2 mm (26 MB) under
  // this machine's hypervisor, with 2 MiB pages a few milliseconds.
  out.voxels.reserve(n);
  advise_huge_pages(out.voxels.data(), n);
  out.voxels.assign(n, 0);
  const bool mean_exact = s.options.compounding == Compounding::kMean && s.options.arithmetic == Arithmetic::kExact;
  const bool igsio = s.options.arithmetic == Arithmetic::kIgsioCompatible;
  // Both passes are split over the workers: serial, they were tens of milliseconds at
  // 0.2 mm while splatting ran on both cores. No voxel's result depends on the split.
  const int threads = s.pool->size();
  std::vector<std::int64_t> hits(static_cast<std::size_t>(threads), 0), saturations(hits);
  const auto part = [threads](std::size_t begin, std::size_t end, int t) {
    const std::size_t size = end - begin;
    return std::pair<std::size_t, std::size_t>(begin + size * static_cast<std::size_t>(t) / threads,
                                               begin + size * static_cast<std::size_t>(t + 1) / threads);
  };
  if (s.packed) {
    // Same division as on the float pairs (both sums are exact), the weight written in
    // place of the packed integer.
    s.pool->run([&](int t) {
      const auto [begin, end] = part(0, n, t);
      hits[static_cast<std::size_t>(t)] =
          finish_packed_voxels(s.acc.data() + begin, out.voxels.data() + begin, end - begin);
    });
    for (int t = 0; t < threads; ++t) out.voxels_hit += hits[static_cast<std::size_t>(t)];
    out.accumulator_bytes_per_voxel = 4;
    out.weight = std::move(s.acc);
    return out;
  }
  s.pool->run([&](int t) {
    const auto [begin, end] = part(0, n, t);
    std::int64_t hit = 0, saturated = 0;
    for (std::size_t v = begin; v < end; ++v) {
      const float w = s.acc[2 * v + 1];
      if (w <= 0.0f) continue;
      ++hit;
      if (igsio && w >= kAccMaximum) ++saturated;
      float g = mean_exact ? s.acc[2 * v] / w : s.acc[2 * v];
      g = std::min(255.0f, std::max(0.0f, g));
      out.voxels[v] = static_cast<std::uint8_t>(g + 0.5f);
    }
    hits[static_cast<std::size_t>(t)] = hit;
    saturations[static_cast<std::size_t>(t)] = saturated;
  });
  for (int t = 0; t < threads; ++t) {
    out.voxels_hit += hits[static_cast<std::size_t>(t)];
    out.saturated_voxels += saturations[static_cast<std::size_t>(t)];
  }
  // The weights move to the front of the accumulator buffer, which then becomes
  // out.weight: no second buffer, so the peak stays at 9 bytes per voxel; its spare
  // capacity goes when the result does. Weight v moves from 2v + 1 to v, over the slots
  // of voxel v / 2, whose weight must have moved already: voxels [m, 2m) go after
  // [0, m), each range split over the workers (its reads, from 2m + 1 on, lie past its
  // writes).
  const auto move = [&s](std::size_t begin, std::size_t end) {
    for (std::size_t v = begin; v < end; ++v) s.acc[v] = s.acc[2 * v + 1];
  };
  move(0, 1);
  for (std::size_t m = 1; m < n; m *= 2) {
    const std::size_t end = std::min(2 * m, n);
    if (end - m < (std::size_t{1} << 20)) {
      move(m, end);
      continue;
    }
    s.pool->run([&](int t) {
      const auto [begin, stop] = part(m, end, t);
      move(begin, stop);
    });
  }
  s.acc.resize(n);
  out.weight = std::move(s.acc);
  return out;
}

}  // namespace skinmap
