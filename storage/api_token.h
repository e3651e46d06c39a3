// API tokens: 32 random bytes from the kernel, shown once as "smk_" + 64 hex digits;
// only their SHA-256 is stored.
#pragma once

#include <string>

namespace skinmap::storage {

std::string generate_api_token();
// PREFIX + 64 hex digits of 32 kernel random bytes (also the server's WebSocket tickets).
std::string generate_secret(const std::string& prefix);
std::string hash_api_token(const std::string& token);
// True for the shape generate_api_token() produces (cheap check before hashing).
bool looks_like_api_token(const std::string& text);

}  // namespace skinmap::storage
