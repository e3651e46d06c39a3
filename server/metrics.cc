#include "server/metrics.h"

#include <cstdio>

namespace skinmap::server {

void Metrics::count_request(const std::string& method, const std::string& route, int status, double seconds) {
  const std::string labels = "method=\"" + method + "\",route=\"" + route + "\"";
  std::lock_guard lock(mutex_);
  ++requests_[labels + ",status=\"" + std::to_string(status) + "\""];
  RouteStats& s = durations_[labels];
  ++s.count;
  s.seconds += seconds;
}

std::string Metrics::render(const std::map<std::string, std::int64_t>& jobs_by_state) const {
  std::string out;
  auto line = [&out](const std::string& name, const std::string& labels, double value) {
    char number[64];
    std::snprintf(number, sizeof number, "%.17g", value);
    out += name + (labels.empty() ? "" : "{" + labels + "}") + " " + number + "\n";
  };
  out += "# HELP skinmap_http_requests_total HTTP requests answered, by route pattern and status.\n";
  out += "# TYPE skinmap_http_requests_total counter\n";
  {
    std::lock_guard lock(mutex_);
    for (const auto& [labels, n] : requests_) line("skinmap_http_requests_total", labels, static_cast<double>(n));
    out += "# HELP skinmap_http_request_duration_seconds Time from request headers to response queued.\n";
    out += "# TYPE skinmap_http_request_duration_seconds summary\n";
    for (const auto& [labels, s] : durations_) {
      line("skinmap_http_request_duration_seconds_sum", labels, s.seconds);
      line("skinmap_http_request_duration_seconds_count", labels, static_cast<double>(s.count));
    }
  }
  out += "# TYPE skinmap_http_connections gauge\n";
  line("skinmap_http_connections", "", static_cast<double>(http_connections.load()));
  out += "# TYPE skinmap_websocket_connections gauge\n";
  line("skinmap_websocket_connections", "", static_cast<double>(websocket_connections.load()));
  out += "# TYPE skinmap_websocket_messages_total counter\n";
  line("skinmap_websocket_messages_total", "", static_cast<double>(websocket_messages.load()));
  out += "# TYPE skinmap_upload_bytes_total counter\n";
  line("skinmap_upload_bytes_total", "", static_cast<double>(upload_bytes.load()));
  out += "# TYPE skinmap_reslice_cache_total counter\n";
  line("skinmap_reslice_cache_total", "result=\"hit\"", static_cast<double>(reslice_cache_hits.load()));
  line("skinmap_reslice_cache_total", "result=\"miss\"", static_cast<double>(reslice_cache_misses.load()));
  out += "# TYPE skinmap_rate_limited_total counter\n";
  line("skinmap_rate_limited_total", "", static_cast<double>(rate_limited.load()));
  out += "# HELP skinmap_jobs Jobs in the queue, by state.\n# TYPE skinmap_jobs gauge\n";
  for (const auto& [state, n] : jobs_by_state) line("skinmap_jobs", "state=\"" + state + "\"", static_cast<double>(n));
  return out;
}

}  // namespace skinmap::server
