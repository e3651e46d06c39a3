#include "engine/volume/row_runs.h"

#include <gtest/gtest.h>

#include <random>

namespace skinmap {
namespace {

// Runs must tile [first, last] without gaps or empty runs, each pixel's cell must be
// the floor of its own position, and neighbouring runs must differ in cell.
TEST(RowRuns, TileTheRowWithPerPixelCells) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> origin(-40.0, 40.0), step(-0.9, 0.9), coarse(-3.0, 3.0);
  std::vector<std::uint64_t> bits;
  int runs_seen = 0;
  for (int trial = 0; trial < 400; ++trial) {
    RowLine line;
    for (int a = 0; a < 3; ++a) {
      line.origin[a] = to_run_fixed(origin(rng));
      // Some lines step more than a voxel per pixel, some not at all along an axis.
      const double s = trial % 7 == 0 ? coarse(rng) : trial % 5 == a ? 0.0 : step(rng) * (a == trial % 3 ? 1.0 : 0.1);
      line.step[a] = to_run_fixed(s);
      // Exact boundaries (positions on integers) are the corner case of floor.
      if (trial % 11 == 0) line.origin[a] = (line.origin[a] >> kRunFracBits) << kRunFracBits;
      line.inverse_step[a] = line.step[a] == 0 ? 0.0 : 1.0 / std::fabs(static_cast<double>(line.step[a]));
    }
    const int first = static_cast<int>(rng() % 50), last = first + static_cast<int>(rng() % 900);
    int expect_begin = first;
    int previous[3] = {0, 0, 0};
    bool have_previous = false;
    for_each_run(line, first, last, bits, [&](int b, int e, const int* cell) {
      ASSERT_EQ(b, expect_begin);
      ASSERT_LT(b, e);
      for (int x = b; x < e; ++x) {
        for (int a = 0; a < 3; ++a) {
          ASSERT_EQ(cell[a], run_cell(line.at(a, x))) << "trial " << trial << " x " << x;
        }
      }
      if (have_previous) {
        ASSERT_TRUE(cell[0] != previous[0] || cell[1] != previous[1] || cell[2] != previous[2]);
      }
      for (int a = 0; a < 3; ++a) previous[a] = cell[a];
      have_previous = true;
      expect_begin = e;
      ++runs_seen;
    });
    ASSERT_EQ(expect_begin, last + 1) << "trial " << trial;
  }
  EXPECT_GT(runs_seen, 10000);
}

}  // namespace
}  // namespace skinmap
