#include "storage/blob_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "storage/sha256.h"

namespace fs = std::filesystem;

namespace skinmap::storage {
namespace {

std::runtime_error io_error(const std::string& what, const fs::path& path) {
  return std::runtime_error("blob store: " + what + " " + path.string() + ": " + std::strerror(errno));
}

void fsync_path(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw io_error("cannot open", path);
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw io_error("cannot fsync", path);
}

fs::path unique_temp(const fs::path& root) {
  static std::atomic<std::uint64_t> counter{0};
  return root / "tmp" /
         (std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)) + ".part");
}

}  // namespace

void fsync_directory(const fs::path& dir) { fsync_path(dir); }

struct BlobWriter::State {
  BlobStore* store = nullptr;
  fs::path temp;
  int fd = -1;
  Sha256 hasher;
  std::uint64_t size = 0;
  bool committed = false;
};

BlobWriter::BlobWriter(BlobStore& store, fs::path temp_path, int fd) : state_(std::make_unique<State>()) {
  state_->store = &store;
  state_->temp = std::move(temp_path);
  state_->fd = fd;
}

BlobWriter::~BlobWriter() {
  if (state_->fd >= 0) ::close(state_->fd);
  if (!state_->committed) {
    std::error_code ec;
    fs::remove(state_->temp, ec);
  }
}

void BlobWriter::write(const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  std::size_t left = size;
  while (left > 0) {
    const ssize_t n = ::write(state_->fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw io_error("cannot write", state_->temp);
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  state_->hasher.update(data, size);
  state_->size += size;
}

BlobRef BlobWriter::commit() {
  if (::fsync(state_->fd) != 0) throw io_error("cannot fsync", state_->temp);
  ::close(state_->fd);
  state_->fd = -1;
  BlobRef ref = state_->store->install(state_->temp, state_->hasher.finish_hex());
  state_->committed = true;
  return ref;
}

BlobStore::BlobStore(fs::path root) : root_(std::move(root)) {
  fs::create_directories(root_ / "tmp");
}

std::unique_ptr<BlobWriter> BlobStore::writer() {
  const fs::path temp = unique_temp(root_);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw io_error("cannot create", temp);
  return std::unique_ptr<BlobWriter>(new BlobWriter(*this, temp, fd));
}

BlobRef BlobStore::put_bytes(std::string_view bytes) {
  auto w = writer();
  w->write(bytes.data(), bytes.size());
  return w->commit();
}

BlobRef BlobStore::put_file(const fs::path& source) {
  const int in = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
  if (in < 0) throw io_error("cannot open", source);
  auto w = writer();
  std::vector<char> buffer(1 << 20);
  for (;;) {
    const ssize_t n = ::read(in, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      ::close(in);
      throw io_error("cannot read", source);
    }
    if (n == 0) break;
    w->write(buffer.data(), static_cast<std::size_t>(n));
  }
  ::close(in);
  return w->commit();
}

BlobRef BlobStore::adopt_file(const fs::path& source, const std::string& known_hash) {
  if (!is_sha256_hex(known_hash)) throw std::invalid_argument("blob store: malformed hash " + known_hash);
  fsync_path(source);
  return install(source, known_hash);
}

BlobRef BlobStore::install(const fs::path& temp, const std::string& hash) {
  const fs::path target = path_of(hash);
  fs::create_directories(target.parent_path());
  if (::rename(temp.c_str(), target.c_str()) != 0) throw io_error("cannot rename into", target);
  fsync_path(target.parent_path());
  return {hash, static_cast<std::uint64_t>(fs::file_size(target))};
}

bool BlobStore::has(const std::string& hash) const {
  std::error_code ec;
  return is_sha256_hex(hash) && fs::is_regular_file(path_of(hash), ec);
}

fs::path BlobStore::path_of(const std::string& hash) const {
  if (!is_sha256_hex(hash)) throw std::invalid_argument("blob store: malformed hash " + hash);
  return root_ / hash.substr(0, 2) / hash;
}

std::uint64_t BlobStore::size_of(const std::string& hash) const { return fs::file_size(path_of(hash)); }

std::size_t BlobStore::remove_stale_temporaries() {
  std::size_t removed = 0;
  for (const auto& entry : fs::directory_iterator(root_ / "tmp")) {
    std::error_code ec;
    if (fs::remove(entry.path(), ec)) ++removed;
  }
  return removed;
}

}  // namespace skinmap::storage
