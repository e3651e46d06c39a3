// Counters and gauges of the running server, rendered in the Prometheus text format.
// Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

namespace skinmap::server {

class Metrics {
 public:
  void count_request(const std::string& method, const std::string& route, int status, double seconds);

  std::atomic<std::int64_t> http_connections{0};
  std::atomic<std::int64_t> websocket_connections{0};
  std::atomic<std::uint64_t> websocket_messages{0};
  std::atomic<std::uint64_t> upload_bytes{0};
  std::atomic<std::uint64_t> reslice_cache_hits{0};
  std::atomic<std::uint64_t> reslice_cache_misses{0};
  std::atomic<std::uint64_t> rate_limited{0};

  // `jobs_by_state` comes from the queue at scrape time.
  std::string render(const std::map<std::string, std::int64_t>& jobs_by_state) const;

 private:
  struct RouteStats {
    std::uint64_t count = 0;
    double seconds = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::string, std::uint64_t> requests_;  // key: method, route, status as label text
  std::map<std::string, RouteStats> durations_;    // key: method, route
};

}  // namespace skinmap::server
