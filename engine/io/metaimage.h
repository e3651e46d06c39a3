// MetaImage (.mha / .mhd + .raw) reading and writing, including PLUS sequence files
// (.igs.mha), whose per-frame Seq_FrameNNNN_* fields are kept in extra_fields.
//
// Input is untrusted: every size is checked against MetaImageLimits before anything is
// allocated, data must have exactly the size the header promises, and ElementDataFile
// may only name a file beside the header. Errors are skinmap::Error naming the file and
// the key or byte offset concerned.
//
// Byte order: returned data are in host byte order; files are always written LSB.
// Thread-safety: free functions are reentrant; a MetaImageSliceReader belongs to one
// thread at a time.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace skinmap {

enum class MetaElementType { kUChar, kChar, kUShort, kShort, kUInt, kInt, kFloat, kDouble };

// "MET_UCHAR" ...
const char* to_string(MetaElementType type);
std::size_t element_size(MetaElementType type);

struct MetaImageLimits {
  std::uint64_t max_bytes = std::uint64_t{4} << 30;          // decoded image, all slices
  std::uint64_t max_header_bytes = std::uint64_t{64} << 20;  // PLUS headers grow per frame
};

struct MetaImageHeader {
  int ndims = 0;                       // 2..4
  std::vector<std::int64_t> dim_size;  // ndims entries, first varies fastest
  MetaElementType element_type = MetaElementType::kUChar;
  int channels = 1;                      // ElementNumberOfChannels
  std::vector<double> spacing;           // ElementSpacing, mm; 1 when absent
  std::vector<double> offset;            // Offset / Origin / Position; 0 when absent
  std::vector<double> transform_matrix;  // ndims*ndims, row-major as written; identity when absent
  std::vector<double> center_of_rotation;  // 0 when absent
  std::string anatomical_orientation = "RAI";
  bool byte_order_msb = false;  // as written in the file, not of the returned data
  bool compressed = false;
  std::optional<std::uint64_t> compressed_data_size;
  std::string element_data_file = "LOCAL";  // or a file name relative to the header
  // Every other key, in file order (Kinds, UltrasoundImageOrientation, Seq_Frame*...).
  std::vector<std::pair<std::string, std::string>> extra_fields;
  std::uint64_t data_offset = 0;  // first data byte in the data file (header length for LOCAL)

  // First value stored under `key` in extra_fields.
  std::optional<std::string> field(const std::string& key) const;

  std::uint64_t element_count() const;  // product of dim_size
  std::uint64_t data_bytes() const;     // decoded size of the whole image
  std::int64_t slice_count() const;     // last dimension (frames of a PLUS sequence)
  std::uint64_t slice_bytes() const;    // decoded size of one last-dimension slice
};

struct MetaImage {
  MetaImageHeader header;
  std::vector<std::uint8_t> data;  // file order (first dimension fastest), host byte order
};

// Parses and validates the header only; the data are checked when read.
MetaImageHeader read_metaimage_header(const std::filesystem::path& path,
                                      const MetaImageLimits& limits = {});

MetaImage read_metaimage(const std::filesystem::path& path, const MetaImageLimits& limits = {});

// Yields the last-dimension slices one at a time (a frame each for PLUS sequences),
// inflating compressed data incrementally, so only one slice is held decoded. The data
// size (raw) or compressed size is checked on open; the inflated size as slices arrive.
class MetaImageSliceReader {
 public:
  explicit MetaImageSliceReader(const std::filesystem::path& path,
                                const MetaImageLimits& limits = {});
  ~MetaImageSliceReader();
  MetaImageSliceReader(MetaImageSliceReader&&) noexcept;
  MetaImageSliceReader& operator=(MetaImageSliceReader&&) noexcept;
  MetaImageSliceReader(const MetaImageSliceReader&) = delete;
  MetaImageSliceReader& operator=(const MetaImageSliceReader&) = delete;

  const MetaImageHeader& header() const;
  std::int64_t slice_count() const;
  std::size_t slice_bytes() const;
  std::int64_t next_slice() const;  // index the next read returns

  // Reads the next slice into `slice` (resized to slice_bytes()); false after the last.
  // After the last slice, compressed data must have ended exactly.
  bool read_next(std::vector<std::uint8_t>& slice);
  // Same into caller memory of exactly slice_bytes().
  bool read_next(std::uint8_t* slice, std::size_t size);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes `description` (ndims, dim_size, element_type, channels, spacing, offset,
// transform_matrix, center_of_rotation, anatomical_orientation, extra_fields; the
// storage fields are ignored) and `size` bytes of host-order data, which must equal
// description.data_bytes(). Atomic: the target is replaced only once the whole file
// is on disk; on failure an existing target is untouched and no temporary remains.
void write_metaimage(const std::filesystem::path& path, const MetaImageHeader& description,
                     const std::uint8_t* data, std::size_t size, bool compress);

// A 3-D uint8 volume placed in the world frame: voxel (i,j,k) lies at
// offset + direction * (i*sx, j*sy, k*sz).
struct Volume8 {
  std::array<int, 3> dims{};
  std::array<double, 3> spacing{1.0, 1.0, 1.0};
  std::array<double, 3> offset{};
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major TransformMatrix
  std::vector<std::uint8_t> voxels;                            // x fastest, then y, then z
};

void write_volume_mha(const std::filesystem::path& path, const Volume8& volume, bool compress);
// Requires MET_UCHAR, 1 channel, 3 dimensions.
Volume8 read_volume_mha(const std::filesystem::path& path, const MetaImageLimits& limits = {});

}  // namespace skinmap
