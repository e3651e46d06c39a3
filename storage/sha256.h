// SHA-256 of byte streams (OpenSSL libcrypto), as lowercase hex: the blob store's
// content address and the form in which API tokens are stored.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace skinmap::storage {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(const void* data, std::size_t size);
  void update(std::string_view bytes) { update(bytes.data(), bytes.size()); }
  // The digest as 64 lowercase hex digits; the hasher may not be used afterwards.
  std::string finish_hex();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

std::string sha256_hex(std::string_view bytes);
// Streams the file; throws std::runtime_error when it cannot be read.
std::string sha256_file_hex(const std::filesystem::path& path);
// True for 64 lowercase hex digits.
bool is_sha256_hex(std::string_view text);

}  // namespace skinmap::storage
