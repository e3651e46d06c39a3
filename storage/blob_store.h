// Content-addressed blob store on the file system: ROOT/ab/abcdef... named by SHA-256.
//
// A blob is written to ROOT/tmp/, fsynced, renamed into place and its directory
// fsynced, so a crash at any moment leaves either no blob or the whole blob; the
// database refers to a hash only after put*() has returned. Leftover temporaries of a
// killed writer are removed by remove_stale_temporaries() at start.
//
// Thread-safe: concurrent puts of the same content are harmless (same bytes, atomic rename).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace skinmap::storage {

struct BlobRef {
  std::string hash;  // 64 lowercase hex digits
  std::uint64_t size = 0;
};

// Streams bytes into a temporary file while hashing; commit() makes it a blob.
class BlobWriter {
 public:
  ~BlobWriter();  // removes the temporary unless committed
  BlobWriter(const BlobWriter&) = delete;
  BlobWriter& operator=(const BlobWriter&) = delete;

  void write(const void* data, std::size_t size);
  BlobRef commit();

 private:
  friend class BlobStore;
  BlobWriter(class BlobStore& store, std::filesystem::path temp_path, int fd);
  struct State;
  std::unique_ptr<State> state_;
};

class BlobStore {
 public:
  explicit BlobStore(std::filesystem::path root);  // creates ROOT and ROOT/tmp

  const std::filesystem::path& root() const { return root_; }

  BlobRef put_bytes(std::string_view bytes);
  // Copies the file in (the source is left alone).
  BlobRef put_file(const std::filesystem::path& source);
  // Moves a file the caller owns in, when its hash is already known (an upload that was
  // hashed while it arrived); it is fsynced and renamed, never copied.
  BlobRef adopt_file(const std::filesystem::path& source, const std::string& known_hash);
  std::unique_ptr<BlobWriter> writer();

  bool has(const std::string& hash) const;
  // The blob's path; throws std::invalid_argument for a malformed hash, so no request
  // can name a path outside the store.
  std::filesystem::path path_of(const std::string& hash) const;
  std::uint64_t size_of(const std::string& hash) const;

  // Deletes ROOT/tmp/* (call only while no writer is active, i.e. at start).
  std::size_t remove_stale_temporaries();

 private:
  friend class BlobWriter;
  BlobRef install(const std::filesystem::path& temp, const std::string& hash);
  std::filesystem::path root_;
};

// fsyncs a directory so a rename inside it survives a crash.
void fsync_directory(const std::filesystem::path& dir);

}  // namespace skinmap::storage
