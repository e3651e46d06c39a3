// A token of one clinic can never see another clinic's rows: tried on every route the
// server registers, with real ids of the other clinic's patient, visit, upload,
// session, job and artifact.
#include <gtest/gtest.h>

#include <regex>

#include "server/server.h"
#include "tests/server/platform_fixture.h"

namespace skinmap::testing {
namespace {

TEST(ServerIsolation, NoRouteShowsAnotherClinicsData) {
  Platform p;
  const nlohmann::json uploaded = p.upload_session(p.token_a, "A-1", "reconstruct");
  const std::int64_t job_id = uploaded["job"]["id"];
  ASSERT_EQ(p.wait_for_job(p.token_a, job_id, 120)["state"], "succeeded");
  const nlohmann::json artifacts =
      p.http().request("GET", "/api/v1/jobs/" + std::to_string(job_id) + "/artifacts", "", bearer(p.token_a)).json();
  std::int64_t volume_id = 0;
  for (const auto& a : artifacts["artifacts"]) {
    if (a["kind"] == "volume") volume_id = a["id"];
  }
  ASSERT_GT(volume_id, 0);
  const std::int64_t visit_id = uploaded["session"]["visit_id"];
  const std::int64_t patient_id =
      p.http().request("GET", "/api/v1/visits/" + std::to_string(visit_id), "", bearer(p.token_a)).json()["patient_id"];
  const std::map<std::string, std::int64_t> ids = {
      {"patient_id", patient_id}, {"visit_id", visit_id}, {"upload_id", uploaded["upload"]["id"]},
      {"session_id", uploaded["session"]["id"]}, {"job_id", job_id}, {"artifact_id", volume_id}};

  TempDir routes_dir("skinmap-routes");
  server::ServerOptions options;
  options.data_dir = routes_dir / "data";
  server::Server table(options);
  std::size_t tried = 0;
  for (const auto& route : table.router().routes()) {
    const std::string method(boost::beast::http::to_string(route.method));
    std::string target = route.pattern;
    bool has_id = false;
    for (const auto& [name, id] : ids) {
      const std::string before = target;
      target = std::regex_replace(target, std::regex("\\{" + name + "\\}"), std::to_string(id));
      has_id = has_id || before != target;
    }
    if (target.find("/reslice") != std::string::npos) target += "?center=0,0,0&normal=0,0,1";
    std::string body;
    std::map<std::string, std::string> headers = bearer(p.token_b);
    if (method == "POST" && target == "/api/v1/jobs") body = nlohmann::json{{"session_id", ids.at("session_id")}}.dump();
    if (target.find("/uploads") != std::string::npos && method == "POST") {
      body = nlohmann::json{{"size", 10}, {"sha256", std::string(64, 'a')}}.dump();
    }
    if (method == "PUT") headers["Upload-Offset"] = "0";
    const HttpReply as_b = p.http().request(method, target, body, headers);
    ++tried;
    if (has_id) {
      EXPECT_EQ(as_b.status, 404) << method << " " << target << " answered clinic B: " << as_b.body;
      EXPECT_EQ(as_b.body.find(uploaded["session"]["bundle_sha256"].get<std::string>()), std::string::npos);
    } else if (method == "GET" && target == "/api/v1/patients") {
      EXPECT_TRUE(as_b.json()["patients"].empty()) << as_b.body;
    } else if (method == "GET" && target == "/api/v1/jobs") {
      EXPECT_TRUE(as_b.json()["jobs"].empty()) << as_b.body;
    } else if (method == "POST" && target == "/api/v1/jobs") {
      EXPECT_EQ(as_b.status, 404) << as_b.body;
    }
  }
  EXPECT_GE(tried, 20u);
  // The same requests with clinic A's token do find the rows (so the 404s above mean isolation).
  EXPECT_EQ(p.http().request("GET", "/api/v1/artifacts/" + std::to_string(volume_id), "", bearer(p.token_a)).status, 200);
  EXPECT_EQ(p.http().request("GET", "/api/v1/patients/" + std::to_string(patient_id), "", bearer(p.token_a)).status, 200);

  WsClient ws("127.0.0.1", p.server().port(), p.token_b);
  ws.receive(std::chrono::seconds(5));
  ws.send({{"type", "subscribe"}, {"job_id", job_id}});
  const auto reply = ws.receive(std::chrono::seconds(5));
  ASSERT_TRUE(reply);
  EXPECT_EQ((*reply)["type"], "error");
}

}  // namespace
}  // namespace skinmap::testing
