// WebSocket tickets (POST /api/v1/ws-tickets, then /api/v1/ws?ticket=...), the way a
// browser opens the socket, against a real `skinmap serve` process.
#include <gtest/gtest.h>

#include <ctime>
#include <thread>

#include "tests/server/platform_fixture.h"

namespace skinmap::testing {
namespace {

std::string new_ticket(Platform& p, const std::string& token) {
  const HttpReply r = p.http().request("POST", "/api/v1/ws-tickets", "", bearer(token));
  EXPECT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.header("cache-control"), "no-store");
  return r.json()["ticket"];
}

std::string ws_target(const std::string& ticket) { return "/api/v1/ws?ticket=" + ticket; }

TEST(ServerWsTickets, ATicketOpensOneWebSocketAndIsRefusedTheSecondTime) {
  Platform p;
  const HttpReply r = p.http().request("POST", "/api/v1/ws-tickets", "", bearer(p.token_a));
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string ticket = r.json()["ticket"];
  EXPECT_EQ(ticket.size(), 68u);
  EXPECT_EQ(ticket.substr(0, 4), "smt_");
  const std::int64_t left = r.json()["expires_at"].get<std::int64_t>() - static_cast<std::int64_t>(std::time(nullptr));
  EXPECT_GE(left, 28);
  EXPECT_LE(left, 31);

  const int port = p.server().port();
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", port, "", ws_target(ticket)), 101);
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", port, "", ws_target(ticket)), 401);
  // Neither a made-up ticket, nor the long-lived API token in the URL, nor a ticket as a bearer token.
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", port, "", ws_target("smt_" + std::string(64, 'a'))), 401);
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", port, "", ws_target(p.token_a)), 401);
  const std::string unused = new_ticket(p, p.token_a);
  EXPECT_EQ(p.http().request("GET", "/api/v1/patients", "", bearer(unused)).status, 401);
  EXPECT_EQ(p.http().request("POST", "/api/v1/ws-tickets").status, 401);
}

TEST(ServerWsTickets, AnExpiredTicketIsRefused) {
  Platform p({"--ws-ticket-ttl-s", "1"});
  const std::string ticket = new_ticket(p, p.token_a);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", p.server().port(), "", ws_target(ticket)), 401);
  const std::string fresh = new_ticket(p, p.token_a);
  EXPECT_EQ(websocket_upgrade_status("127.0.0.1", p.server().port(), "", ws_target(fresh)), 101);
}

TEST(ServerWsTickets, ASocketOpenedWithATicketSeesOnlyItsClinicsJobs) {
  Platform p;
  const nlohmann::json uploaded = p.upload_session(p.token_a, "A-ws", "reconstruct");
  const std::int64_t job_id = uploaded["job"]["id"];
  const int port = p.server().port();

  WsClient as_b("127.0.0.1", port, "", ws_target(new_ticket(p, p.token_b)));
  const auto hello_b = as_b.receive(std::chrono::seconds(5));
  ASSERT_TRUE(hello_b);
  EXPECT_EQ((*hello_b)["type"], "hello");
  const std::int64_t clinic_b = (*hello_b)["clinic_id"];
  as_b.send({{"type", "subscribe"}, {"job_id", job_id}});
  const auto refused = as_b.receive(std::chrono::seconds(5));
  ASSERT_TRUE(refused);
  EXPECT_EQ((*refused)["type"], "error") << refused->dump();

  WsClient as_a("127.0.0.1", port, "", ws_target(new_ticket(p, p.token_a)));
  const auto hello_a = as_a.receive(std::chrono::seconds(5));
  ASSERT_TRUE(hello_a);
  EXPECT_NE((*hello_a)["clinic_id"], clinic_b);
  as_a.send({{"type", "subscribe"}, {"job_id", job_id}});
  const auto subscribed = as_a.receive(std::chrono::seconds(5));
  ASSERT_TRUE(subscribed);
  EXPECT_EQ((*subscribed)["type"], "subscribed") << subscribed->dump();
  EXPECT_EQ((*subscribed)["job"]["id"], job_id);
  // Events follow on the ticket-opened socket until the job is final.
  std::string last_state;
  for (int i = 0; i < 2000 && last_state != "succeeded" && last_state != "failed"; ++i) {
    const auto m = as_a.receive(std::chrono::seconds(120));
    ASSERT_TRUE(m) << "the socket went quiet before the job ended";
    if ((*m)["type"] == "job.state") last_state = (*m)["job"]["state"];
  }
  EXPECT_EQ(last_state, "succeeded");
}

}  // namespace
}  // namespace skinmap::testing
