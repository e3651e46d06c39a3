#include "server/ws_tickets.h"

#include <algorithm>
#include <ctime>

#include "storage/api_token.h"
#include "storage/sha256.h"

namespace skinmap::server {

WsTickets::WsTickets(std::chrono::milliseconds ttl, std::size_t capacity) : ttl_(ttl), capacity_(capacity) {}

WsTicket WsTickets::issue(const storage::TokenGrant& grant) {
  WsTicket out;
  out.ticket = storage::generate_secret("smt_");
  const auto now = Clock::now();
  out.expires_at = static_cast<std::int64_t>(std::time(nullptr)) +
                   std::chrono::duration_cast<std::chrono::seconds>(ttl_ + std::chrono::milliseconds(999)).count();
  std::lock_guard lock(mutex_);
  drop_expired(now);
  while (by_hash_.size() >= capacity_) {
    const auto oldest = std::min_element(by_hash_.begin(), by_hash_.end(),
                                         [](const auto& a, const auto& b) { return a.second.order < b.second.order; });
    by_hash_.erase(oldest);
  }
  by_hash_[storage::sha256_hex(out.ticket)] = Entry{grant, now + ttl_, next_order_++};
  return out;
}

std::optional<storage::TokenGrant> WsTickets::redeem(const std::string& ticket) {
  if (!looks_like_ws_ticket(ticket)) return std::nullopt;
  const std::string hash = storage::sha256_hex(ticket);
  std::lock_guard lock(mutex_);
  const auto it = by_hash_.find(hash);
  if (it == by_hash_.end()) return std::nullopt;
  const Entry entry = it->second;
  by_hash_.erase(it);
  if (Clock::now() >= entry.expires) return std::nullopt;
  return entry.grant;
}

std::size_t WsTickets::outstanding() const {
  std::lock_guard lock(mutex_);
  return by_hash_.size();
}

void WsTickets::drop_expired(Clock::time_point now) {
  for (auto it = by_hash_.begin(); it != by_hash_.end();) {
    it = it->second.expires <= now ? by_hash_.erase(it) : std::next(it);
  }
}

bool looks_like_ws_ticket(const std::string& text) {
  return text.size() == 68 && text.compare(0, 4, "smt_") == 0 && storage::is_sha256_hex(text.substr(4));
}

}  // namespace skinmap::server
