// One image row walked as runs of consecutive pixels whose voxel positions fall into
// the same voxel cell, so a splat costs one accumulator update per run instead of one
// per pixel (about six pixels per run at 0.5 mm on 0.085 mm pixels).
//
// Positions are 32.32 fixed point. Integer arithmetic is exact, so the cell of pixel x
// is the same whether a row is walked from its first pixel or from the middle (each
// thread starts where its slab begins): runs, and hence results, do not depend on the
// thread count. Run ends are found from the step, not by testing every pixel.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

namespace skinmap {

constexpr int kRunFracBits = 32;
constexpr std::int64_t kRunOne = std::int64_t{1} << kRunFracBits;

inline std::int64_t to_run_fixed(double v) { return std::llround(v * static_cast<double>(kRunOne)); }

// Cell index of a fixed-point position (floor; >> on a negative int64 is arithmetic on
// every compiler we build with).
inline int run_cell(std::int64_t q) { return static_cast<int>(q >> kRunFracBits); }

// Fraction of a fixed-point position within its cell, in [0, 1).
inline float run_fraction(std::int64_t q) {
  return static_cast<float>(static_cast<double>(q & (kRunOne - 1)) * (1.0 / static_cast<double>(kRunOne)));
}

struct RowLine {
  std::int64_t origin[3] = {0, 0, 0};  // fixed-point position of pixel 0
  std::int64_t step[3] = {0, 0, 0};    // per pixel
  double inverse_step[3] = {0, 0, 0};  // 1 / |step|, for the first guess of a run end

  std::int64_t at(int axis, int x) const { return origin[axis] + x * step[axis]; }
};

// Pixels from position q (in cell `cell`) until the position leaves that cell along
// one axis: the smallest t >= 1 with cell(q + t * step) != cell. A double guess,
// then exact integer correction.
inline int pixels_in_cell(std::int64_t q, int cell, std::int64_t step, double inverse_step) {
  constexpr int kFar = 1 << 30;
  if (step == 0) return kFar;
  // Distance to the boundary to cross, and the smallest t with t * |step| reaching it
  // (>= for an upper boundary, > for the lower one, since floor is closed below).
  const bool up = step > 0;
  const std::int64_t abs_step = up ? step : -step;
  const std::int64_t d =
      up ? (static_cast<std::int64_t>(cell) + 1) * kRunOne - q : q - static_cast<std::int64_t>(cell) * kRunOne;
  const double guess = static_cast<double>(d) * inverse_step;
  if (guess > static_cast<double>(kFar)) return kFar;
  std::int64_t t = std::max<std::int64_t>(1, static_cast<std::int64_t>(guess));
  const auto reaches = [&](std::int64_t n) { return up ? n * abs_step >= d : n * abs_step > d; };
  while (!reaches(t)) ++t;
  while (t > 1 && reaches(t - 1)) --t;
  return static_cast<int>(t);
}

// Marks in `bits` (bit x - first) every pixel of [first, last] whose cell along `axis`
// differs from its left neighbour's. Consecutive boundaries are floor(P) or ceil(P)
// pixels apart (P = pixels per voxel), so each costs one multiply and compare.
inline void mark_cell_changes(const RowLine& line, int axis, int first, int last, std::uint64_t* bits) {
  const std::int64_t step = line.step[axis];
  if (step == 0) return;
  // Walking down is walking up the mirrored position -q - 1, which floors to -cell - 1
  // and so changes cell at the same pixels.
  const std::int64_t abs_step = step > 0 ? step : -step;
  const std::int64_t q0 = step > 0 ? line.at(axis, first) : -line.at(axis, first) - 1;
  const std::int64_t n = static_cast<std::int64_t>(last) - first;  // last relative index
  if (abs_step >= kRunOne) {  // a voxel or more per pixel: the cell may change at every pixel
    for (std::int64_t t = 1; t <= n; ++t)
      if (((q0 + t * abs_step) >> kRunFracBits) != ((q0 + (t - 1) * abs_step) >> kRunFracBits))
        bits[t >> 6] |= std::uint64_t{1} << (t & 63);
    return;
  }
  const std::int64_t k = kRunOne / abs_step;  // >= 1
  std::int64_t t = pixels_in_cell(q0, run_cell(q0), abs_step, line.inverse_step[axis]);
  std::int64_t boundary = (static_cast<std::int64_t>(run_cell(q0)) + 1) * kRunOne;
  while (t <= n) {
    bits[t >> 6] |= std::uint64_t{1} << (t & 63);
    boundary += kRunOne;
    t += k + (q0 + (t + k) * abs_step < boundary ? 1 : 0);
  }
}

// Calls run(begin, end, cell) for every maximal run [begin, end) of pixels in
// [first, last] that share one cell (int cell[3]). `bits` is scratch.
//
// The axis the row runs most along changes cell every few pixels; the other two
// rarely. Their changes are marked in `bits` and cut the row into segments; within a
// segment the main axis steps one cell at a time, its next change found by one
// multiply and compare, so a run costs a handful of instructions.
template <class Run>
void for_each_run(const RowLine& line, int first, int last, std::vector<std::uint64_t>& bits, Run&& run) {
  if (first > last) return;
  const int n = last - first + 1;
  int major = 0;
  for (int a = 1; a < 3; ++a)
    if (std::llabs(line.step[a]) > std::llabs(line.step[major])) major = a;
  const std::size_t words = static_cast<std::size_t>(n + 63) / 64;
  if (bits.size() < words) bits.resize(words);
  std::fill(bits.begin(), bits.begin() + static_cast<std::ptrdiff_t>(words), 0);
  const std::int64_t step = line.step[major];
  const std::int64_t abs_step = step > 0 ? step : -step;
  if (abs_step >= kRunOne) {
    // A voxel or more per pixel: every pixel may start a run; no stepping shortcut.
    for (int a = 0; a < 3; ++a) mark_cell_changes(line, a, first, last, bits.data());
  } else {
    for (int a = 0; a < 3; ++a)
      if (a != major) mark_cell_changes(line, a, first, last, bits.data());
  }
  int cell[3] = {run_cell(line.at(0, first)), run_cell(line.at(1, first)), run_cell(line.at(2, first))};
  if (abs_step >= kRunOne || abs_step == 0) {
    // Only the marked changes (of every axis, or of the minor axes when the main one
    // does not move).
    int begin = 0;
    const auto emit = [&](int b, int e) {
      const int x = first + b;
      for (int a = 0; a < 3; ++a) cell[a] = run_cell(line.at(a, x));
      run(x, first + e, static_cast<const int*>(cell));
    };
    for (std::size_t w = 0; w < words; ++w)
      for (std::uint64_t m = bits[w]; m != 0; m &= m - 1) {
        const int b = static_cast<int>(w * 64) + __builtin_ctzll(m);
        emit(begin, b);
        begin = b;
      }
    emit(begin, n);
    return;
  }
  // The main axis in mirrored coordinates (see mark_cell_changes): u0 at pixel
  // `first`, next change at relative pixel t, where u reaches `boundary`.
  const int direction = step > 0 ? 1 : -1;
  const std::int64_t u0 = step > 0 ? line.at(major, first) : -line.at(major, first) - 1;
  const std::int64_t k = kRunOne / abs_step;
  std::int64_t t = pixels_in_cell(u0, run_cell(u0), abs_step, line.inverse_step[major]);
  std::int64_t boundary = (static_cast<std::int64_t>(run_cell(u0)) + 1) * kRunOne;
  int x = 0;                           // relative start of the current run
  const auto segment = [&](int end) {  // runs up to relative pixel `end` (exclusive)
    const auto advance = [&] {
      cell[major] += direction;
      boundary += kRunOne;
      t += k + (u0 + (t + k) * abs_step < boundary ? 1 : 0);
    };
    while (x < end) {
      if (t <= x) {  // the main axis changes where a minor one did
        advance();
      } else if (t < end) {
        run(first + x, first + static_cast<int>(t), static_cast<const int*>(cell));
        x = static_cast<int>(t);
        advance();
      } else {
        run(first + x, first + end, static_cast<const int*>(cell));
        x = end;
      }
    }
  };
  for (std::size_t w = 0; w < words; ++w)
    for (std::uint64_t m = bits[w]; m != 0; m &= m - 1) {
      const int b = static_cast<int>(w * 64) + __builtin_ctzll(m);
      segment(b);
      for (int a = 0; a < 3; ++a)
        if (a != major) cell[a] = run_cell(line.at(a, first + b));
    }
  segment(n);
}

}  // namespace skinmap
