#include "server/server_options.h"

namespace skinmap::server {

std::string ServerOptions::check() const {
  if (port < 0 || port > 65535) return "port: must be 0..65535";
  if (io_threads < 0 || io_threads > 256) return "io_threads: must be 0..256";
  if (job_workers < 1 || job_workers > 64) return "job_workers: must be 1..64";
  if (blocking_threads < 1 || blocking_threads > 64) return "blocking_threads: must be 1..64";
  if (max_upload_bytes == 0) return "max_upload_bytes: must be positive";
  if (max_chunk_bytes == 0) return "max_chunk_bytes: must be positive";
  if (max_json_bytes < 1024) return "max_json_bytes: must be at least 1024";
  if (max_header_bytes < 1024) return "max_header_bytes: must be at least 1024";
  if (request_timeout_s < 1) return "request_timeout_s: must be at least 1";
  if (upload_timeout_s < 1) return "upload_timeout_s: must be at least 1";
  if (!(rate_per_s > 0) || !(rate_burst >= 1)) return "rate_per_s/rate_burst: must be positive (burst at least 1)";
  if (ws_ticket_ttl_s < 1 || ws_ticket_ttl_s > 3600) return "ws_ticket_ttl_s: must be 1..3600";
  if (max_job_attempts < 1) return "max_job_attempts: must be at least 1";
  if (data_dir.empty()) return "data_dir: must be set";
  return "";
}

}  // namespace skinmap::server
