#include "bench/harness/timing.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <string>

namespace skinmap::bench {

TimingStats time_runs(int runs, const std::function<void()>& body) {
  std::vector<double> seconds;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    body();
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(seconds.begin(), seconds.end());
  TimingStats stats;
  stats.runs = runs;
  if (seconds.empty()) return stats;
  stats.median_s = seconds[seconds.size() / 2];
  stats.min_s = seconds.front();
  stats.max_s = seconds.back();
  return stats;
}

double peak_rss_mib() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

}  // namespace skinmap::bench
