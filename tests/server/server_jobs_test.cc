// Jobs end to end on a real server: queued by an upload, run by the worker pool,
// watched over WebSocket, outputs downloaded with Range, resliced to PNG.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <regex>

#include "engine/io/metaimage.h"
#include "engine/volume/reslice.h"
#include "storage/sha256.h"
#include "tests/server/platform_fixture.h"

namespace skinmap::testing {
namespace {

std::string get(Platform& p, const std::string& token, const std::string& target, int expect = 200) {
  const HttpReply r = p.http().request("GET", target, "", bearer(token));
  EXPECT_EQ(r.status, expect) << target << ": " << r.body;
  return r.body;
}

std::vector<double> header_numbers(const std::string& mha, const std::string& key) {
  std::smatch m;
  const std::regex re(key + " = ([-0-9.e ]+)\n");
  std::vector<double> out;
  if (std::regex_search(mha, m, re)) {
    std::istringstream in(m[1].str());
    for (double v; in >> v;) out.push_back(v);
  }
  return out;
}

// The server message types of api/websocket.schema.json with their required fields.
std::map<std::string, std::vector<std::string>> schema_server_messages() {
  std::ifstream in(std::string(SKINMAP_API_DIR) + "/websocket.schema.json");
  const nlohmann::json schema = nlohmann::json::parse(in);
  std::map<std::string, std::vector<std::string>> types;
  for (const auto& m : schema["$defs"]["server"]["oneOf"]) types[m["properties"]["type"]["const"]] = m["required"];
  return types;
}

TEST(ServerJobs, AnUploadedSessionIsReconstructedWithProgressPushedOverWebSocket) {
  const auto documented = schema_server_messages();
  Platform p;
  const nlohmann::json uploaded = p.upload_session(p.token_a, "P1", "reconstruct");
  ASSERT_TRUE(uploaded["job"].is_object()) << uploaded.dump();
  const std::int64_t job_id = uploaded["job"]["id"];
  WsClient ws("127.0.0.1", p.server().port(), p.token_a);
  ASSERT_EQ((*ws.receive(std::chrono::seconds(5)))["type"], "hello");
  ws.send({{"type", "subscribe"}, {"job_id", job_id}});
  int progress_messages = 0;
  std::string final_state;
  std::set<std::string> stages;
  while (auto m = ws.receive(std::chrono::seconds(120))) {
    const std::string type = (*m)["type"];
    ASSERT_TRUE(documented.count(type)) << type << " is not in api/websocket.schema.json";
    for (const auto& field : documented.at(type)) EXPECT_TRUE(m->contains(field)) << type << " lacks " << field;
    if (type == "subscribed") {
      ASSERT_EQ((*m)["job"]["id"], job_id);
    }
    if (type == "job.progress") {
      ++progress_messages;
      stages.insert((*m)["job"]["progress"]["stage"].get<std::string>());
    }
    if (type == "job.state" || type == "subscribed") {
      const std::string state = (*m)["job"]["state"];
      if (state == "succeeded" || state == "failed" || state == "cancelled") {
        final_state = state;
        break;
      }
    }
  }
  ASSERT_EQ(final_state, "succeeded") << p.http().request("GET", "/api/v1/jobs/" + std::to_string(job_id), "",
                                                          bearer(p.token_a)).body;
  EXPECT_GE(progress_messages, 2);
  EXPECT_GE(stages.size(), 2u);

  const nlohmann::json artifacts =
      nlohmann::json::parse(get(p, p.token_a, "/api/v1/jobs/" + std::to_string(job_id) + "/artifacts"))["artifacts"];
  std::map<std::string, nlohmann::json> by_name;
  for (const auto& a : artifacts) by_name[a["name"]] = a;
  ASSERT_TRUE(by_name.count("poses.json") && by_name.count("report.json") && by_name.count("volume.mha"))
      << artifacts.dump();
  EXPECT_EQ(by_name["volume.mha"]["kind"], "volume");

  // Whole download, then ranges of it.
  const std::string poses_url = "/api/v1/artifacts/" + std::to_string(by_name["poses.json"]["id"].get<long>()) + "/content";
  const std::string poses = get(p, p.token_a, poses_url);
  EXPECT_EQ(storage::sha256_hex(poses), by_name["poses.json"]["sha256"]);
  EXPECT_EQ(nlohmann::json::parse(poses)["frames"].size(), 6u);
  auto ranged = bearer(p.token_a);
  ranged["Range"] = "bytes=10-19";
  HttpReply part = p.http().request("GET", poses_url, "", ranged);
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.body, poses.substr(10, 10));
  EXPECT_EQ(part.header("content-range"), "bytes 10-19/" + std::to_string(poses.size()));
  ranged["Range"] = "bytes=-7";
  EXPECT_EQ(p.http().request("GET", poses_url, "", ranged).body, poses.substr(poses.size() - 7));
  ranged["Range"] = "bytes=" + std::to_string(poses.size()) + "-";
  EXPECT_EQ(p.http().request("GET", poses_url, "", ranged).status, 416);

  // A reslice through the middle of the volume: rendered once, then served from the cache.
  const std::string volume_id = std::to_string(by_name["volume.mha"]["id"].get<long>());
  ranged["Range"] = "bytes=0-1023";
  const std::string head = p.http().request("GET", "/api/v1/artifacts/" + volume_id + "/content", "", ranged).body;
  const auto offset = header_numbers(head, "Offset");
  const auto spacing = header_numbers(head, "ElementSpacing");
  const auto dims = header_numbers(head, "DimSize");
  ASSERT_EQ(offset.size(), 3u);
  ASSERT_EQ(dims.size(), 3u);
  char center[128];
  std::snprintf(center, sizeof center, "%.17g,%.17g,%.17g", offset[0] + spacing[0] * dims[0] / 2,
                offset[1] + spacing[1] * dims[1] / 2, offset[2] + spacing[2] * dims[2] / 2);
  // A plane across the sweep (normal along x) crosses every frame.
  const std::string reslice = "/api/v1/artifacts/" + volume_id + "/reslice?center=" + center +
                              "&normal=1,0,0&x_axis=0,0,1&pixel_mm=0.1&width=160&height=120";
  const HttpReply first = p.http().request("GET", reslice, "", bearer(p.token_a));
  ASSERT_EQ(first.status, 200) << first.body;
  EXPECT_EQ(first.header("content-type"), "image/png");
  EXPECT_EQ(first.header("x-reslice-cache"), "miss");
  const cv::Mat png = cv::imdecode(std::vector<unsigned char>(first.body.begin(), first.body.end()), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 160);
  EXPECT_EQ(png.rows, 120);
  EXPECT_GT(cv::countNonZero(png), 0);
  // The same plane resliced here from the downloaded volume: the server's PNG holds exactly it.
  TempDir dir;
  write_text_file(dir / "volume.mha", get(p, p.token_a, "/api/v1/artifacts/" + volume_id + "/content"));
  const Volume8 volume = read_volume_mha(dir / "volume.mha");
  const Eigen::Vector3d c(offset[0] + spacing[0] * dims[0] / 2, offset[1] + spacing[1] * dims[1] / 2,
                          offset[2] + spacing[2] * dims[2] / 2);
  const ResliceOutput local =
      skinmap::reslice(volume, plane_from_normal(c, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ(), 0.1, 160, 120));
  EXPECT_EQ(cv::norm(local.image, png, cv::NORM_INF), 0.0);
  const HttpReply second = p.http().request("GET", reslice, "", bearer(p.token_a));
  EXPECT_EQ(second.header("x-reslice-cache"), "hit");
  EXPECT_EQ(second.body, first.body);
  EXPECT_EQ(p.http().request("GET", "/api/v1/artifacts/" + volume_id + "/reslice?center=0,0,0", "", bearer(p.token_a)).status,
            400);

  const std::string metrics = get(p, add_clinic(p.data(), "Operator", "metrics"), "/api/v1/metrics");
  EXPECT_NE(metrics.find("skinmap_reslice_cache_total{result=\"hit\"} 1"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("skinmap_jobs{state=\"succeeded\"} 1"), std::string::npos);
}

TEST(ServerJobs, QueuedJobsCancelAndRetry) {
  Platform p({"--workers", "1"});
  const nlohmann::json uploaded = p.upload_session(p.token_a, "P1");
  const std::int64_t session = uploaded["session"]["id"];
  const std::string body = nlohmann::json{{"session_id", session}, {"kind", "reconstruct"}}.dump();
  const std::int64_t first = p.http().request("POST", "/api/v1/jobs", body, bearer(p.token_a)).json()["id"];
  const HttpReply second = p.http().request("POST", "/api/v1/jobs", body, bearer(p.token_a));
  ASSERT_EQ(second.status, 201);
  const std::int64_t second_id = second.json()["id"];
  const HttpReply cancelled =
      p.http().request("POST", "/api/v1/jobs/" + std::to_string(second_id) + "/cancel", "", bearer(p.token_a));
  EXPECT_EQ(cancelled.status, 202);
  EXPECT_EQ(cancelled.json()["state"], "cancelled");  // still queued behind the first: cancelled at once
  const HttpReply cancel_running =
      p.http().request("POST", "/api/v1/jobs/" + std::to_string(first) + "/cancel", "", bearer(p.token_a));
  EXPECT_EQ(cancel_running.status, 202);
  EXPECT_EQ(p.wait_for_job(p.token_a, first, 60)["state"], "cancelled");
  EXPECT_EQ(p.http().request("POST", "/api/v1/jobs/" + std::to_string(first) + "/retry", "", bearer(p.token_a)).status, 202);
  EXPECT_EQ(p.wait_for_job(p.token_a, first, 120)["state"], "succeeded");
  EXPECT_EQ(p.http().request("POST", "/api/v1/jobs/" + std::to_string(first) + "/retry", "", bearer(p.token_a)).status, 409);
  EXPECT_EQ(p.http().request("POST", "/api/v1/jobs", R"({"session_id":1,"kind":"teleport"})", bearer(p.token_a)).status, 400);
  EXPECT_EQ(p.http().request("POST", "/api/v1/jobs",
                             nlohmann::json{{"session_id", session}, {"params", {{"method", "magic"}}}}.dump(),
                             bearer(p.token_a)).status,
            400);
}

}  // namespace
}  // namespace skinmap::testing
