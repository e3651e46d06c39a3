// The HTTP API of a real `skinmap serve` process, over loopback.
#include <gtest/gtest.h>

#include <regex>
#include <sstream>

#include "server/server.h"
#include "storage/sha256.h"
#include "tests/server/platform_fixture.h"
#include "tests/tools/run_command.h"

namespace skinmap::testing {
namespace {

// The route table of this build, read from an in-process Server that never listens.
std::vector<std::pair<std::string, std::string>> registered_routes() {
  TempDir dir("skinmap-routes");
  server::ServerOptions options;
  options.data_dir = dir / "data";
  server::Server srv(options);
  std::vector<std::pair<std::string, std::string>> routes;
  for (const auto& r : srv.router().routes()) {
    routes.emplace_back(std::string(boost::beast::http::to_string(r.method)), r.pattern);
  }
  return routes;
}

std::string fill(std::string pattern, const std::map<std::string, std::int64_t>& ids) {
  for (const auto& [name, id] : ids) {
    pattern = std::regex_replace(pattern, std::regex("\\{" + name + "\\}"), std::to_string(id));
  }
  return pattern;
}

TEST(ServerApi, HealthNeedsNoTokenAndEveryOtherRouteRefusesRequestsWithoutOne) {
  Platform p;
  const HttpReply health = p.http().request("GET", "/api/v1/health");
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(health.json()["status"], "ok");
  const std::map<std::string, std::int64_t> ids = {{"patient_id", 1}, {"visit_id", 1}, {"upload_id", 1},
                                                   {"session_id", 1}, {"job_id", 1},   {"artifact_id", 1},
                                                   {"target_id", 1}};
  std::size_t checked = 0;
  for (const auto& [method, pattern] : registered_routes()) {
    if (pattern == "/api/v1/health") continue;
    const std::string target = fill(pattern, ids);
    EXPECT_EQ(p.http().request(method, target).status, 401) << method << " " << target;
    EXPECT_EQ(p.http().request(method, target, "", {{"Authorization", "Bearer smk_" + std::string(64, '0')}}).status, 401)
        << method << " " << target;
    ++checked;
  }
  EXPECT_GE(checked, 20u);
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", p.server().port(), ""), 401);
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", p.server().port(), p.token_a), 101);
}

TEST(ServerApi, MetricsNeedTheMetricsScopeAndThatScopeReadsNoClinicData) {
  Platform p;
  const HttpReply as_clinic = p.http().request("GET", "/api/v1/metrics", "", bearer(p.token_a));
  EXPECT_EQ(as_clinic.status, 403) << as_clinic.body;
  EXPECT_EQ(as_clinic.body.find("skinmap_jobs"), std::string::npos);
  const std::string ops = add_clinic(p.data(), "Operator", "metrics");
  const HttpReply as_ops = p.http().request("GET", "/api/v1/metrics", "", bearer(ops));
  EXPECT_EQ(as_ops.status, 200);
  EXPECT_NE(as_ops.body.find("skinmap_http_requests_total{method=\"GET\",route=\"/api/v1/metrics\",status=\"403\"} 1"),
            std::string::npos)
      << as_ops.body;
  EXPECT_EQ(p.http().request("GET", "/api/v1/patients", "", bearer(ops)).status, 403);
  const std::string both = add_clinic(p.data(), "Operator clinic", "read write metrics");
  EXPECT_EQ(p.http().request("GET", "/api/v1/metrics", "", bearer(both)).status, 200);
  EXPECT_EQ(p.http().request("GET", "/api/v1/patients", "", bearer(both)).status, 200);
  EXPECT_NE(run_skinmap({"clinic", "add", "X", "--data", p.data().string(), "--scopes", "admin"}).exit_code, 0);
}

TEST(ServerApi, ASecondServerOnTheSameDataFolderIsRefused) {
  Platform p;
  const CommandResult second = run_skinmap({"serve", "--data", p.data().string(), "--port", "0"});
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_NE(second.err.find("another skinmap serve is using this data folder"), std::string::npos) << second.err;
  EXPECT_EQ(p.http().request("GET", "/api/v1/health").status, 200);
}

TEST(ServerApi, KeepAliveServesManyRequestsOnOneConnection) {
  Platform p;
  for (int i = 0; i < 20; ++i) ASSERT_EQ(p.http().request("GET", "/api/v1/patients", "", bearer(p.token_a)).status, 200);
  EXPECT_EQ(p.http().connections_opened(), 1);
}

TEST(ServerApi, PatientsAndVisitsFollowTheClinicsOwnIdentifiers) {
  Platform p;
  const HttpReply created =
      p.http().request("POST", "/api/v1/patients", R"({"external_id":"MRN-42"})", bearer(p.token_a));
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.json()["external_id"], "MRN-42");
  EXPECT_EQ(p.http().request("POST", "/api/v1/patients", R"({"external_id":"MRN-42"})", bearer(p.token_a)).status, 409);
  EXPECT_EQ(p.http().request("POST", "/api/v1/patients", R"({"external_id":"MRN-42"})", bearer(p.token_b)).status, 201);
  const HttpReply bad = p.http().request("POST", "/api/v1/patients", "{not json", bearer(p.token_a));
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(p.http().request("POST", "/api/v1/patients", R"({"external_id":""})", bearer(p.token_a)).status, 400);
  const std::string visits = "/api/v1/patients/" + std::to_string(created.json()["id"].get<long>()) + "/visits";
  EXPECT_EQ(p.http().request("POST", visits, R"({"label":"baseline"})", bearer(p.token_a)).json()["visit_number"], 1);
  EXPECT_EQ(p.http().request("POST", visits, R"({"label":"follow-up"})", bearer(p.token_a)).json()["visit_number"], 2);
  EXPECT_EQ(p.http().request("GET", visits, "", bearer(p.token_a)).json()["visits"].size(), 2u);
  EXPECT_EQ(p.http().request("GET", "/api/v1/patients/abc", "", bearer(p.token_a)).status, 404);
  EXPECT_EQ(p.http().request("DELETE", "/api/v1/patients", "", bearer(p.token_a)).status, 405);
}

TEST(ServerApi, OversizedRequestsAreRefused) {
  Platform p({"--max-upload-mb", "1", "--max-chunk-mb", "1"});
  const std::int64_t visit = p.new_visit(p.token_a, "P");
  const HttpReply too_big = p.declare_upload(p.token_a, visit, std::string((1 << 20) + 1, 'x'));
  EXPECT_EQ(too_big.status, 413) << too_big.body;
  const HttpReply declared = p.declare_upload(p.token_a, visit, std::string(1 << 20, 'x'));
  ASSERT_EQ(declared.status, 201);
  EXPECT_EQ(p.http().request("POST", "/api/v1/patients", std::string(2 << 20, ' '), bearer(p.token_a)).status, 413);
  auto headers = bearer(p.token_a);
  headers["X-Padding"] = std::string(20000, 'a');
  EXPECT_EQ(p.http().request("GET", "/api/v1/patients", "", headers).status, 431);
}

TEST(ServerApi, UploadsResumeFromTheOffsetTheServerHolds) {
  Platform p;
  const std::string& bytes = simulated_bundle().bytes;
  const std::int64_t visit = p.new_visit(p.token_a, "P");
  const HttpReply declared = p.declare_upload(p.token_a, visit, bytes);
  ASSERT_EQ(declared.status, 201) << declared.body;
  const std::int64_t id = declared.json()["id"];
  const std::string path = "/api/v1/uploads/" + std::to_string(id);
  const std::uint64_t first = bytes.size() / 3;
  const HttpReply part = p.put_chunks(p.token_a, id, bytes.substr(0, first), 0, first);
  ASSERT_EQ(part.status, 200) << part.body;
  EXPECT_EQ(part.json()["offset"], first);
  auto headers = bearer(p.token_a);
  headers["Upload-Offset"] = "0";
  const HttpReply stale = p.http().request("PUT", path, bytes.substr(0, 10), headers);
  EXPECT_EQ(stale.status, 409);
  EXPECT_EQ(stale.json()["offset"], first);
  EXPECT_EQ(p.http().request("GET", path, "", bearer(p.token_a)).json()["offset"], first);
  const HttpReply done = p.put_chunks(p.token_a, id, bytes, first, 1 << 20);
  ASSERT_EQ(done.status, 201) << done.body;
  EXPECT_EQ(done.json()["session"]["bundle_sha256"], simulated_bundle().sha256);
  EXPECT_EQ(done.json()["session"]["frames"], 6);
  EXPECT_EQ(done.json()["upload"]["state"], "ready");
  EXPECT_EQ(p.http().request("PUT", path, "", headers).status, 409);  // a ready upload takes no more bytes
}

TEST(ServerApi, ABadBundleIsRefusedWithTheValidatorsFullListOfProblems) {
  Platform p;
  // A simulated session whose session.json names two files that are not there.
  TempDir dir;
  const CommandResult sim =
      run_skinmap({"-q", "simulate", "--out", (dir / "s").string(), "--frames", "2", "--length-mm", "8"});
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  nlohmann::json session = nlohmann::json::parse(read_text_file(dir / "s" / "session.json"));
  session["frames"][0]["camera"] = "camera/missing.png";
  session["frames"][1]["ultrasound"] = "ultrasound/missing.png";
  write_text_file(dir / "s" / "session.json", session.dump());
  const CommandResult validated = run_skinmap({"--json", "validate", (dir / "s").string()});
  nlohmann::json expected;
  std::istringstream lines(validated.out);
  for (std::string line; std::getline(lines, line);) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object() && j.value("type", "") == "result") expected = j;
  }
  ASSERT_GE(expected["problems"].size(), 2u);
  // Pack it (validate reads folders and archives alike; the server takes archives).
  const std::string tar_path = (dir / "bad.tar").string();
  ASSERT_EQ(std::system(("tar -cf " + tar_path + " -C " + (dir / "s").string() + " .").c_str()), 0);
  const std::string bytes = read_text_file(tar_path);
  const std::int64_t visit = p.new_visit(p.token_a, "P");
  const HttpReply declared = p.declare_upload(p.token_a, visit, bytes);
  const HttpReply refused = p.put_chunks(p.token_a, declared.json()["id"], bytes, 0, 1 << 20);
  ASSERT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(refused.json()["error"], "invalid_bundle");
  EXPECT_EQ(refused.json()["problems"].size(), expected["problems"].size()) << refused.body;
  const HttpReply after = p.http().request("GET", "/api/v1/uploads/" + std::to_string(declared.json()["id"].get<long>()),
                                           "", bearer(p.token_a));
  EXPECT_EQ(after.json()["state"], "rejected");
  EXPECT_EQ(after.json()["problems"].size(), expected["problems"].size());
}

TEST(ServerApi, ABundleWhoseBytesDoNotMatchTheDeclaredChecksumIsRefused) {
  Platform p;
  std::string bytes = simulated_bundle().bytes;
  const std::int64_t visit = p.new_visit(p.token_a, "P");
  const HttpReply declared = p.declare_upload(p.token_a, visit, bytes);
  bytes[bytes.size() / 2] ^= 0x5a;
  const HttpReply refused = p.put_chunks(p.token_a, declared.json()["id"], bytes, 0, 1 << 20);
  ASSERT_EQ(refused.status, 422);
  EXPECT_EQ(refused.json()["error"], "checksum_mismatch");
}

}  // namespace
}  // namespace skinmap::testing
