#include "tests/server/platform_fixture.h"

#include <chrono>
#include <stdexcept>
#include <thread>

#include "engine/io/archive_write.h"
#include "storage/sha256.h"
#include "tests/tools/run_command.h"

namespace fs = std::filesystem;

namespace skinmap::testing {

const SimulatedBundle& simulated_bundle() {
  static const SimulatedBundle bundle = [] {
    static TempDir dir("skinmap-server-bundle");
    const CommandResult r =
        run_skinmap({"-q", "simulate", "--out", (dir / "session").string(), "--frames", "6", "--length-mm", "12"});
    if (r.exit_code != 0) throw std::runtime_error("simulate failed: " + r.err);
    SimulatedBundle b;
    b.tar = dir / "session.tar";
    write_bundle_archive(dir / "session", b.tar, BundleArchiveFormat::kTar);
    b.bytes = read_text_file(b.tar);
    b.sha256 = storage::sha256_hex(b.bytes);
    return b;
  }();
  return bundle;
}

std::map<std::string, std::string> bearer(const std::string& token) {
  return {{"Authorization", "Bearer " + token}};
}

Platform::Platform(std::vector<std::string> serve_args) : dir_("skinmap-platform"), data_(dir_ / "data") {
  token_a = add_clinic(data_, "Clinic A");
  token_b = add_clinic(data_, "Clinic B");
  restart(std::move(serve_args));
}

void Platform::restart(std::vector<std::string> serve_args) {
  client_.reset();
  server_.reset();
  server_ = std::make_unique<ServerProcess>(data_, std::move(serve_args));
  client_ = std::make_unique<HttpClient>("127.0.0.1", server_->port());
}

std::int64_t Platform::new_visit(const std::string& token, const std::string& external_id) {
  const HttpReply p = http().request("POST", "/api/v1/patients", nlohmann::json{{"external_id", external_id}}.dump(),
                                     bearer(token));
  if (p.status != 201) throw std::runtime_error("create patient: " + std::to_string(p.status) + " " + p.body);
  const HttpReply v = http().request("POST", "/api/v1/patients/" + std::to_string(p.json()["id"].get<long>()) + "/visits",
                                     "{}", bearer(token));
  if (v.status != 201) throw std::runtime_error("create visit: " + std::to_string(v.status) + " " + v.body);
  return v.json()["id"];
}

HttpReply Platform::declare_upload(const std::string& token, std::int64_t visit_id, const std::string& bytes,
                                   const std::string& then_queue) {
  nlohmann::json body = {{"size", bytes.size()}, {"sha256", storage::sha256_hex(bytes)}, {"filename", "session.tar"}};
  if (!then_queue.empty()) body["then_queue"] = then_queue;
  return http().request("POST", "/api/v1/visits/" + std::to_string(visit_id) + "/uploads", body.dump(), bearer(token));
}

HttpReply Platform::put_chunks(const std::string& token, std::int64_t upload_id, const std::string& bytes,
                               std::uint64_t offset, std::uint64_t chunk) {
  HttpReply last;
  do {
    const std::uint64_t n = std::min<std::uint64_t>(chunk, bytes.size() - offset);
    auto headers = bearer(token);
    headers["Upload-Offset"] = std::to_string(offset);
    headers["Content-Type"] = "application/octet-stream";
    last = http().request("PUT", "/api/v1/uploads/" + std::to_string(upload_id), bytes.substr(offset, n), headers);
    if (last.status != 200 && last.status != 201) return last;
    offset += n;
  } while (offset < bytes.size());
  return last;
}

nlohmann::json Platform::upload_session(const std::string& token, const std::string& external_id,
                                        const std::string& then_queue) {
  const std::int64_t visit = new_visit(token, external_id);
  const std::string& bytes = simulated_bundle().bytes;
  const HttpReply declared = declare_upload(token, visit, bytes, then_queue);
  if (declared.status != 201) throw std::runtime_error("declare upload: " + declared.body);
  const HttpReply done = put_chunks(token, declared.json()["id"], bytes, 0, 1 << 20);
  if (done.status != 201) throw std::runtime_error("upload: " + std::to_string(done.status) + " " + done.body);
  return done.json();
}

nlohmann::json Platform::wait_for_job(const std::string& token, std::int64_t job_id, int seconds,
                                      const std::string& until_state) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  nlohmann::json job;
  for (;;) {
    const HttpReply r = http().request("GET", "/api/v1/jobs/" + std::to_string(job_id), "", bearer(token));
    job = r.json();
    const std::string state = job.value("state", "");
    if (until_state.empty() ? (state == "succeeded" || state == "failed" || state == "cancelled") : state == until_state) {
      return job;
    }
    if (std::chrono::steady_clock::now() > deadline) return job;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

}  // namespace skinmap::testing
