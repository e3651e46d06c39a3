// skinmap serve [--data DIR] [--port N]: the platform (HTTP API, WebSocket, jobs) on one
// port. Prints its URL on stdout once it listens; stops gracefully on SIGTERM/SIGINT.
#include <CLI/CLI.hpp>

#include <cstdio>

#include "server/server.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct ServeCommandOptions {
  server::ServerOptions server;
  std::string data = "skinmap-data";
  std::string web = SKINMAP_WEB_DIR;
  std::uint64_t max_upload_mb = 16384;
  std::uint64_t max_chunk_mb = 256;
};

int run_serve(ServeCommandOptions& options, const GlobalOptions& global) {
  options.server.data_dir = options.data;
  options.server.web_dir = options.web;
  options.server.max_upload_bytes = options.max_upload_mb << 20;
  options.server.max_chunk_bytes = options.max_chunk_mb << 20;
  if (const std::string bad = options.server.check(); !bad.empty()) {
    std::fprintf(stderr, "skinmap serve: invalid option: %s\n", bad.c_str());
    return kExitUsage;
  }
  server::Server srv(options.server);
  for (const auto& m : srv.applied_migrations()) {
    std::fprintf(stderr, "skinmap serve: applied schema migration %d (%s) to %s\n", m.version, m.name.c_str(),
                 (options.server.data_dir / "skinmap.db").c_str());
  }
  if (srv.requeued_jobs() > 0) {
    std::fprintf(stderr, "skinmap serve: re-queued %zu job%s interrupted by the last stop\n", srv.requeued_jobs(),
                 srv.requeued_jobs() == 1 ? "" : "s");
  }
  const std::string url = srv.start();
  if (global.json) {
    print_json_line({{"type", "listening"}, {"command", "serve"}, {"url", url}, {"data", options.data}});
  } else {
    std::printf("%s\n", url.c_str());
  }
  std::fflush(stdout);
  srv.run_until_signal();
  std::fprintf(stderr, "skinmap serve: stopped\n");
  return kExitOk;
}

}  // namespace

CommandRunner add_serve_command(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<ServeCommandOptions>();
  CLI::App* cmd = app.add_subcommand("serve", "Run the platform: HTTP API, WebSocket job events, reconstruction jobs");
  cmd->footer(
      "Keeps DIR/skinmap.db (SQLite, WAL), DIR/blobs/ (content-addressed bundles and outputs) and\n"
      "DIR/uploads/ (partial uploads, resumable). Every route under /api/v1/ but health needs\n"
      "Authorization: Bearer TOKEN (skinmap clinic add). The API is api/openapi.yaml. It listens on\n"
      "127.0.0.1 unless --host says otherwise; for TLS put it behind the proxy in deploy/.");
  cmd->add_option("--data", options->data, "Data folder")->capture_default_str();
  cmd->add_option("--port", options->server.port, "TCP port (0: any free port)")->capture_default_str();
  cmd->add_option("--host", options->server.host, "Address to listen on")->capture_default_str();
  cmd->add_option("--workers", options->server.job_workers, "Jobs run at the same time")->capture_default_str();
  cmd->add_option("--io-threads", options->server.io_threads, "HTTP threads (0: one per core)")->capture_default_str();
  cmd->add_option("--max-upload-mb", options->max_upload_mb, "Largest bundle accepted (MiB)")->capture_default_str();
  cmd->add_option("--max-chunk-mb", options->max_chunk_mb, "Largest upload chunk (MiB)")->capture_default_str();
  cmd->add_option("--rate", options->server.rate_per_s, "Requests per second per token")->capture_default_str();
  cmd->add_option("--burst", options->server.rate_burst, "Request burst per token")->capture_default_str();
  cmd->add_option("--timeout-s", options->server.request_timeout_s, "Idle and per-read time-out")->capture_default_str();
  cmd->add_option("--ws-ticket-ttl-s", options->server.ws_ticket_ttl_s, "Lifetime of a WebSocket ticket (s)")->capture_default_str();
  cmd->add_option("--max-attempts", options->server.max_job_attempts, "Runs of a job interrupted by crashes")
      ->capture_default_str();
  cmd->add_flag("!--headers-only-check", options->server.decode_images_on_upload,
                "Check only image headers when validating uploads (faster, weaker)");
  cmd->add_option("--web", options->web, "Static browser client served at / when it holds index.html")
      ->capture_default_str();
  return [options, &global] { return run_serve(*options, global); };
}

}  // namespace skinmap::cli
