// What `skinmap serve` can be told. Every limit has a safe default.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace skinmap::server {

struct ServerOptions {
  std::filesystem::path data_dir = "skinmap-data";
  std::string host = "127.0.0.1";  // loopback by default; put TLS in front (deploy/) to expose it
  int port = 8080;                 // 0: any free port (the URL printed says which)
  int io_threads = 0;              // 0: one per core
  int job_workers = 1;             // jobs run at the same time
  int blocking_threads = 2;        // validation, hashing, reslice rendering
  std::filesystem::path web_dir;   // static client served at / when it holds index.html

  std::uint64_t max_upload_bytes = 16ULL << 30;  // declared bundle size (413 above)
  std::uint64_t max_chunk_bytes = 256ULL << 20;  // one PUT of an upload (413 above)
  std::uint64_t max_json_bytes = 1ULL << 20;     // any other request body (413 above)
  std::uint32_t max_header_bytes = 16 * 1024;    // request line and headers (431 above)
  int request_timeout_s = 60;                    // idle keep-alive and per-read time-out
  int upload_timeout_s = 900;                    // one chunk's body
  double rate_per_s = 200;                       // requests per token (or per address) and second
  double rate_burst = 400;
  int ws_ticket_ttl_s = 30;                      // a WebSocket ticket must be used within this
  int max_job_attempts = 3;                      // runs of a job interrupted by crashes
  bool decode_images_on_upload = true;           // full decode check in upload validation

  // Empty when usable, else the bad field and why.
  std::string check() const;
};

}  // namespace skinmap::server
