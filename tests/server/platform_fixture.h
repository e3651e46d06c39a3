// What the server tests share: one simulated session bundle per test process, and a
// platform (data folder, two clinics, a running `skinmap serve`) per test.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/server/http_client.h"
#include "tests/server/server_process.h"
#include "tests/support/temp_dir.h"

namespace skinmap::testing {

struct SimulatedBundle {
  std::filesystem::path tar;
  std::string bytes;
  std::string sha256;
};

// A 6-frame simulated session packed as .tar, made once per process.
const SimulatedBundle& simulated_bundle();

std::map<std::string, std::string> bearer(const std::string& token);

class Platform {
 public:
  explicit Platform(std::vector<std::string> serve_args = {});

  void restart(std::vector<std::string> serve_args = {});  // after kill_hard() or terminate()
  HttpClient& http() { return *client_; }
  ServerProcess& server() { return *server_; }
  const std::filesystem::path& data() const { return data_; }

  // A patient with one visit for the clinic of `token`; returns the visit id.
  std::int64_t new_visit(const std::string& token, const std::string& external_id);
  // POST /visits/{id}/uploads for `bytes` with their SHA-256.
  HttpReply declare_upload(const std::string& token, std::int64_t visit_id, const std::string& bytes,
                           const std::string& then_queue = "");
  // PUT all of `bytes` from `offset` in chunks of `chunk` bytes; returns the last reply.
  HttpReply put_chunks(const std::string& token, std::int64_t upload_id, const std::string& bytes,
                       std::uint64_t offset, std::uint64_t chunk);
  // Uploads the simulated bundle to a new visit and returns the 201 reply's JSON.
  nlohmann::json upload_session(const std::string& token, const std::string& external_id,
                                const std::string& then_queue = "");
  // Polls GET /jobs/{id} until its state is final or `seconds` pass.
  nlohmann::json wait_for_job(const std::string& token, std::int64_t job_id, int seconds,
                              const std::string& until_state = "");

  std::string token_a;
  std::string token_b;

 private:
  TempDir dir_;
  std::filesystem::path data_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<HttpClient> client_;
};

}  // namespace skinmap::testing
