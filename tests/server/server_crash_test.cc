// Reliability, for real: the server process is killed with SIGKILL mid-upload and
// mid-job, or stopped with SIGTERM, and restarted on the same data folder.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "storage/sqlite_db.h"
#include "tests/server/platform_fixture.h"

namespace fs = std::filesystem;

namespace skinmap::testing {
namespace {

std::string integrity(const fs::path& data) {
  storage::Database db(data / "skinmap.db");
  return db.integrity_check();
}

std::size_t files_in(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

// The state a SIGKILL between accept_upload and enqueue leaves (an accepted upload that
// asked for a job, and no job): made by accepting an upload that asked for none and then
// setting its then_queue while the server is down, since no request can stop the
// process between those two statements.
TEST(ServerCrash, AnAcceptedUploadLeftWithoutItsJobGetsItAtTheNextStart) {
  Platform p;
  const nlohmann::json uploaded = p.upload_session(p.token_a, "P");
  ASSERT_TRUE(uploaded["job"].is_null());
  const std::int64_t session_id = uploaded["session"]["id"];
  p.server().kill_hard();
  {
    storage::Database db(p.data() / "skinmap.db");
    db.exec("UPDATE uploads SET then_queue = 'reconstruct' WHERE id = " + std::to_string(uploaded["upload"]["id"].get<long>()));
  }
  p.restart();
  const HttpReply list =
      p.http().request("GET", "/api/v1/jobs?session_id=" + std::to_string(session_id), "", bearer(p.token_a));
  ASSERT_EQ(list.status, 200) << list.body;
  ASSERT_EQ(list.json()["jobs"].size(), 1u) << list.body;
  const std::int64_t job_id = list.json()["jobs"][0]["id"];
  EXPECT_EQ(list.json()["jobs"][0]["kind"], "reconstruct");
  EXPECT_EQ(p.wait_for_job(p.token_a, job_id, 120)["state"], "succeeded");
  EXPECT_NE(p.server().stderr_text().find("serve.queued_missing_job"), std::string::npos) << p.server().stderr_text();
  // Queued once: a second restart adds nothing.
  p.server().terminate();
  p.restart();
  EXPECT_EQ(p.http()
                .request("GET", "/api/v1/jobs?session_id=" + std::to_string(session_id), "", bearer(p.token_a))
                .json()["jobs"]
                .size(),
            1u);
  EXPECT_EQ(integrity(p.data()), "ok");
}

TEST(ServerCrash, AnUploadKilledMidChunkResumesFromWhatReachedTheDisk) {
  Platform p;
  const std::string& bytes = simulated_bundle().bytes;
  const std::int64_t visit = p.new_visit(p.token_a, "P");
  const std::int64_t id = p.declare_upload(p.token_a, visit, bytes).json()["id"];
  const std::size_t sent = bytes.size() / 2;
  auto headers = bearer(p.token_a);
  headers["Upload-Offset"] = "0";
  HttpClient raw("127.0.0.1", p.server().port());
  raw.send_partial("PUT", "/api/v1/uploads/" + std::to_string(id), bytes.substr(0, sent), bytes.size(), headers);
  const fs::path part = p.data() / "uploads" / (std::to_string(id) + ".part");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (fs::file_size(part) < sent && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(fs::file_size(part), sent);
  p.server().kill_hard();  // mid-request: the body is half sent

  EXPECT_EQ(integrity(p.data()), "ok");
  p.restart();
  const HttpReply state = p.http().request("GET", "/api/v1/uploads/" + std::to_string(id), "", bearer(p.token_a));
  ASSERT_EQ(state.status, 200);
  EXPECT_EQ(state.json()["state"], "receiving");
  EXPECT_EQ(state.json()["offset"], sent);
  const HttpReply done = p.put_chunks(p.token_a, id, bytes, state.json()["offset"], 1 << 20);
  ASSERT_EQ(done.status, 201) << done.body;
  EXPECT_EQ(done.json()["session"]["bundle_sha256"], simulated_bundle().sha256);
  EXPECT_EQ(integrity(p.data()), "ok");
}

TEST(ServerCrash, AJobKilledMidRunIsRequeuedAndFinishesWithEachArtifactOnce) {
  Platform p;
  const nlohmann::json uploaded = p.upload_session(p.token_a, "P", "reconstruct");
  const std::int64_t job_id = uploaded["job"]["id"];
  nlohmann::json job = p.wait_for_job(p.token_a, job_id, 60, "running");
  ASSERT_EQ(job["state"], "running");
  // Wait for real progress so the kill lands inside the engine, not before it.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (job["progress"]["stage"] == "" && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    job = p.http().request("GET", "/api/v1/jobs/" + std::to_string(job_id), "", bearer(p.token_a)).json();
  }
  ASSERT_EQ(job["state"], "running") << job.dump();
  p.server().kill_hard();

  EXPECT_EQ(integrity(p.data()), "ok");
  p.restart();
  EXPECT_NE(p.server().stderr_text().find("re-queued 1 job"), std::string::npos) << p.server().stderr_text();
  const nlohmann::json finished = p.wait_for_job(p.token_a, job_id, 120);
  ASSERT_EQ(finished["state"], "succeeded") << finished.dump();
  EXPECT_EQ(finished["attempts"], 2);
  const nlohmann::json artifacts =
      p.http().request("GET", "/api/v1/jobs/" + std::to_string(job_id) + "/artifacts", "", bearer(p.token_a)).json();
  std::set<std::string> names;
  for (const auto& a : artifacts["artifacts"]) names.insert(a["name"]);
  EXPECT_EQ(names.size(), artifacts["artifacts"].size());
  EXPECT_TRUE(names.count("poses.json") && names.count("volume.mha"));
  EXPECT_EQ(files_in(p.data() / "blobs" / "tmp"), 0u);
  EXPECT_EQ(integrity(p.data()), "ok");
}

TEST(ServerCrash, SigtermRequeuesTheRunningJobAndClosesWebSocketsCleanly) {
  Platform p;
  const nlohmann::json uploaded = p.upload_session(p.token_a, "P", "reconstruct");
  const std::int64_t job_id = uploaded["job"]["id"];
  ASSERT_EQ(p.wait_for_job(p.token_a, job_id, 60, "running")["state"], "running");
  WsClient ws("127.0.0.1", p.server().port(), p.token_a);
  ws.receive(std::chrono::seconds(5));
  const auto started = std::chrono::steady_clock::now();
  EXPECT_EQ(p.server().terminate(), 0) << p.server().stderr_text();
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(30));
  while (ws.receive(std::chrono::seconds(10))) {
  }
  EXPECT_TRUE(ws.closed_by_server());
  {
    storage::Database db(p.data() / "skinmap.db");
    storage::Statement st = db.prepare("SELECT state, attempts FROM jobs WHERE id = ?");
    st.bind(1, job_id);
    ASSERT_TRUE(st.step());
    EXPECT_EQ(st.text(0), "queued");
    EXPECT_EQ(st.int64(1), 0);  // a graceful stop does not use up an attempt
  }
  p.restart();
  EXPECT_EQ(p.wait_for_job(p.token_a, job_id, 120)["state"], "succeeded");
}

}  // namespace
}  // namespace skinmap::testing
