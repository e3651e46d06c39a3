#include "storage/blob_store.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "storage/sha256.h"
#include "tests/support/temp_dir.h"

namespace fs = std::filesystem;

namespace skinmap::storage {
namespace {

std::size_t count_files(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

TEST(BlobStore, StoresBytesUnderTheirSha256AndReadsThemBack) {
  testing::TempDir dir;
  BlobStore store(dir / "blobs");
  const BlobRef ref = store.put_bytes("hello blob");
  EXPECT_EQ(ref.hash, sha256_hex("hello blob"));
  EXPECT_EQ(ref.size, 10u);
  EXPECT_TRUE(store.has(ref.hash));
  EXPECT_EQ(store.path_of(ref.hash), dir / "blobs" / ref.hash.substr(0, 2) / ref.hash);
  EXPECT_EQ(testing::read_text_file(store.path_of(ref.hash)), "hello blob");
}

TEST(BlobStore, SameContentTwiceIsOneBlob) {
  testing::TempDir dir;
  BlobStore store(dir / "blobs");
  const BlobRef a = store.put_bytes("same");
  testing::write_text_file(dir / "src.bin", "same");
  const BlobRef b = store.put_file(dir / "src.bin");
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(count_files(dir / "blobs"), 1u);
  EXPECT_TRUE(fs::exists(dir / "src.bin"));  // put_file copies
}

TEST(BlobStore, AdoptMovesAFileInWithoutCopying) {
  testing::TempDir dir;
  BlobStore store(dir / "blobs");
  testing::write_text_file(dir / "upload.part", "uploaded bytes");
  const BlobRef ref = store.adopt_file(dir / "upload.part", sha256_hex("uploaded bytes"));
  EXPECT_FALSE(fs::exists(dir / "upload.part"));
  EXPECT_EQ(testing::read_text_file(store.path_of(ref.hash)), "uploaded bytes");
}

TEST(BlobStore, MalformedHashesNeverBecomePaths) {
  testing::TempDir dir;
  BlobStore store(dir / "blobs");
  EXPECT_THROW(store.path_of("../../etc/passwd"), std::invalid_argument);
  EXPECT_THROW(store.path_of(std::string(64, 'G')), std::invalid_argument);
  EXPECT_FALSE(store.has("../x"));
}

TEST(BlobStore, AnAbandonedWriterLeavesNothingBehind) {
  testing::TempDir dir;
  BlobStore store(dir / "blobs");
  {
    auto w = store.writer();
    w->write("partial", 7);
  }
  EXPECT_EQ(count_files(dir / "blobs"), 0u);
}

// A writer process killed mid-blob leaves only a temporary, never a file under a hash
// name; the next open removes the temporary.
TEST(BlobStore, KilledWriterNeverLeavesAHalfBlobUnderAHashName) {
  testing::TempDir dir;
  const fs::path root = dir / "blobs";
  BlobStore(root).remove_stale_temporaries();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    BlobStore store(root);
    auto w = store.writer();
    std::string chunk(1 << 16, 'x');
    for (;;) w->write(chunk.data(), chunk.size());  // until killed
  }
  // Wait until the child has written something, then kill it mid-write.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (count_files(root) == 0 || fs::file_size(fs::directory_iterator(root / "tmp")->path()) < (1 << 20)) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));

  std::size_t outside_tmp = 0;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file() && e.path().parent_path() != root / "tmp") ++outside_tmp;
  }
  EXPECT_EQ(outside_tmp, 0u);
  BlobStore reopened(root);
  EXPECT_EQ(reopened.remove_stale_temporaries(), 1u);
  EXPECT_EQ(count_files(root), 0u);
}

TEST(Sha256, MatchesTheFips180KnownAnswers) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  Sha256 streamed;
  streamed.update("a");
  streamed.update("bc");
  EXPECT_EQ(streamed.finish_hex(), sha256_hex("abc"));
}

}  // namespace
}  // namespace skinmap::storage
