#include "engine/io/metaimage.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "engine/core/error.h"
#include "tests/support/shared_data.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;
using testing::read_text_file;
using testing::TempDir;
using testing::write_text_file;

Volume8 random_volume(std::array<int, 3> dims, std::uint32_t seed) {
  Volume8 v;
  v.dims = dims;
  v.spacing = {0.3, 0.45, 0.7};
  v.offset = {-57.0272, 168.545, 1e-7};
  const double c = std::cos(0.3), s = std::sin(0.3);
  v.direction = {c, -s, 0, s, c, 0, 0, 0, 1};
  std::mt19937 random(seed);
  v.voxels.resize(static_cast<std::size_t>(dims[0]) * dims[1] * dims[2]);
  for (auto& x : v.voxels) x = static_cast<std::uint8_t>(random() & 0xff);
  return v;
}

// Runs f, expects a skinmap::Error of `kind` whose message holds every one of `parts`.
void expect_error(const std::function<void()>& f, ErrorKind kind,
                  const std::vector<std::string>& parts) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    const std::string message = e.what();
    for (const auto& part : parts)
      EXPECT_NE(message.find(part), std::string::npos)
          << "missing \"" << part << "\" in: " << message;
    return;
  }
  ADD_FAILURE() << "expected an error of kind " << to_string(kind);
}

// A written file split at the end of its header, for tests that damage one part.
struct FileParts {
  std::string header;
  std::string data;
};

FileParts split_file(const fs::path& path) {
  const std::string bytes = read_text_file(path);
  const std::string marker = "ElementDataFile = LOCAL\n";
  const std::size_t at = bytes.find(marker);
  EXPECT_NE(at, std::string::npos);
  return {bytes.substr(0, at + marker.size()), bytes.substr(at + marker.size())};
}

std::string replace_line(std::string header, const std::string& key, const std::string& line) {
  const std::size_t at = header.find(key + " =");
  EXPECT_NE(at, std::string::npos) << key;
  const std::size_t end = header.find('\n', at);
  return header.replace(at, end - at, line);
}

std::vector<fs::path> entries_of(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename());
  std::sort(out.begin(), out.end());
  return out;
}

void expect_same_volume(const Volume8& a, const Volume8& b) {
  EXPECT_EQ(a.dims, b.dims);
  EXPECT_EQ(a.spacing, b.spacing);  // shortest round-trip formatting: exact
  EXPECT_EQ(a.offset, b.offset);
  EXPECT_EQ(a.direction, b.direction);
  EXPECT_TRUE(a.voxels == b.voxels);
}

// ---- round trips ----------------------------------------------------------------------

TEST(MetaImage, RoundTripRawVolume) {
  TempDir dir;
  const Volume8 v = random_volume({17, 9, 5}, 42);
  write_volume_mha(dir / "v.mha", v, false);
  expect_same_volume(read_volume_mha(dir / "v.mha"), v);

  const FileParts parts = split_file(dir / "v.mha");
  EXPECT_EQ(parts.header.rfind(
                "ObjectType = Image\nNDims = 3\nBinaryData = True\n"
                "BinaryDataByteOrderMSB = False\nCompressedData = False\nTransformMatrix = ",
                0),
            0u)
      << parts.header;
  EXPECT_NE(parts.header.find(
                "AnatomicalOrientation = RAI\nElementSpacing = 0.3 0.45 0.7\nDimSize = 17 9 5\n"
                "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
            std::string::npos)
      << parts.header;
  EXPECT_EQ(parts.data.size(), v.voxels.size());
  EXPECT_EQ(entries_of(dir.path()), std::vector<fs::path>{"v.mha"});  // no temporary left
}

TEST(MetaImage, RoundTripCompressedVolume) {
  TempDir dir;
  Volume8 v = random_volume({31, 7, 11}, 7);
  for (std::size_t i = 0; i < v.voxels.size() / 2; ++i)
    v.voxels[i] = 0;  // some compressible content
  write_volume_mha(dir / "v.mha", v, true);
  expect_same_volume(read_volume_mha(dir / "v.mha"), v);

  const MetaImageHeader h = read_metaimage_header(dir / "v.mha");
  EXPECT_TRUE(h.compressed);
  ASSERT_TRUE(h.compressed_data_size.has_value());
  EXPECT_EQ(*h.compressed_data_size, fs::file_size(dir / "v.mha") - h.data_offset);
  EXPECT_LT(*h.compressed_data_size, v.voxels.size());
}

TEST(MetaImage, SliceReaderStreamsCompressedSlicesLargerThanItsInputBuffer) {
  TempDir dir;
  const Volume8 v = random_volume({601, 503, 3}, 3);  // random: ~300 KB compressed per slice
  write_volume_mha(dir / "v.mha", v, true);
  MetaImageSliceReader reader(dir / "v.mha");
  ASSERT_EQ(reader.slice_count(), 3);
  ASSERT_EQ(reader.slice_bytes(), 601u * 503u);
  std::vector<std::uint8_t> slice;
  for (std::int64_t k = 0; k < 3; ++k) {
    EXPECT_EQ(reader.next_slice(), k);
    ASSERT_TRUE(reader.read_next(slice));
    EXPECT_TRUE(std::equal(slice.begin(), slice.end(), v.voxels.begin() + k * 601 * 503)) << k;
  }
  EXPECT_FALSE(reader.read_next(slice));
}

TEST(MetaImage, RoundTripFloat4dWithChannelsAndExtraFields) {
  TempDir dir;
  MetaImageHeader d;
  d.ndims = 4;
  d.dim_size = {3, 5, 2, 3};
  d.element_type = MetaElementType::kFloat;
  d.channels = 2;
  d.spacing = {1, 2, 3, 0.25};
  d.extra_fields = {{"Kinds", "domain domain domain list"},
                    {"Seq_Frame0000_Timestamp", "1.5"},
                    {"Seq_Frame0001_Timestamp", "2.5"}};
  std::vector<float> values(3 * 5 * 2 * 3 * 2);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = static_cast<float>(i) * -0.37f;
  for (const bool compress : {false, true}) {
    const fs::path path = dir / (compress ? "z.mha" : "r.mha");
    write_metaimage(path, d, reinterpret_cast<const std::uint8_t*>(values.data()),
                    values.size() * sizeof(float), compress);
    const MetaImage image = read_metaimage(path);
    EXPECT_EQ(image.header.ndims, 4);
    EXPECT_EQ(image.header.dim_size, d.dim_size);
    EXPECT_EQ(image.header.element_type, MetaElementType::kFloat);
    EXPECT_EQ(image.header.channels, 2);
    EXPECT_EQ(image.header.spacing, d.spacing);
    EXPECT_EQ(image.header.offset, std::vector<double>(4, 0.0));
    EXPECT_EQ(image.header.transform_matrix.size(), 16u);
    EXPECT_EQ(image.header.extra_fields, d.extra_fields);
    EXPECT_EQ(image.header.field("Seq_Frame0001_Timestamp"), std::optional<std::string>("2.5"));
    EXPECT_FALSE(image.header.field("Seq_Frame0002_Timestamp").has_value());
    ASSERT_EQ(image.data.size(), values.size() * sizeof(float));
    EXPECT_EQ(std::memcmp(image.data.data(), values.data(), image.data.size()), 0);
    EXPECT_EQ(image.header.slice_count(), 3);
    EXPECT_EQ(image.header.slice_bytes(), 3u * 5 * 2 * 2 * sizeof(float));
  }
}

TEST(MetaImage, ReadsMhdWithExternalRawCrlfAndLooseSpacing) {
  TempDir dir;
  std::vector<std::uint16_t> values(5 * 3);
  for (std::size_t i = 0; i < values.size(); ++i)
    values[i] = static_cast<std::uint16_t>(i * 4099 + 1);
  write_text_file(dir / "data.raw",
                  std::string(reinterpret_cast<const char*>(values.data()), values.size() * 2));
  write_text_file(
      dir / "image.mhd",
      "ObjectType=Image\r\nNDims   =   2\r\nDimSize = 5 3   \r\n\r\nElementType = MET_USHORT\r\n"
      "ElementSpacing = 0.1 0.2\r\nOrigin = 1 -2\r\nRotation = 0 1 1 0\r\nAnatomicalOrientation = "
      "RA\r\n"
      "Comment = made by hand\r\nElementDataFile = data.raw\r\n");
  const MetaImage image = read_metaimage(dir / "image.mhd");
  EXPECT_EQ(image.header.element_data_file, "data.raw");
  EXPECT_EQ(image.header.dim_size, (std::vector<std::int64_t>{5, 3}));
  EXPECT_EQ(image.header.spacing, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(image.header.offset, (std::vector<double>{1, -2}));
  EXPECT_EQ(image.header.transform_matrix, (std::vector<double>{0, 1, 1, 0}));
  EXPECT_EQ(image.header.anatomical_orientation, "RA");
  EXPECT_EQ(image.header.field("Comment"), std::optional<std::string>("made by hand"));
  ASSERT_EQ(image.data.size(), values.size() * 2);
  EXPECT_EQ(std::memcmp(image.data.data(), values.data(), image.data.size()), 0);

  fs::remove(dir / "data.raw");
  expect_error([&] { read_metaimage(dir / "image.mhd"); }, ErrorKind::kIo,
               {"image.mhd, key ElementDataFile", "cannot open the data file"});
}

TEST(MetaImage, ConvertsMsbShortToHostOrder) {
  TempDir dir;
  const std::vector<std::int16_t> values = {-2, 300, 0x1234, -32768, 32767, 0};
  std::string be;
  for (std::int16_t v : values) {
    const auto u = static_cast<std::uint16_t>(v);
    be += static_cast<char>(u >> 8);
    be += static_cast<char>(u & 0xff);
  }
  write_text_file(
      dir / "be.mha",
      "ObjectType = Image\nNDims = 2\nBinaryData = True\nBinaryDataByteOrderMSB = True\n"
      "DimSize = 3 2\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" +
          be);
  const MetaImage image = read_metaimage(dir / "be.mha");
  EXPECT_TRUE(image.header.byte_order_msb);
  std::vector<std::int16_t> got(values.size());
  ASSERT_EQ(image.data.size(), got.size() * 2);
  std::memcpy(got.data(), image.data.data(), image.data.size());
  EXPECT_EQ(got, values);

  // Written back, the file is LSB and reads to the same values.
  write_metaimage(dir / "le.mha", image.header, image.data.data(), image.data.size(), false);
  const MetaImage again = read_metaimage(dir / "le.mha");
  EXPECT_FALSE(again.header.byte_order_msb);
  EXPECT_EQ(again.data, image.data);
}

// ---- rejection --------------------------------------------------------------------------

class MetaImageReject : public ::testing::Test {
 protected:
  TempDir dir;
  fs::path write_header(const std::string& header, const std::string& data = std::string(24, 'x')) {
    const fs::path path = dir / "bad.mha";
    write_text_file(path, header + data);
    return path;
  }
};

TEST_F(MetaImageReject, TruncatedRawData) {
  write_volume_mha(dir / "v.mha", random_volume({5, 4, 3}, 1), false);
  fs::resize_file(dir / "v.mha", fs::file_size(dir / "v.mha") - 10);
  expect_error([&] { read_volume_mha(dir / "v.mha"); }, ErrorKind::kInvalidData,
               {"v.mha", "truncated data", "60 bytes", "only 50 data bytes"});
}

TEST_F(MetaImageReject, TrailingRawBytes) {
  write_volume_mha(dir / "v.mha", random_volume({5, 4, 3}, 1), false);
  const FileParts p = split_file(dir / "v.mha");
  write_text_file(dir / "v.mha", p.header + p.data + "junk");
  expect_error([&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData,
               {"v.mha", "4 unexpected bytes"});
}

TEST_F(MetaImageReject, WrongCompressedDataSize) {
  write_volume_mha(dir / "v.mha", random_volume({9, 8, 7}, 2), true);
  const FileParts p = split_file(dir / "v.mha");
  const std::string wrong = std::to_string(p.data.size() + 1);
  write_text_file(
      dir / "v.mha",
      replace_line(p.header, "CompressedDataSize", "CompressedDataSize = " + wrong) + p.data);
  expect_error(
      [&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData,
      {"v.mha", "CompressedDataSize = " + wrong, "holds " + std::to_string(p.data.size())});
}

TEST_F(MetaImageReject, CorruptZlibStream) {
  write_volume_mha(dir / "v.mha", random_volume({9, 8, 7}, 2), true);
  const FileParts p = split_file(dir / "v.mha");
  std::string bad_header = p.data;
  bad_header[0] = 0x12;  // not a zlib or gzip header
  write_text_file(dir / "v.mha", p.header + bad_header);
  expect_error([&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData,
               {"v.mha", "byte ", "corrupt zlib stream (incorrect header check)"});

  std::string bad_body = p.data;
  for (std::size_t i = bad_body.size() / 3; i < bad_body.size() / 2; ++i)
    bad_body[i] = static_cast<char>(0xff);
  write_text_file(dir / "v.mha", p.header + bad_body);
  expect_error([&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData, {"v.mha", "byte "});
}

TEST_F(MetaImageReject, TruncatedZlibStream) {
  write_volume_mha(dir / "v.mha", random_volume({9, 8, 7}, 2), true);
  const FileParts p = split_file(dir / "v.mha");
  const std::string half = p.data.substr(0, p.data.size() / 2);
  write_text_file(dir / "v.mha",
                  replace_line(p.header, "CompressedDataSize",
                               "CompressedDataSize = " + std::to_string(half.size())) +
                      half);
  expect_error([&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData,
               {"v.mha", "truncated"});
}

TEST_F(MetaImageReject, CompressedDataInflateToOtherSize) {
  write_volume_mha(dir / "v.mha", random_volume({9, 8, 7}, 2), true);
  const FileParts p = split_file(dir / "v.mha");
  write_text_file(dir / "v.mha", replace_line(p.header, "DimSize", "DimSize = 9 8 8") + p.data);
  expect_error([&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData,
               {"v.mha", "inflate to only 504 bytes", "promise 576"});
  write_text_file(dir / "v.mha", replace_line(p.header, "DimSize", "DimSize = 9 8 6") + p.data);
  expect_error([&] { read_metaimage(dir / "v.mha"); }, ErrorKind::kInvalidData,
               {"v.mha", "inflate to more than the 432 bytes"});
}

TEST_F(MetaImageReject, MissingDimSize) {
  const auto path = write_header(
      "ObjectType = Image\nNDims = 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n");
  expect_error([&] { read_metaimage_header(path); }, ErrorKind::kInvalidData,
               {"bad.mha", "missing DimSize"});
}

TEST_F(MetaImageReject, DimSizeCountAndSign) {
  auto path =
      write_header("NDims = 3\nDimSize = 2 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n");
  expect_error([&] { read_metaimage_header(path); }, ErrorKind::kInvalidData,
               {"key DimSize at byte 10", "expected 3 sizes"});
  path = write_header(
      "NDims = 3\nDimSize = 2 0 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n");
  expect_error([&] { read_metaimage_header(path); }, ErrorKind::kInvalidData,
               {"DimSize", "\"0\" is not a positive integer"});
  path = write_header(
      "NDims = 5\nDimSize = 1 1 1 1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n");
  expect_error([&] { read_metaimage_header(path); }, ErrorKind::kInvalidData,
               {"NDims must be 2, 3 or 4"});
}

TEST_F(MetaImageReject, HugeDimSizeFailsBeforeAllocating) {
  auto path = write_header(
      "NDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_UCHAR\nElementDataFile = "
      "LOCAL\n");
  expect_error([&] { read_metaimage(path); }, ErrorKind::kLimitExceeded,
               {"bad.mha", "DimSize", "exceeds the limit of 4294967296 bytes"});
  // Would overflow 64 bits if multiplied naively.
  path = write_header(
      "NDims = 3\nDimSize = 9223372036854775807 9223372036854775807 4\nElementType = MET_DOUBLE\n"
      "ElementDataFile = LOCAL\n");
  expect_error([&] { MetaImageSliceReader reader(path); }, ErrorKind::kLimitExceeded,
               {"exceeds the limit"});
  // A configured limit applies to channels and element size as well.
  path = write_header(
      "NDims = 2\nDimSize = 4 4\nElementType = MET_FLOAT\nElementNumberOfChannels = "
      "3\nElementDataFile = LOCAL\n",
      std::string(192, 'x'));
  MetaImageLimits limits;
  limits.max_bytes = 191;
  expect_error([&] { read_metaimage(path, limits); }, ErrorKind::kLimitExceeded,
               {"limit of 191 bytes"});
  limits.max_bytes = 192;
  EXPECT_EQ(read_metaimage(path, limits).data.size(), 192u);
}

TEST_F(MetaImageReject, CompressedClaimBeyondDeflateRatio) {
  const auto path = write_header(
      "NDims = 3\nDimSize = 1000 1000 1000\nElementType = MET_UCHAR\nCompressedData = True\n"
      "ElementDataFile = LOCAL\n",
      std::string(20, 'x'));
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"20 compressed bytes cannot inflate"});
}

TEST_F(MetaImageReject, UnknownElementType) {
  const auto path = write_header(
      "NDims = 2\nDimSize = 2 2\nElementType = MET_LONG_LONG\nElementDataFile = LOCAL\n");
  expect_error([&] { read_metaimage_header(path); }, ErrorKind::kInvalidData,
               {"key ElementType at byte 24", "unsupported ElementType", "MET_LONG_LONG"});
}

TEST_F(MetaImageReject, BadSpacingAndMatrix) {
  auto path = write_header(
      "NDims = 2\nDimSize = 2 2\nElementSpacing = 0.5 0\nElementType = MET_UCHAR\nElementDataFile "
      "= LOCAL\n",
      std::string(4, 'x'));
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"ElementSpacing", "must be positive"});
  path = write_header(
      "NDims = 2\nDimSize = 2 2\nElementSpacing = 0.5 nan\nElementType = "
      "MET_UCHAR\nElementDataFile = LOCAL\n",
      std::string(4, 'x'));
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"ElementSpacing", "not a finite number"});
  path = write_header(
      "NDims = 2\nDimSize = 2 2\nTransformMatrix = 1 0 0\nElementType = MET_UCHAR\nElementDataFile "
      "= LOCAL\n",
      std::string(4, 'x'));
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"TransformMatrix", "expected 4 numbers"});
  path = write_header(
      "NDims = 2\nDimSize = 2 2\nOffset = 0 0\nOrigin = 1 1\nElementType = "
      "MET_UCHAR\nElementDataFile = LOCAL\n",
      std::string(4, 'x'));
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"Origin given again", "first as Offset"});
}

TEST_F(MetaImageReject, NotAMetaImage) {
  auto path = write_header(std::string("\x89PNG\r\n\x1a\n\0\0\0", 11), "");
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"bad.mha", "byte 0", "expected \"Key = Value\""});
  path = write_header(std::string("NDims = 2\n\x01\x02\0\0 = 3\n", 18), "");
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"byte 10", "not a MetaImage text header"});
  path = write_header("NDims = 2\nDimSize = 2 2\n", "");
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"without an ElementDataFile"});
  path = write_header("NDims = 2\njust words\n", "");
  expect_error([&] { read_metaimage(path); }, ErrorKind::kInvalidData,
               {"byte 10", "expected \"Key = Value\""});
  MetaImageLimits limits;
  limits.max_header_bytes = 100;
  path = write_header(std::string(500, ' ') + "\n", "");
  expect_error([&] { read_metaimage(path, limits); }, ErrorKind::kLimitExceeded,
               {"header size limit"});
  expect_error([&] { read_metaimage(dir / "absent.mha"); }, ErrorKind::kIo, {"absent.mha"});
}

TEST_F(MetaImageReject, HostileElementDataFile) {
  fs::create_directories(dir / "inner");
  write_text_file(dir / "outside.raw", "abcd");
  const std::string head = "NDims = 2\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = ";
  write_text_file(dir / "inner" / "a.mhd", head + "../outside.raw\n");
  expect_error([&] { read_metaimage(dir / "inner" / "a.mhd"); }, ErrorKind::kInvalidData,
               {"a.mhd", "ElementDataFile", "contains '..'"});
  write_text_file(dir / "inner" / "a.mhd", head + "sub/../../outside.raw\n");
  expect_error([&] { read_metaimage(dir / "inner" / "a.mhd"); }, ErrorKind::kInvalidData,
               {"contains '..'"});
  write_text_file(dir / "inner" / "a.mhd", head + (dir / "outside.raw").string() + "\n");
  expect_error([&] { read_metaimage_header(dir / "inner" / "a.mhd"); }, ErrorKind::kInvalidData,
               {"ElementDataFile", "the path is absolute"});
  write_text_file(dir / "inner" / "a.mhd", head + "C:\\data.raw\n");
  expect_error([&] { read_metaimage_header(dir / "inner" / "a.mhd"); }, ErrorKind::kInvalidData,
               {"backslash"});
  // A symlink beside the header that leads out is caught when the data are opened.
  fs::create_symlink(dir / "outside.raw", dir / "inner" / "link.raw");
  write_text_file(dir / "inner" / "a.mhd", head + "link.raw\n");
  expect_error([&] { read_metaimage(dir / "inner" / "a.mhd"); }, ErrorKind::kInvalidData,
               {"outside the header's directory"});
  // The same file beside the header is fine.
  write_text_file(dir / "inner" / "ok.raw", "abcd");
  write_text_file(dir / "inner" / "a.mhd", head + "ok.raw\n");
  EXPECT_EQ(read_metaimage(dir / "inner" / "a.mhd").data,
            (std::vector<std::uint8_t>{'a', 'b', 'c', 'd'}));
}

TEST(MetaImageWrite, FailedWriteLeavesTargetUntouched) {
  TempDir dir;
  const Volume8 good = random_volume({6, 5, 4}, 9);
  write_volume_mha(dir / "v.mha", good, true);
  const std::string before = read_text_file(dir / "v.mha");

  Volume8 bad = good;
  bad.voxels.pop_back();
  expect_error([&] { write_volume_mha(dir / "v.mha", bad, false); }, ErrorKind::kInvalidArgument,
               {"v.mha", "holds 119 bytes", "need 120"});
  bad = good;
  bad.spacing[1] = -1;
  expect_error([&] { write_volume_mha(dir / "v.mha", bad, true); }, ErrorKind::kInvalidArgument,
               {"ElementSpacing", "positive"});
  expect_error([&] { write_volume_mha(dir / "new.mha", bad, true); }, ErrorKind::kInvalidArgument,
               {"new.mha"});
  EXPECT_EQ(read_text_file(dir / "v.mha"), before);
  EXPECT_EQ(entries_of(dir.path()), std::vector<fs::path>{"v.mha"});

  // A failure after the temporary was written (rename onto a directory) removes it.
  fs::create_directories(dir / "d.mha" / "keep");
  expect_error([&] { write_volume_mha(dir / "d.mha", good, true); }, ErrorKind::kIo,
               {"d.mha", "rename"});
  EXPECT_TRUE(fs::is_directory(dir / "d.mha" / "keep"));
  EXPECT_EQ(entries_of(dir.path()), (std::vector<fs::path>{"d.mha", "v.mha"}));

  expect_error([&] { write_volume_mha(dir / "no" / "such" / "v.mha", good, false); },
               ErrorKind::kIo, {"cannot create"});
}

TEST(MetaImageWrite, RejectsHeaderInjectionInExtraFields) {
  TempDir dir;
  MetaImageHeader d;
  d.ndims = 2;
  d.dim_size = {2, 2};
  const std::uint8_t data[4] = {1, 2, 3, 4};
  d.extra_fields = {{"Note", "ok\nElementDataFile = /etc/passwd"}};
  expect_error([&] { write_metaimage(dir / "a.mha", d, data, 4, false); },
               ErrorKind::kInvalidArgument, {"line break"});
  d.extra_fields = {{"DimSize", "9 9"}};
  expect_error([&] { write_metaimage(dir / "a.mha", d, data, 4, false); },
               ErrorKind::kInvalidArgument, {"DimSize is written by the writer"});
  d.extra_fields = {{"Bad Key", "x"}};
  expect_error([&] { write_metaimage(dir / "a.mha", d, data, 4, false); },
               ErrorKind::kInvalidArgument, {"Bad Key"});
  EXPECT_FALSE(fs::exists(dir / "a.mha"));
}

TEST(MetaImage, ReadVolumeRequiresUchar3d) {
  TempDir dir;
  MetaImageHeader d;
  d.ndims = 3;
  d.dim_size = {2, 2, 1};
  d.element_type = MetaElementType::kShort;
  const std::uint8_t data[8] = {};
  write_metaimage(dir / "s.mha", d, data, 8, false);
  expect_error([&] { read_volume_mha(dir / "s.mha"); }, ErrorKind::kInvalidData,
               {"s.mha", "expected a 3-D MET_UCHAR volume with 1 channel", "MET_SHORT"});
  d.ndims = 2;
  d.dim_size = {2, 2};
  d.element_type = MetaElementType::kUChar;
  write_metaimage(dir / "2d.mha", d, data, 4, false);
  expect_error([&] { read_volume_mha(dir / "2d.mha"); }, ErrorKind::kInvalidData, {"NDims = 2"});
}

// ---- real data ------------------------------------------------------------------------

struct ReferenceVolume {
  const char* name;
  std::array<int, 3> dims;
  bool compressed;
  std::array<double, 3> origin;
};

TEST(MetaImageRealData, ReadsEveryPlusReferenceVolume) {
  SKINMAP_REQUIRE_SHARED_DATA(folder, "plus/reference_volumes");
  const ReferenceVolume table[] = {
      {"vtkVolumeReconstructorTestNNLATEvolumeRef.mha",
       {80, 93, 98},
       false,
       {-57.0272, 168.545, 30.5384}},
      {"vtkVolumeReconstructorTestLNMEANvolumeRef.mha",
       {80, 93, 98},
       false,
       {-57.0272, 168.545, 30.5384}},
      {"vtkVolumeReconstructorTestNNMEANvolumeRef.mha",
       {147, 106, 105},
       false,
       {-74.5217, 165.573, 29.072}},
      {"vtkVolumeReconstructorTestLNMAXIvolumeRef.mha",
       {147, 106, 105},
       false,
       {-74.5217, 165.573, 29.072}},
      {"SpinePhantomFreehandReconstructed.mha", {147, 106, 104}, true, {-74.5217, 165.573, 29.072}},
      {"NwirePhantomFreehandReconstructed.mha",
       {101, 104, 74},
       true,
       {-22.2573, -137.793, -58.5829}},
  };
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(folder)) files += e.path().extension() == ".mha";
  EXPECT_EQ(files, std::size(table))
      << "a reference volume was added or removed; update this table";

  for (const ReferenceVolume& ref : table) {
    SCOPED_TRACE(ref.name);
    const fs::path path = folder / ref.name;
    EXPECT_EQ(read_metaimage_header(path).compressed, ref.compressed);
    const Volume8 v = read_volume_mha(path);
    EXPECT_EQ(v.dims, ref.dims);
    EXPECT_EQ(v.spacing, (std::array<double, 3>{0.5, 0.5, 0.5}));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(v.offset[i], ref.origin[i], 1e-9);
    EXPECT_EQ(v.direction, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    ASSERT_EQ(v.voxels.size(), static_cast<std::size_t>(ref.dims[0]) * ref.dims[1] * ref.dims[2]);
    const auto nonzero =
        std::count_if(v.voxels.begin(), v.voxels.end(), [](std::uint8_t x) { return x != 0; });
    EXPECT_GT(nonzero, 0);
    EXPECT_LT(static_cast<std::size_t>(nonzero), v.voxels.size());  // voxels never hit stay 0
  }
  const MetaImageHeader nnmean =
      read_metaimage_header(folder / "vtkVolumeReconstructorTestNNMEANvolumeRef.mha");
  EXPECT_EQ(nnmean.field("Seq_Frame0000_ImageStatus"), std::optional<std::string>("OK"));
  EXPECT_EQ(nnmean.field("Kinds").value_or("").rfind("domain domain", 0), 0u);
}

TEST(MetaImageRealData, StreamsSpinePhantomSequenceFrameByFrame) {
  SKINMAP_REQUIRE_SHARED_DATA(path, "plus/sequences/SpinePhantomFreehand.igs.mha");
  MetaImageSliceReader reader(path);
  const MetaImageHeader& h = reader.header();
  EXPECT_TRUE(h.compressed);
  EXPECT_EQ(h.dim_size, (std::vector<std::int64_t>{820, 616, 21}));
  EXPECT_EQ(h.field("UltrasoundImageOrientation"), std::optional<std::string>("MFA"));
  ASSERT_EQ(reader.slice_count(), 21);
  ASSERT_EQ(reader.slice_bytes(), 820u * 616u);

  std::vector<std::uint8_t> frame;
  std::int64_t frames = 0;
  while (reader.read_next(frame)) {
    char key[64];
    std::snprintf(key, sizeof(key), "Seq_Frame%04lld_ProbeToTrackerTransform",
                  static_cast<long long>(frames));
    SCOPED_TRACE(key);
    const auto pose = h.field(key);
    ASSERT_TRUE(pose.has_value());
    std::istringstream numbers(*pose);
    std::vector<double> m{std::istream_iterator<double>(numbers), std::istream_iterator<double>()};
    ASSERT_EQ(m.size(), 16u);
    EXPECT_EQ(m[15], 1.0);
    ASSERT_EQ(frame.size(), 820u * 616u);
    EXPECT_GT(*std::max_element(frame.begin(), frame.end()),
              0);  // a real B-mode frame, not padding
    ++frames;
  }
  EXPECT_EQ(frames, 21);
  EXPECT_FALSE(h.field("Seq_Frame0021_ProbeToTrackerTransform").has_value());
}

TEST(MetaImageRealData, ReadsEverySequenceAndBmodeFrame) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus/sequences");
  SKINMAP_REQUIRE_SHARED_DATA(bmode, "bmode");
  struct Expected {
    fs::path path;
    std::vector<std::int64_t> dims;
  };
  const Expected expected[] = {
      {plus / "SpinePhantomFreehand.igs.mha", {820, 616, 21}},
      {plus / "NwirePhantomFreehand.igs.mha", {820, 616, 97}},
      {plus / "NwirePhantomFreehandCropped.igs.mha", {200, 150, 20}},
      {plus / "BoneUltrasound_L14.igs.mha", {820, 616, 21}},
      {bmode / "BkCurvilinearScanConvertedData.igs.mha", {600, 400}},
      {bmode / "UltrasonixLinearScanConvertedData.igs.mha", {260, 400}},
  };
  for (const Expected& e : expected) {
    SCOPED_TRACE(e.path.string());
    MetaImageSliceReader reader(e.path);
    EXPECT_EQ(reader.header().dim_size, e.dims);
    std::vector<std::uint8_t> slice;
    std::int64_t n = 0;
    while (reader.read_next(slice)) ++n;
    EXPECT_EQ(n, e.dims.back());
  }
}

}  // namespace
}  // namespace skinmap
