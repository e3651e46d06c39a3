#include "engine/fusion/sample_correlation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "engine/core/error.h"

namespace skinmap {
namespace {

std::vector<double> white_grid(int rows, int columns, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> grid(static_cast<std::size_t>(rows * columns));
  for (double& v : grid) v = noise(rng);
  return grid;
}

TEST(SampleCorrelation, IndependentSamplesCountOnceEach) {
  const SampleCorrelation c = sample_correlation(white_grid(60, 50, 1), 50);
  EXPECT_LT(c.samples_per_independent, 1.2);
  EXPECT_GE(c.samples_per_independent, 1.0);
}

// Each sample the mean of a 2 x 2 block of white noise shared with its neighbours:
// correlation 1/2 at lag 1 along rows and columns, 0 beyond, so (1 + 1)^2 = 4 samples
// make one independent one. NaN samples (outside the previous image) are skipped.
TEST(SampleCorrelation, OverlappingBlocksCountAsTheTheoryHas) {
  const int rows = 120, columns = 100;
  const std::vector<double> white = white_grid(rows + 1, columns + 1, 2);
  std::vector<double> grid;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      const auto at = [&](int rr, int cc) { return white[static_cast<std::size_t>(rr * (columns + 1) + cc)]; };
      grid.push_back(0.25 * (at(r, c) + at(r + 1, c) + at(r, c + 1) + at(r + 1, c + 1)));
    }
  }
  for (int k = 0; k < 200; ++k) grid[static_cast<std::size_t>(k * 37)] = std::numeric_limits<double>::quiet_NaN();
  const SampleCorrelation c = sample_correlation(grid, columns);
  EXPECT_NEAR(c.row_sum, 0.5, 0.06);
  EXPECT_NEAR(c.column_sum, 0.5, 0.06);
  EXPECT_NEAR(c.samples_per_independent, 4.0, 0.5);
}

TEST(SampleCorrelation, AGridThatIsNotWholeRowsIsAnError) {
  EXPECT_THROW(sample_correlation(std::vector<double>(10, 1.0), 3), Error);
  EXPECT_DOUBLE_EQ(sample_correlation(std::vector<double>(12, 1.0), 3).samples_per_independent, 1.0);
}

}  // namespace
}  // namespace skinmap
