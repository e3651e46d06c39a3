#include "storage/api_token.h"

#include <sys/random.h>

#include <cerrno>
#include <stdexcept>

#include "storage/sha256.h"

namespace skinmap::storage {

std::string generate_api_token() { return generate_secret("smk_"); }

std::string generate_secret(const std::string& prefix) {
  unsigned char bytes[32];
  std::size_t got = 0;
  while (got < sizeof bytes) {
    const ssize_t n = ::getrandom(bytes + got, sizeof bytes - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error("secret: the kernel gave no random bytes");
    got += static_cast<std::size_t>(n);
  }
  static const char* kHex = "0123456789abcdef";
  std::string token = prefix;
  for (unsigned char b : bytes) {
    token.push_back(kHex[b >> 4]);
    token.push_back(kHex[b & 15]);
  }
  return token;
}

std::string hash_api_token(const std::string& token) { return sha256_hex(token); }

bool looks_like_api_token(const std::string& text) {
  return text.size() == 68 && text.compare(0, 4, "smk_") == 0 && is_sha256_hex(text.substr(4));
}

}  // namespace skinmap::storage
