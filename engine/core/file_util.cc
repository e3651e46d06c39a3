#include "engine/core/file_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>

#include "engine/core/error.h"

namespace skinmap {
namespace fs = std::filesystem;

std::string read_file_limited(const fs::path& path, std::uint64_t max_bytes) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw Error(ErrorKind::kIo, "read file", path.string(), ec.message());
  if (size > max_bytes) {
    throw Error(ErrorKind::kLimitExceeded, "read file", path.string(),
                "it is " + std::to_string(size) + " bytes, more than the limit of " +
                    std::to_string(max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::kIo, "open file", path.string(), std::strerror(errno));
  std::string bytes(size, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uint64_t>(in.gcount()) != size) {
    throw Error(ErrorKind::kIo, "read file", path.string(), "the file shrank while it was read");
  }
  return bytes;
}

namespace {

std::string temporary_name_for(const fs::path& target) {
  static thread_local std::mt19937_64 random(std::random_device{}());
  return "." + target.filename().string() + ".tmp-" + std::to_string(random() % 1000000007ULL);
}

void fsync_directory(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

void write_file_atomically(const fs::path& path, std::string_view bytes) {
  const fs::path dir = path.parent_path();
  const fs::path temporary = (dir.empty() ? fs::path(".") : dir) / temporary_name_for(path);
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(ErrorKind::kIo, "create file", temporary.string(), std::strerror(errno));
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      ::unlink(temporary.c_str());
      throw Error(ErrorKind::kIo, "write file", path.string(), why);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(temporary.c_str());
    throw Error(ErrorKind::kIo, "flush file", path.string(), why);
  }
  if (::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(temporary.c_str());
    throw Error(ErrorKind::kIo, "replace file", path.string(), why);
  }
  fsync_directory(dir);
}

bool resolves_inside(const fs::path& root, const fs::path& path) {
  std::error_code ec;
  const fs::path real_root = fs::weakly_canonical(root, ec);
  if (ec) return false;
  const fs::path real_path = fs::weakly_canonical(path, ec);
  if (ec) return false;
  auto r = real_root.begin();
  auto p = real_path.begin();
  for (; r != real_root.end(); ++r, ++p) {
    if (r->empty()) continue;  // trailing separator
    if (p == real_path.end() || *r != *p) return false;
  }
  return true;
}

std::string unsafe_relative_path_reason(std::string_view path) {
  if (path.empty()) return "the path is empty";
  if (path.find('\0') != std::string_view::npos) return "the path contains a NUL byte";
  if (path.front() == '/') return "the path is absolute";
  if (path.find('\\') != std::string_view::npos) return "the path contains a backslash";
  if (path.size() >= 2 && path[1] == ':') return "the path starts with a drive letter";
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (path.substr(start, end - start) == "..") return "the path contains '..'";
    start = end + 1;
  }
  return {};
}

}  // namespace skinmap
