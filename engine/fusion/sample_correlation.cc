#include "engine/fusion/sample_correlation.h"

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"

namespace skinmap {
namespace {

struct Moments {
  double mean = 0.0, variance = 0.0;
};

Moments moments(const std::vector<double>& d) {
  double n = 0.0, sum = 0.0, sum2 = 0.0;
  for (const double v : d) {
    if (std::isnan(v)) continue;
    n += 1.0;
    sum += v;
    sum2 += v * v;
  }
  if (n < 2.0) return {};
  const double mean = sum / n;
  return {mean, std::max(0.0, sum2 / n - mean * mean)};
}

// Correlation between samples `lag` apart along rows (dr = 0, dc = lag) or columns.
double correlation(const std::vector<double>& d, int columns, int rows, int dr, int dc, const Moments& m, int* pairs) {
  double sum = 0.0;
  int n = 0;
  for (int r = 0; r + dr < rows; ++r) {
    for (int c = 0; c + dc < columns; ++c) {
      const double a = d[static_cast<std::size_t>(r * columns + c)];
      const double b = d[static_cast<std::size_t>((r + dr) * columns + c + dc)];
      if (std::isnan(a) || std::isnan(b)) continue;
      sum += (a - m.mean) * (b - m.mean);
      ++n;
    }
  }
  if (pairs) *pairs = n;
  return n > 0 && m.variance > 0.0 ? sum / n / m.variance : 0.0;
}

double summed(const std::vector<double>& d, int columns, int rows, bool along_rows, int max_lag, const Moments& m,
              int* pairs) {
  double sum = 0.0;
  for (int lag = 1; lag <= max_lag; ++lag) {
    const double rho = correlation(d, columns, rows, along_rows ? 0 : lag, along_rows ? lag : 0, m, lag == 1 ? pairs : nullptr);
    if (rho < 0.05) break;
    sum += rho;
  }
  return sum;
}

}  // namespace

SampleCorrelation sample_correlation(const std::vector<double>& differences, int columns, int max_lag) {
  if (columns < 1 || differences.size() % static_cast<std::size_t>(columns) != 0 || max_lag < 1) {
    throw Error(ErrorKind::kInvalidArgument, "sample correlation", "grid",
                std::to_string(differences.size()) + " samples do not make rows of " + std::to_string(columns));
  }
  const int rows = static_cast<int>(differences.size() / static_cast<std::size_t>(columns));
  const Moments m = moments(differences);
  SampleCorrelation out;
  if (m.variance <= 0.0) return out;
  int row_pairs = 0, column_pairs = 0;
  out.row_sum = summed(differences, columns, rows, true, max_lag, m, &row_pairs);
  out.column_sum = summed(differences, columns, rows, false, max_lag, m, &column_pairs);
  out.pairs = row_pairs + column_pairs;
  out.samples_per_independent = std::max(1.0, (1.0 + 2.0 * out.row_sum) * (1.0 + 2.0 * out.column_sum));
  return out;
}

}  // namespace skinmap
