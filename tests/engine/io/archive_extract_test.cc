// Hostile archives: nothing may be written outside the extraction folder, and every
// refusal names the entry and the reason.
#include "engine/io/archive_extract.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "tests/support/archive_builder.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;
using testing::ArchiveEntry;
using testing::ArchiveFormat;
using Type = ArchiveEntry::Type;

class ArchiveExtractTest : public ::testing::TestWithParam<ArchiveFormat> {
 protected:
  ExtractionSummary extract(const std::vector<ArchiveEntry>& entries, BundleLimits limits = {}) {
    const fs::path archive = dir_ / "bundle.arc";
    testing::write_archive(archive, GetParam(), entries);
    fs::create_directories(out());
    return extract_archive(archive, out(), limits, Progress::none());
  }
  fs::path out() const { return dir_ / "out" / "x"; }  // two levels deep so ../ targets stay in dir_

  static std::string message_at(const ExtractionSummary& s, const std::string& location) {
    for (const Problem& p : s.problems)
      if (p.location == location) return p.message;
    ADD_FAILURE() << "no problem at " << location << "; problems:\n" << s.problems.to_text();
    return {};
  }

  testing::TempDir dir_;
};

ArchiveEntry file(std::string name, std::string content = "data") {
  return ArchiveEntry{Type::kFile, std::move(name), std::move(content), "", 0};
}
ArchiveEntry link(Type type, std::string name, std::string target) {
  return ArchiveEntry{type, std::move(name), "", std::move(target), 0};
}

TEST_P(ArchiveExtractTest, PlainEntriesAreExtracted) {
  const auto s = extract({file("session.json", "{}"), file("camera/000000.png", "png")});
  EXPECT_TRUE(s.problems.empty()) << s.problems.to_text();
  EXPECT_EQ(testing::read_text_file(out() / "camera/000000.png"), "png");
  EXPECT_EQ(s.bytes_written, 5u);
}

TEST_P(ArchiveExtractTest, ParentTraversalIsRefusedAndNothingLandsOutside) {
  const auto s = extract({file("../evil.txt"), file("camera/../../evil2.txt"), file("ok.txt")});
  EXPECT_EQ(message_at(s, "archive:../evil.txt"), "refused: the path contains '..'");
  EXPECT_EQ(message_at(s, "archive:camera/../../evil2.txt"), "refused: the path contains '..'");
  EXPECT_FALSE(fs::exists(dir_ / "out/evil.txt"));
  EXPECT_FALSE(fs::exists(dir_ / "evil2.txt"));
  EXPECT_TRUE(fs::exists(out() / "ok.txt"));
}

TEST_P(ArchiveExtractTest, AbsolutePathIsRefused) {
  const auto s = extract({file("/tmp/skinmap-absolute-test.txt")});
  EXPECT_EQ(message_at(s, "archive:/tmp/skinmap-absolute-test.txt"), "refused: the path is absolute");
  EXPECT_FALSE(fs::exists("/tmp/skinmap-absolute-test.txt"));
}

TEST_P(ArchiveExtractTest, DuplicateEntryIsRefusedAndTheFirstKept) {
  const auto s = extract({file("session.json", "first"), file("./session.json", "second")});
  EXPECT_EQ(message_at(s, "archive:session.json"), "refused: duplicate entry (an earlier entry has the same path)");
  EXPECT_EQ(testing::read_text_file(out() / "session.json"), "first");
}

TEST_P(ArchiveExtractTest, SymlinkEscapingTheBundleIsRefused) {
  const auto s = extract({link(Type::kSymlink, "camera/a.png", "../../../etc/passwd"),
                          link(Type::kSymlink, "camera/b.png", "/etc/passwd")});
  EXPECT_EQ(message_at(s, "archive:camera/a.png"), "refused: symlink to '../../../etc/passwd' points outside the bundle");
  EXPECT_EQ(message_at(s, "archive:camera/b.png"), "refused: symlink to '/etc/passwd' points outside the bundle");
  EXPECT_FALSE(fs::exists(fs::symlink_status(out() / "camera/a.png")));
}

TEST_P(ArchiveExtractTest, SymlinkInsideTheBundleBecomesACopy) {
  const auto s = extract({file("camera/000000.png", "frame"), link(Type::kSymlink, "camera/000001.png", "000000.png")});
  EXPECT_TRUE(s.problems.empty()) << s.problems.to_text();
  EXPECT_FALSE(fs::is_symlink(out() / "camera/000001.png"));
  EXPECT_EQ(testing::read_text_file(out() / "camera/000001.png"), "frame");
}

// Hard links and FIFOs exist only in tar.
class TarExtractTest : public ArchiveExtractTest {};
// A compression-ratio bomb needs a compressing container.
class CompressedExtractTest : public ArchiveExtractTest {};

TEST_P(TarExtractTest, HardLinkOutsideIsRefused) {
  const auto s = extract({link(Type::kHardlink, "camera/a.png", "../../etc/passwd")});
  EXPECT_EQ(message_at(s, "archive:camera/a.png"), "refused: hard link to '../../etc/passwd' points outside the bundle");
}

TEST_P(TarExtractTest, DeviceLikeEntriesAreRefused) {
  const auto s = extract({ArchiveEntry{Type::kFifo, "pipe", "", "", 0}});
  EXPECT_EQ(message_at(s, "archive:pipe"), "refused: not a regular file, folder or link (device, FIFO or socket)");
}

TEST_P(ArchiveExtractTest, TooManyEntriesStopsExtraction) {
  std::vector<ArchiveEntry> entries;
  for (int i = 0; i < 20; ++i) entries.push_back(file("f" + std::to_string(i)));
  BundleLimits limits;
  limits.max_entries = 10;
  const auto s = extract(entries, limits);
  EXPECT_TRUE(s.stopped_at_limit);
  EXPECT_EQ(message_at(s, "bundle.arc"), "it has more than 10 entries (limit max_entries)");
}

TEST_P(ArchiveExtractTest, BombIsStoppedWhileInflatingNotAfter) {
  ArchiveEntry bomb = file("camera.avi");
  bomb.zero_bytes = 64ULL << 20;
  BundleLimits limits;
  limits.max_total_bytes = 8ULL << 20;
  limits.max_compression_ratio = 0.0;  // test the total alone
  const auto s = extract({bomb}, limits);
  EXPECT_TRUE(s.stopped_at_limit);
  EXPECT_LE(s.bytes_written, (8ULL << 20) + (1 << 16));
  EXPECT_FALSE(fs::exists(out() / "camera.avi")) << "a partial file must not be left behind";
}

TEST_P(CompressedExtractTest, CompressionRatioBombIsStopped) {
  ArchiveEntry bomb = file("x.png");
  bomb.zero_bytes = 256ULL << 20;  // deflates about 1000:1
  const auto s = extract({bomb});
  EXPECT_TRUE(s.stopped_at_limit);
  EXPECT_NE(message_at(s, "archive:x.png").find("max_compression_ratio"), std::string::npos);
}

std::string format_name(const ::testing::TestParamInfo<ArchiveFormat>& param_info) {
  switch (param_info.param) {
    case ArchiveFormat::kTar: return "Tar";
    case ArchiveFormat::kTarGz: return "TarGz";
    case ArchiveFormat::kZip: return "Zip";
  }
  return "Unknown";
}

INSTANTIATE_TEST_SUITE_P(Formats, ArchiveExtractTest,
                         ::testing::Values(ArchiveFormat::kTar, ArchiveFormat::kTarGz, ArchiveFormat::kZip), format_name);
INSTANTIATE_TEST_SUITE_P(Formats, TarExtractTest, ::testing::Values(ArchiveFormat::kTar, ArchiveFormat::kTarGz),
                         format_name);
INSTANTIATE_TEST_SUITE_P(Formats, CompressedExtractTest, ::testing::Values(ArchiveFormat::kTarGz, ArchiveFormat::kZip),
                         format_name);

TEST(ArchiveExtract, RefusesANonEmptyDestination) {
  testing::TempDir dir;
  testing::write_text_file(dir / "out/existing", "x");
  testing::write_archive(dir / "a.tar", ArchiveFormat::kTar, {file("a")});
  EXPECT_THROW(extract_archive(dir / "a.tar", dir / "out", {}, Progress::none()), Error);
}

}  // namespace
}  // namespace skinmap
