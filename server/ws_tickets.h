// Short-lived, single-use tickets for the WebSocket upgrade. Browsers cannot set an
// Authorization header on a WebSocket, and a long-lived token in a URL ends up in logs
// and history; so a client trades its bearer token for a ticket (POST /api/v1/ws-tickets)
// and opens /api/v1/ws?ticket=... within the ticket's lifetime. Only the tickets'
// SHA-256 is held, in memory: a restart invalidates them, which costs a client one
// more POST. Thread-safe.
#pragma once

#include <chrono>
#include <cstddef>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "storage/records.h"

namespace skinmap::server {

struct WsTicket {
  std::string ticket;         // "smt_" + 64 hex digits, shown once
  std::int64_t expires_at{};  // Unix seconds
};

class WsTickets {
 public:
  // `ttl`: how long a ticket may wait for its upgrade; `capacity`: outstanding tickets
  // beyond which the oldest are dropped (a client hammering the route cannot grow memory).
  explicit WsTickets(std::chrono::milliseconds ttl, std::size_t capacity = 10000);

  WsTicket issue(const storage::TokenGrant& grant);
  // The grant of an unexpired, unused ticket; the ticket is spent either way.
  std::optional<storage::TokenGrant> redeem(const std::string& ticket);
  std::size_t outstanding() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    storage::TokenGrant grant;
    Clock::time_point expires;
    std::uint64_t order;
  };
  void drop_expired(Clock::time_point now);

  std::chrono::milliseconds ttl_;
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry> by_hash_;
  std::uint64_t next_order_ = 0;
};

bool looks_like_ws_ticket(const std::string& text);

}  // namespace skinmap::server
