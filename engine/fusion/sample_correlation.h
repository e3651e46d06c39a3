// How many of the image term's samples are independent. The samples lie on a grid
// `stride_px` apart in frames low-passed over a few pixels, and the differences between
// consecutive frames (speckle decorrelation, noise) are correlated over the speckle
// cell and the blur: treating every sample as independent overstates the ultrasound's
// information several times. With the correlation measured at the grid's lags, the
// samples are worth `samples_per_independent` times fewer (a separable autocorrelation:
// the product of 1 + 2 * sum of correlations along rows and along columns).
#pragma once

#include <vector>

namespace skinmap {

struct SampleCorrelation {
  double row_sum = 0.0, column_sum = 0.0;  // sum of correlations at lags 1.. along each
  double samples_per_independent = 1.0;    // >= 1
  int pairs = 0;                           // sample pairs at lag 1 that entered
};

// `differences` is a row-major grid of `columns` per row; NaN marks a sample without a
// difference (projected outside). Lags are summed while the correlation stays above
// 0.05, up to `max_lag`.
SampleCorrelation sample_correlation(const std::vector<double>& differences, int columns, int max_lag = 6);

}  // namespace skinmap
