// Wall-clock timing for benchmarks: the median of repeated runs, which shrugs off the
// occasional stall of a shared machine better than the mean.
#pragma once

#include <functional>
#include <vector>

namespace skinmap::bench {

struct TimingStats {
  double median_s = 0.0;
  double min_s = 0.0;
  double max_s = 0.0;
  int runs = 0;
};

TimingStats time_runs(int runs, const std::function<void()>& body);

// Peak resident memory of this process so far, in MiB (from /proc/self/status VmHWM).
double peak_rss_mib();

}  // namespace skinmap::bench
