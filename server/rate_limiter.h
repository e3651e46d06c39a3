// Token buckets per client key (a token's hash, or the peer address before auth).
// Thread-safe. Buckets idle for long are dropped so the map cannot grow without bound.
#pragma once

#include <chrono>
#include <mutex>
#include <string>
#include <unordered_map>

namespace skinmap::server {

class RateLimiter {
 public:
  RateLimiter(double per_second, double burst) : rate_(per_second), burst_(burst) {}
  // True when the request may go ahead (and takes one token).
  bool allow(const std::string& key);

 private:
  struct Bucket {
    double tokens = 0;
    std::chrono::steady_clock::time_point last;
  };
  double rate_;
  double burst_;
  std::mutex mutex_;
  std::unordered_map<std::string, Bucket> buckets_;
  std::chrono::steady_clock::time_point last_sweep_ = std::chrono::steady_clock::now();
};

}  // namespace skinmap::server
