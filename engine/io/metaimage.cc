#include "engine/io/metaimage.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string_view>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap {
namespace fs = std::filesystem;

namespace {

constexpr const char* kReadOp = "read MetaImage";
constexpr const char* kWriteOp = "write MetaImage";
constexpr bool kHostMsb = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;
constexpr std::size_t kIoChunk = std::size_t{1} << 20;
// Deflate cannot exceed about 1032:1 (zlib FAQ); a header promising more than this from
// the bytes present is lying, and we refuse before allocating the output.
constexpr std::uint64_t kMaxInflateRatio = 1100;
// Writers reserve this many columns for CompressedDataSize and fill it in afterwards,
// so compression can stream (PLUS pads the same field with spaces).
constexpr std::size_t kSizeFieldWidth = 20;

[[noreturn]] void fail(ErrorKind kind, const std::string& where, const std::string& why,
                       const char* op = kReadOp) {
  throw Error(kind, op, where, why);
}

std::string errno_text(int err) { return std::strerror(err); }

std::string at_byte(const fs::path& path, std::uint64_t offset) {
  return path.string() + ", byte " + std::to_string(offset);
}

std::string quote_text(std::string_view s) {
  constexpr std::size_t kMax = 80;
  std::string out = "\"";
  out.append(s.substr(0, kMax));
  if (s.size() > kMax) out += "...";
  return out + "\"";
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

FilePtr open_for_reading(const fs::path& path) {
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) fail(ErrorKind::kIo, path.string(), errno_text(errno));
  struct stat st {};
  if (::fstat(::fileno(file.get()), &st) != 0)
    fail(ErrorKind::kIo, path.string(), errno_text(errno));
  if (!S_ISREG(st.st_mode)) fail(ErrorKind::kIo, path.string(), "not a regular file");
  return file;
}

std::uint64_t file_size(std::FILE* file, const fs::path& path) {
  struct stat st {};
  if (::fstat(::fileno(file), &st) != 0) fail(ErrorKind::kIo, path.string(), errno_text(errno));
  return static_cast<std::uint64_t>(st.st_size);
}

void seek_to(std::FILE* file, const fs::path& path, std::uint64_t offset) {
  if (::fseeko(file, static_cast<off_t>(offset), SEEK_SET) != 0)
    fail(ErrorKind::kIo, at_byte(path, offset), errno_text(errno));
}

void swap_elements(std::uint8_t* data, std::size_t bytes, std::size_t element) {
  if (element < 2) return;
  for (std::size_t i = 0; i + element <= bytes; i += element)
    std::reverse(data + i, data + i + element);
}

// ---- text helpers -------------------------------------------------------------------

std::string_view trim(std::string_view s) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_words(std::string_view s) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    if (j > i) words.push_back(s.substr(i, j - i));
    i = j;
  }
  return words;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// from_chars: locale-independent, unlike strtod, so a German locale cannot turn "0.5" into 0.
bool parse_double(std::string_view s, double& value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto result = std::from_chars(s.data(), s.data() + s.size(), value);
  return result.ec == std::errc() && result.ptr == s.data() + s.size() && std::isfinite(value);
}

template <typename Int>
bool parse_int(std::string_view s, Int& value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto result = std::from_chars(s.data(), s.data() + s.size(), value);
  return result.ec == std::errc() && result.ptr == s.data() + s.size();
}

std::string format_double(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string join(const std::vector<double>& values) {
  std::string out;
  for (double v : values) {
    if (!out.empty()) out += ' ';
    out += format_double(v);
  }
  return out;
}

// ---- header parsing -----------------------------------------------------------------

struct Entry {
  std::string key;
  std::string value;
  std::uint64_t offset = 0;  // first byte of the line
};

// Keys the parser interprets; extra_fields holds everything else. Aliases map to one name.
std::optional<std::string> canonical_key(const std::string& key) {
  static const std::map<std::string, std::string> kKnown = {
      {"ObjectType", "ObjectType"},
      {"NDims", "NDims"},
      {"BinaryData", "BinaryData"},
      {"BinaryDataByteOrderMSB", "BinaryDataByteOrderMSB"},
      {"ElementByteOrderMSB", "BinaryDataByteOrderMSB"},
      {"CompressedData", "CompressedData"},
      {"CompressedDataSize", "CompressedDataSize"},
      {"TransformMatrix", "TransformMatrix"},
      {"Rotation", "TransformMatrix"},
      {"Orientation", "TransformMatrix"},
      {"Offset", "Offset"},
      {"Origin", "Offset"},
      {"Position", "Offset"},
      {"CenterOfRotation", "CenterOfRotation"},
      {"AnatomicalOrientation", "AnatomicalOrientation"},
      {"ElementSpacing", "ElementSpacing"},
      {"DimSize", "DimSize"},
      {"ElementType", "ElementType"},
      {"ElementNumberOfChannels", "ElementNumberOfChannels"},
      {"ElementDataFile", "ElementDataFile"},
      {"HeaderSize", "HeaderSize"},
  };
  const auto it = kKnown.find(key);
  if (it == kKnown.end()) return std::nullopt;
  return it->second;
}

struct ElementTypeName {
  MetaElementType type;
  const char* name;
  std::size_t size;
};
constexpr ElementTypeName kElementTypes[] = {
    {MetaElementType::kUChar, "MET_UCHAR", 1},   {MetaElementType::kChar, "MET_CHAR", 1},
    {MetaElementType::kUShort, "MET_USHORT", 2}, {MetaElementType::kShort, "MET_SHORT", 2},
    {MetaElementType::kUInt, "MET_UINT", 4},     {MetaElementType::kInt, "MET_INT", 4},
    {MetaElementType::kFloat, "MET_FLOAT", 4},   {MetaElementType::kDouble, "MET_DOUBLE", 8},
};

void check_line_text(const std::string& line, const fs::path& path, std::uint64_t offset) {
  for (std::size_t i = 0; i < line.size(); ++i) {
    const auto c = static_cast<unsigned char>(line[i]);
    if (c < 0x20 && c != '\t' && c != '\r')
      fail(ErrorKind::kInvalidData, at_byte(path, offset + i),
           "control character " + std::to_string(c) +
               " in the header before ElementDataFile; not a MetaImage text header");
  }
}

// Reads "Key = Value" lines up to and including ElementDataFile; returns the offset of
// the first data byte in data_offset.
std::vector<Entry> read_header_lines(std::FILE* file, const fs::path& path,
                                     const MetaImageLimits& limits, std::uint64_t& data_offset) {
  std::vector<Entry> entries;
  std::string line;
  std::uint64_t pos = 0;
  std::uint64_t line_start = 0;
  bool have_data_file = false;

  const auto finish_line = [&]() {
    check_line_text(line, path, line_start);
    const std::string_view text = trim(line);
    if (text.empty()) return;
    const std::size_t eq = text.find('=');
    if (eq == std::string_view::npos)
      fail(ErrorKind::kInvalidData, at_byte(path, line_start),
           "expected \"Key = Value\", found " + quote_text(text));
    const std::string_view key = trim(text.substr(0, eq));
    if (key.empty())
      fail(ErrorKind::kInvalidData, at_byte(path, line_start),
           "header line without a key before '='");
    entries.push_back({std::string(key), std::string(trim(text.substr(eq + 1))), line_start});
    have_data_file = key == "ElementDataFile";
  };

  std::vector<char> buffer(64 * 1024);
  while (!have_data_file) {
    const std::size_t n = std::fread(buffer.data(), 1, buffer.size(), file);
    if (n == 0) {
      if (std::ferror(file)) fail(ErrorKind::kIo, at_byte(path, pos), errno_text(errno));
      finish_line();  // a header may end in "ElementDataFile = x.raw" without a newline
      if (!have_data_file)
        fail(ErrorKind::kInvalidData, at_byte(path, pos),
             pos == 0 ? "empty file" : "the header ends without an ElementDataFile line");
      break;
    }
    for (std::size_t i = 0; i < n && !have_data_file; ++i) {
      if (++pos > limits.max_header_bytes)
        fail(ErrorKind::kLimitExceeded, at_byte(path, pos),
             "no ElementDataFile line within the first " + std::to_string(limits.max_header_bytes) +
                 " bytes (header size limit)");
      if (buffer[i] == '\n') {
        finish_line();
        line.clear();
        line_start = pos;
        continue;
      }
      line.push_back(buffer[i]);
    }
  }
  data_offset = pos;
  return entries;
}

bool parse_bool(std::string_view s, bool& value) {
  const std::string v = lower(s);
  if (v == "true" || v == "t" || v == "1") {
    value = true;
    return true;
  }
  if (v == "false" || v == "f" || v == "0") {
    value = false;
    return true;
  }
  return false;
}

MetaImageHeader interpret_header(const std::vector<Entry>& entries, const fs::path& path,
                                 const MetaImageLimits& limits) {
  MetaImageHeader header;
  std::map<std::string, const Entry*> known;
  for (const Entry& entry : entries) {
    const auto canonical = canonical_key(entry.key);
    if (!canonical) {
      header.extra_fields.emplace_back(entry.key, entry.value);
      continue;
    }
    const auto [it, inserted] = known.emplace(*canonical, &entry);
    if (!inserted)
      fail(ErrorKind::kInvalidData, at_byte(path, entry.offset),
           entry.key + " given again (first as " + it->second->key + " at byte " +
               std::to_string(it->second->offset) + ")");
  }

  const auto where = [&](const Entry* e) {
    return path.string() + ", key " + e->key + " at byte " + std::to_string(e->offset);
  };
  const auto bad = [&](const Entry* e, const std::string& why) -> void {
    fail(ErrorKind::kInvalidData, where(e), why + ", found " + quote_text(e->value));
  };
  const auto get = [&](const char* key) -> const Entry* {
    const auto it = known.find(key);
    return it == known.end() ? nullptr : it->second;
  };
  const auto require = [&](const char* key) -> const Entry* {
    const Entry* e = get(key);
    if (e == nullptr)
      fail(ErrorKind::kInvalidData, path.string() + ", key " + key, std::string("missing ") + key);
    return e;
  };
  const auto numbers = [&](const Entry* e, std::size_t count, bool positive) {
    const auto words = split_words(e->value);
    std::vector<double> values;
    for (const auto word : words) {
      double v = 0;
      if (!parse_double(word, v)) bad(e, "\"" + std::string(word) + "\" is not a finite number");
      if (positive && !(v > 0)) bad(e, "values must be positive");
      values.push_back(v);
    }
    if (values.size() != count)
      bad(e, "expected " + std::to_string(count) + " numbers (NDims = " +
                 std::to_string(header.ndims) + "), got " + std::to_string(values.size()));
    return values;
  };
  const auto boolean = [&](const char* key, bool fallback) {
    const Entry* e = get(key);
    if (e == nullptr) return fallback;
    bool v = false;
    if (!parse_bool(e->value, v)) bad(e, "expected True or False");
    return v;
  };

  if (const Entry* e = get("ObjectType"); e != nullptr && lower(e->value) != "image")
    bad(e, "only ObjectType = Image is supported");

  const Entry* ndims = require("NDims");
  if (!parse_int(ndims->value, header.ndims) || header.ndims < 2 || header.ndims > 4)
    bad(ndims, "NDims must be 2, 3 or 4");
  const auto n = static_cast<std::size_t>(header.ndims);

  const Entry* dims = require("DimSize");
  for (const auto word : split_words(dims->value)) {
    std::int64_t v = 0;
    if (!parse_int(word, v) || v <= 0)
      bad(dims, "\"" + std::string(word) + "\" is not a positive integer");
    header.dim_size.push_back(v);
  }
  if (header.dim_size.size() != n)
    bad(dims, "expected " + std::to_string(n) + " sizes (NDims = " + std::to_string(n) + ")");

  const Entry* type = require("ElementType");
  bool type_found = false;
  for (const auto& t : kElementTypes) {
    if (type->value == t.name) {
      header.element_type = t.type;
      type_found = true;
    }
  }
  if (!type_found)
    bad(type,
        "unsupported ElementType (supported: MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, "
        "MET_UINT, MET_INT, MET_FLOAT, MET_DOUBLE)");

  if (const Entry* e = get("ElementNumberOfChannels")) {
    if (!parse_int(e->value, header.channels) || header.channels < 1)
      bad(e, "ElementNumberOfChannels must be a positive integer");
  }

  // Checked before anything is allocated; division keeps the product from overflowing.
  {
    std::uint64_t total =
        element_size(header.element_type) * static_cast<std::uint64_t>(header.channels);
    bool over = total > limits.max_bytes;
    for (std::int64_t d : header.dim_size) {
      const auto ud = static_cast<std::uint64_t>(d);
      if (over || ud > limits.max_bytes / total) {
        over = true;
        break;
      }
      total *= ud;
    }
    if (over || total > limits.max_bytes)
      fail(ErrorKind::kLimitExceeded, where(dims),
           "DimSize " + dims->value + " x " + to_string(header.element_type) + " x " +
               std::to_string(header.channels) + " channel(s) exceeds the limit of " +
               std::to_string(limits.max_bytes) + " bytes");
  }

  header.spacing =
      get("ElementSpacing") ? numbers(get("ElementSpacing"), n, true) : std::vector<double>(n, 1.0);
  header.offset = get("Offset") ? numbers(get("Offset"), n, false) : std::vector<double>(n, 0.0);
  header.center_of_rotation = get("CenterOfRotation") ? numbers(get("CenterOfRotation"), n, false)
                                                      : std::vector<double>(n, 0.0);
  if (get("TransformMatrix")) {
    header.transform_matrix = numbers(get("TransformMatrix"), n * n, false);
  } else {
    header.transform_matrix.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) header.transform_matrix[i * n + i] = 1.0;
  }
  if (const Entry* e = get("AnatomicalOrientation")) header.anatomical_orientation = e->value;

  if (!boolean("BinaryData", true))
    bad(get("BinaryData"), "only binary data (BinaryData = True) is supported");
  header.byte_order_msb = boolean("BinaryDataByteOrderMSB", false);
  header.compressed = boolean("CompressedData", false);
  if (const Entry* e = get("CompressedDataSize")) {
    std::uint64_t v = 0;
    if (!parse_int(e->value, v) || v == 0) bad(e, "CompressedDataSize must be a positive integer");
    header.compressed_data_size = v;
  }
  if (const Entry* e = get("HeaderSize")) {
    std::int64_t v = 0;
    if (!parse_int(e->value, v) || v != 0) bad(e, "HeaderSize other than 0 is not supported");
  }

  const Entry* data_file = require("ElementDataFile");
  const std::string name = data_file->value;
  if (lower(name) == "local") {
    header.element_data_file = "LOCAL";
  } else {
    if (name == "LIST" || name.find('%') != std::string::npos)
      bad(data_file, "multi-file data (LIST or a file pattern) is not supported");
    if (const std::string why = unsafe_relative_path_reason(name); !why.empty())
      bad(data_file, "the data file must lie beside the header, but " + why);
    header.element_data_file = name;
  }
  return header;
}

MetaImageHeader parse_header(std::FILE* file, const fs::path& path, const MetaImageLimits& limits) {
  std::uint64_t data_offset = 0;
  const auto entries = read_header_lines(file, path, limits, data_offset);
  MetaImageHeader header = interpret_header(entries, path, limits);
  header.data_offset = header.element_data_file == "LOCAL" ? data_offset : 0;
  return header;
}

// Catches a symlink beside the header that points elsewhere.
void check_inside(const fs::path& dir, const fs::path& file, const std::string& where) {
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(dir, ec);
  const fs::path target = ec ? fs::path() : fs::weakly_canonical(file, ec);
  if (ec) fail(ErrorKind::kIo, where, "cannot resolve the data file: " + ec.message());
  auto r = root.begin();
  auto t = target.begin();
  for (; r != root.end(); ++r, ++t) {
    if (t == target.end() || *r != *t)
      fail(ErrorKind::kInvalidData, where,
           "the data file resolves to " + target.string() + ", outside the header's directory");
  }
}

}  // namespace

// ---- public helpers -------------------------------------------------------------------

const char* to_string(MetaElementType type) {
  for (const auto& t : kElementTypes)
    if (t.type == type) return t.name;
  return "MET_OTHER";
}

std::size_t element_size(MetaElementType type) {
  for (const auto& t : kElementTypes)
    if (t.type == type) return t.size;
  return 0;
}

std::optional<std::string> MetaImageHeader::field(const std::string& key) const {
  for (const auto& [k, v] : extra_fields)
    if (k == key) return v;
  return std::nullopt;
}

std::uint64_t MetaImageHeader::element_count() const {
  std::uint64_t count = dim_size.empty() ? 0 : 1;
  for (std::int64_t d : dim_size) count *= static_cast<std::uint64_t>(d);
  return count;
}

std::uint64_t MetaImageHeader::data_bytes() const {
  return element_count() * element_size(element_type) * static_cast<std::uint64_t>(channels);
}

std::int64_t MetaImageHeader::slice_count() const { return dim_size.empty() ? 0 : dim_size.back(); }

std::uint64_t MetaImageHeader::slice_bytes() const {
  const std::int64_t slices = slice_count();
  return slices == 0 ? 0 : data_bytes() / static_cast<std::uint64_t>(slices);
}

MetaImageHeader read_metaimage_header(const fs::path& path, const MetaImageLimits& limits) {
  FilePtr file = open_for_reading(path);
  return parse_header(file.get(), path, limits);
}

// ---- slice reader ---------------------------------------------------------------------

struct MetaImageSliceReader::Impl {
  fs::path data_path;
  MetaImageHeader header;
  FilePtr file;
  std::uint64_t data_begin = 0;
  std::uint64_t data_length = 0;    // bytes of (possibly compressed) data in the file
  std::uint64_t file_consumed = 0;  // of data_length, read from the file so far
  std::size_t slice_bytes = 0;
  std::int64_t next = 0;
  bool swap = false;

  // z_stream must not move once initialised (zlib keeps a pointer back to it), hence Impl.
  z_stream z{};
  bool z_ready = false;
  bool z_ended = false;
  std::uint64_t decoded = 0;
  std::vector<std::uint8_t> input;

  ~Impl() {
    if (z_ready) inflateEnd(&z);
  }

  std::uint64_t compressed_position() const { return file_consumed - z.avail_in; }

  [[noreturn]] void corrupt(const std::string& why) const {
    fail(ErrorKind::kInvalidData, at_byte(data_path, data_begin + compressed_position()), why);
  }

  void refill() {
    const std::size_t want = static_cast<std::size_t>(
        std::min<std::uint64_t>(input.size(), data_length - file_consumed));
    const std::size_t got = std::fread(input.data(), 1, want, file.get());
    if (got != want)
      fail(ErrorKind::kIo, at_byte(data_path, data_begin + file_consumed + got),
           std::ferror(file.get()) ? errno_text(errno) : "the file shrank while being read");
    file_consumed += got;
    z.next_in = input.data();
    z.avail_in = static_cast<uInt>(got);
  }

  // Returns the bytes written into out (may be less than size only at stream end).
  std::size_t inflate_into(std::uint8_t* out, std::size_t size) {
    std::size_t written = 0;
    while (written < size && !z_ended) {
      if (z.avail_in == 0 && file_consumed < data_length) refill();
      const std::size_t room =
          std::min<std::size_t>(size - written, std::numeric_limits<uInt>::max());
      z.next_out = out + written;
      z.avail_out = static_cast<uInt>(room);
      const int rc = inflate(&z, Z_NO_FLUSH);
      written += room - z.avail_out;
      if (rc == Z_STREAM_END) {
        z_ended = true;
      } else if (rc == Z_BUF_ERROR) {
        if (z.avail_in == 0 && file_consumed == data_length)
          corrupt("the zlib stream is truncated: the compressed data end after " +
                  std::to_string(decoded + written) +
                  " decoded bytes, without the stream's end marker");
      } else if (rc != Z_OK) {
        corrupt(std::string("corrupt zlib stream (") +
                (z.msg != nullptr ? z.msg : "error " + std::to_string(rc)) + ") after " +
                std::to_string(decoded + written) + " decoded bytes");
      }
    }
    decoded += written;
    return written;
  }

  void read_compressed(std::uint8_t* out) {
    const std::size_t got = inflate_into(out, slice_bytes);
    if (got != slice_bytes)
      corrupt("the compressed data inflate to only " + std::to_string(decoded) +
              " bytes, but DimSize and " + "ElementType promise " +
              std::to_string(header.data_bytes()));
    if (next + 1 < header.slice_count()) return;
    // Last slice: the stream must end here, exactly at the end of the data.
    std::uint8_t extra = 0;
    if (inflate_into(&extra, 1) != 0)
      corrupt("the compressed data inflate to more than the " +
              std::to_string(header.data_bytes()) + " bytes DimSize and ElementType promise");
    const std::uint64_t unused = z.avail_in + (data_length - file_consumed);
    if (unused != 0)
      corrupt(std::to_string(unused) + " bytes follow the end of the zlib stream" +
              (header.compressed_data_size ? " (CompressedDataSize is wrong)" : ""));
  }

  void read_raw(std::uint8_t* out) {
    const std::size_t got = std::fread(out, 1, slice_bytes, file.get());
    if (got != slice_bytes)
      fail(ErrorKind::kIo, at_byte(data_path, data_begin + file_consumed + got),
           std::ferror(file.get()) ? errno_text(errno) : "the file shrank while being read");
    file_consumed += got;
  }
};

MetaImageSliceReader::MetaImageSliceReader(const fs::path& path, const MetaImageLimits& limits)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.file = open_for_reading(path);
  s.header = parse_header(s.file.get(), path, limits);
  s.data_path = path;
  if (s.header.element_data_file != "LOCAL") {
    const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    s.data_path = dir / s.header.element_data_file;
    const std::string where = path.string() + ", key ElementDataFile";
    check_inside(dir, s.data_path, where);
    try {
      s.file = open_for_reading(s.data_path);
    } catch (const Error& e) {
      fail(e.kind(), where,
           "cannot open the data file " + s.data_path.string() + ": " + e.reason());
    }
  }
  s.data_begin = s.header.data_offset;
  s.slice_bytes = static_cast<std::size_t>(s.header.slice_bytes());
  s.swap = s.header.byte_order_msb != kHostMsb && element_size(s.header.element_type) > 1;

  const std::uint64_t size = file_size(s.file.get(), s.data_path);
  const std::uint64_t present = size > s.data_begin ? size - s.data_begin : 0;
  const std::uint64_t expected = s.header.data_bytes();
  const std::string promise =
      "DimSize " + join(std::vector<double>(s.header.dim_size.begin(), s.header.dim_size.end())) +
      " of " + to_string(s.header.element_type) + " x " + std::to_string(s.header.channels) +
      " channel(s) = " + std::to_string(expected) + " bytes";
  if (!s.header.compressed) {
    if (present < expected)
      fail(ErrorKind::kInvalidData, at_byte(s.data_path, size),
           "truncated data: " + promise + ", but the file holds only " + std::to_string(present) +
               " data bytes (from byte " + std::to_string(s.data_begin) + ")");
    if (present > expected)
      fail(ErrorKind::kInvalidData, at_byte(s.data_path, s.data_begin + expected),
           std::to_string(present - expected) + " unexpected bytes after the data: " + promise);
    s.data_length = expected;
  } else {
    if (s.header.compressed_data_size && *s.header.compressed_data_size != present)
      fail(ErrorKind::kInvalidData, path.string() + ", key CompressedDataSize",
           "CompressedDataSize = " + std::to_string(*s.header.compressed_data_size) +
               ", but the file holds " + std::to_string(present) + " bytes of data (from byte " +
               std::to_string(s.data_begin) + ")");
    if (present == 0)
      fail(ErrorKind::kInvalidData, at_byte(s.data_path, size), "no compressed data");
    if (expected / kMaxInflateRatio > present)
      fail(ErrorKind::kInvalidData, at_byte(s.data_path, s.data_begin),
           std::to_string(present) + " compressed bytes cannot inflate to " + promise);
    s.data_length = present;
    s.input.resize(static_cast<std::size_t>(std::min<std::uint64_t>(present, 256 * 1024)));
    // 15 + 32: accept zlib and gzip framing; MetaIO writes zlib, some tools gzip.
    if (inflateInit2(&s.z, 15 + 32) != Z_OK)
      fail(ErrorKind::kIo, path.string(), "cannot initialise zlib");
    s.z_ready = true;
  }
  seek_to(s.file.get(), s.data_path, s.data_begin);
}

MetaImageSliceReader::~MetaImageSliceReader() = default;
MetaImageSliceReader::MetaImageSliceReader(MetaImageSliceReader&&) noexcept = default;
MetaImageSliceReader& MetaImageSliceReader::operator=(MetaImageSliceReader&&) noexcept = default;

const MetaImageHeader& MetaImageSliceReader::header() const { return impl_->header; }
std::int64_t MetaImageSliceReader::slice_count() const { return impl_->header.slice_count(); }
std::size_t MetaImageSliceReader::slice_bytes() const { return impl_->slice_bytes; }
std::int64_t MetaImageSliceReader::next_slice() const { return impl_->next; }

bool MetaImageSliceReader::read_next(std::vector<std::uint8_t>& slice) {
  if (impl_->next >= slice_count()) return false;
  slice.resize(impl_->slice_bytes);
  return read_next(slice.data(), slice.size());
}

bool MetaImageSliceReader::read_next(std::uint8_t* slice, std::size_t size) {
  Impl& s = *impl_;
  if (size != s.slice_bytes)
    throw Error(ErrorKind::kInvalidArgument, kReadOp, s.data_path.string(),
                "slice buffer holds " + std::to_string(size) + " bytes, a slice needs " +
                    std::to_string(s.slice_bytes));
  if (s.next >= slice_count()) return false;
  if (s.header.compressed) {
    s.read_compressed(slice);
  } else {
    s.read_raw(slice);
  }
  if (s.swap) swap_elements(slice, size, element_size(s.header.element_type));
  ++s.next;
  return true;
}

MetaImage read_metaimage(const fs::path& path, const MetaImageLimits& limits) {
  MetaImageSliceReader reader(path, limits);  // validates sizes before we allocate
  MetaImage image;
  image.header = reader.header();
  image.data.resize(static_cast<std::size_t>(image.header.data_bytes()));
  std::uint8_t* out = image.data.data();
  while (reader.read_next(out, reader.slice_bytes())) out += reader.slice_bytes();
  return image;
}

// ---- writing --------------------------------------------------------------------------

namespace {

// A temporary file beside the target that replaces it on commit() and is removed otherwise.
class AtomicFile {
 public:
  explicit AtomicFile(const fs::path& target) : target_(target) {
    const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    std::random_device seed;
    std::mt19937_64 random(seed());
    for (int attempt = 0; attempt < 16 && fd_ < 0; ++attempt) {
      char suffix[32];
      std::snprintf(suffix, sizeof(suffix), ".tmp-%016llx",
                    static_cast<unsigned long long>(random()));
      temp_ = dir / ("." + target.filename().string() + suffix);
      // 0666 lets the umask decide, as for any file the user creates.
      fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
      if (fd_ < 0 && errno != EEXIST)
        fail(ErrorKind::kIo, target.string(),
             "cannot create " + temp_.string() + ": " + errno_text(errno), kWriteOp);
    }
    if (fd_ < 0)
      fail(ErrorKind::kIo, target.string(), "cannot create a unique temporary file", kWriteOp);
  }

  ~AtomicFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!committed_) ::unlink(temp_.c_str());
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::uint64_t position() const { return position_; }

  void write(const void* data, std::size_t size) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    while (size > 0) {
      const ssize_t n = ::write(fd_, p, std::min(size, kIoChunk));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) io_failure("write");
      p += n;
      size -= static_cast<std::size_t>(n);
      position_ += static_cast<std::uint64_t>(n);
    }
  }

  void write_at(std::uint64_t offset, const std::string& text) {
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n =
          ::pwrite(fd_, text.data() + done, text.size() - done, static_cast<off_t>(offset + done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) io_failure("write");
      done += static_cast<std::size_t>(n);
    }
  }

  void commit() {
    if (::fsync(fd_) != 0) io_failure("fsync");
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) io_failure("close");
    if (std::rename(temp_.c_str(), target_.c_str()) != 0) io_failure("rename over the target");
    committed_ = true;
    // Makes the rename itself durable; a failure here leaves a complete file, so ignore it.
    const fs::path dir = target_.parent_path().empty() ? fs::path(".") : target_.parent_path();
    const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir_fd >= 0) {
      ::fsync(dir_fd);
      ::close(dir_fd);
    }
  }

 private:
  [[noreturn]] void io_failure(const char* step) const {
    fail(ErrorKind::kIo, target_.string(), std::string(step) + " failed: " + errno_text(errno),
         kWriteOp);
  }

  fs::path target_;
  fs::path temp_;
  int fd_ = -1;
  bool committed_ = false;
  std::uint64_t position_ = 0;
};

bool is_reserved_key(const std::string& key) { return canonical_key(key).has_value(); }

void check_description(const fs::path& path, const MetaImageHeader& d, std::size_t size) {
  const auto bad = [&](const std::string& field, const std::string& why) {
    throw Error(ErrorKind::kInvalidArgument, kWriteOp, path.string() + ", " + field, why);
  };
  if (d.ndims < 2 || d.ndims > 4) bad("NDims", "must be 2, 3 or 4, is " + std::to_string(d.ndims));
  const auto n = static_cast<std::size_t>(d.ndims);
  if (d.dim_size.size() != n) bad("DimSize", "needs " + std::to_string(n) + " sizes");
  for (std::int64_t v : d.dim_size)
    if (v <= 0) bad("DimSize", "sizes must be positive");
  if (element_size(d.element_type) == 0) bad("ElementType", "unknown element type");
  if (d.channels < 1) bad("ElementNumberOfChannels", "must be at least 1");
  const auto check_vector = [&](const std::vector<double>& v, std::size_t count, const char* field,
                                bool positive) {
    if (!v.empty() && v.size() != count)
      bad(field, "needs " + std::to_string(count) + " values or none");
    for (double x : v) {
      if (!std::isfinite(x)) bad(field, "values must be finite");
      if (positive && !(x > 0)) bad(field, "values must be positive");
    }
  };
  check_vector(d.spacing, n, "ElementSpacing", true);
  check_vector(d.offset, n, "Offset", false);
  check_vector(d.center_of_rotation, n, "CenterOfRotation", false);
  check_vector(d.transform_matrix, n * n, "TransformMatrix", false);
  for (char c : d.anatomical_orientation)
    if (!std::isalpha(static_cast<unsigned char>(c)) && c != '?')
      bad("AnatomicalOrientation", "must be letters such as RAI");
  // The product cannot overflow once each factor fits and the total matches `size`.
  std::uint64_t expected = element_size(d.element_type) * static_cast<std::uint64_t>(d.channels);
  for (std::int64_t v : d.dim_size) {
    const auto uv = static_cast<std::uint64_t>(v);
    if (uv > std::numeric_limits<std::uint64_t>::max() / expected)
      bad("DimSize", "image size overflows");
    expected *= uv;
  }
  if (expected != size)
    bad("data", "holds " + std::to_string(size) +
                    " bytes, but DimSize, ElementType and channels need " +
                    std::to_string(expected));
  for (const auto& [key, value] : d.extra_fields) {
    if (key.empty()) bad("extra_fields", "empty key");
    for (char c : key)
      if (static_cast<unsigned char>(c) <= 0x20 || c == '=' || c == 0x7f)
        bad("extra_fields",
            "key " + quote_text(key) + " contains a space, '=' or a control character");
    if (is_reserved_key(key))
      bad("extra_fields", "key " + key + " is written by the writer itself");
    for (char c : value)
      if (c == '\n' || c == '\r' || c == '\0')
        bad("extra_fields", "value of " + key + " contains a line break or NUL");
  }
}

std::vector<double> or_default(const std::vector<double>& v, std::size_t n, double fill) {
  return v.empty() ? std::vector<double>(n, fill) : v;
}

}  // namespace

void write_metaimage(const fs::path& path, const MetaImageHeader& d, const std::uint8_t* data,
                     std::size_t size, bool compress) {
  if (data == nullptr && size != 0)
    throw Error(ErrorKind::kInvalidArgument, kWriteOp, path.string(), "data is null");
  check_description(path, d, size);
  const auto n = static_cast<std::size_t>(d.ndims);
  std::vector<double> transform = d.transform_matrix;
  if (transform.empty()) {
    transform.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) transform[i * n + i] = 1.0;
  }

  std::string text = "ObjectType = Image\nNDims = " + std::to_string(n) +
                     "\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = " +
                     (compress ? "True" : "False") + "\n";
  std::size_t size_field = 0;
  if (compress) {
    text += "CompressedDataSize = ";
    size_field = text.size();
    text += std::string(kSizeFieldWidth, ' ') + "\n";
  }
  std::string dims;
  for (std::int64_t v : d.dim_size) dims += (dims.empty() ? "" : " ") + std::to_string(v);
  text += "TransformMatrix = " + join(transform) + "\n";
  text += "Offset = " + join(or_default(d.offset, n, 0.0)) + "\n";
  text += "CenterOfRotation = " + join(or_default(d.center_of_rotation, n, 0.0)) + "\n";
  text += "AnatomicalOrientation = " +
          (d.anatomical_orientation.empty() ? std::string("RAI") : d.anatomical_orientation) + "\n";
  text += "ElementSpacing = " + join(or_default(d.spacing, n, 1.0)) + "\n";
  text += "DimSize = " + dims + "\n";
  text += std::string("ElementType = ") + to_string(d.element_type) + "\n";
  if (d.channels > 1) text += "ElementNumberOfChannels = " + std::to_string(d.channels) + "\n";
  for (const auto& [key, value] : d.extra_fields) text += key + " = " + value + "\n";
  text += "ElementDataFile = LOCAL\n";

  AtomicFile out(path);
  out.write(text.data(), text.size());
  const std::uint64_t data_start = out.position();

  // Files are LSB; on a big-endian host each chunk is swapped in a copy.
  const std::size_t esize = element_size(d.element_type);
  const bool swap = kHostMsb && esize > 1;
  std::vector<std::uint8_t> swapped;
  const auto chunk_at = [&](std::size_t offset, std::size_t length) -> const std::uint8_t* {
    if (!swap) return data + offset;
    swapped.assign(data + offset, data + offset + length);
    swap_elements(swapped.data(), length, esize);
    return swapped.data();
  };

  if (!compress) {
    for (std::size_t done = 0; done < size; done += kIoChunk) {
      const std::size_t length = std::min(kIoChunk, size - done);
      out.write(chunk_at(done, length), length);
    }
  } else {
    z_stream z{};
    if (deflateInit(&z, Z_DEFAULT_COMPRESSION) != Z_OK)
      throw Error(ErrorKind::kIo, kWriteOp, path.string(), "cannot initialise zlib");
    struct DeflateEnd {
      z_stream* z;
      ~DeflateEnd() { deflateEnd(z); }
    } end_guard{&z};
    std::vector<std::uint8_t> buffer(256 * 1024);
    std::size_t done = 0;
    int rc = Z_OK;
    do {
      const std::size_t length = std::min(kIoChunk, size - done);
      z.next_in = const_cast<Bytef*>(chunk_at(done, length));  // zlib's API is not const-correct
      z.avail_in = static_cast<uInt>(length);
      done += length;
      const int flush = done == size ? Z_FINISH : Z_NO_FLUSH;
      do {
        z.next_out = buffer.data();
        z.avail_out = static_cast<uInt>(buffer.size());
        rc = deflate(&z, flush);
        if (rc == Z_STREAM_ERROR)
          throw Error(ErrorKind::kInternal, kWriteOp, path.string(), "deflate failed");
        out.write(buffer.data(), buffer.size() - z.avail_out);
      } while (z.avail_out == 0);
    } while (done < size);
    if (rc != Z_STREAM_END)
      throw Error(ErrorKind::kInternal, kWriteOp, path.string(), "deflate did not finish");
    out.write_at(size_field, std::to_string(out.position() - data_start));
  }
  out.commit();
}

// ---- Volume8 --------------------------------------------------------------------------

void write_volume_mha(const fs::path& path, const Volume8& volume, bool compress) {
  MetaImageHeader d;
  d.ndims = 3;
  d.dim_size.assign(volume.dims.begin(), volume.dims.end());
  d.element_type = MetaElementType::kUChar;
  d.spacing.assign(volume.spacing.begin(), volume.spacing.end());
  d.offset.assign(volume.offset.begin(), volume.offset.end());
  d.transform_matrix.assign(volume.direction.begin(), volume.direction.end());
  write_metaimage(path, d, volume.voxels.data(), volume.voxels.size(), compress);
}

Volume8 read_volume_mha(const fs::path& path, const MetaImageLimits& limits) {
  MetaImage image = read_metaimage(path, limits);
  const MetaImageHeader& h = image.header;
  if (h.ndims != 3 || h.element_type != MetaElementType::kUChar || h.channels != 1)
    throw Error(
        ErrorKind::kInvalidData, kReadOp, path.string(),
        "expected a 3-D MET_UCHAR volume with 1 channel, found NDims = " + std::to_string(h.ndims) +
            ", " + to_string(h.element_type) + ", " + std::to_string(h.channels) + " channel(s)");
  Volume8 volume;
  for (std::size_t i = 0; i < 3; ++i) {
    if (h.dim_size[i] > std::numeric_limits<int>::max())
      throw Error(ErrorKind::kLimitExceeded, kReadOp, path.string() + ", key DimSize",
                  "dimension " + std::to_string(h.dim_size[i]) + " is too large for a volume");
    volume.dims[i] = static_cast<int>(h.dim_size[i]);
    volume.spacing[i] = h.spacing[i];
    volume.offset[i] = h.offset[i];
  }
  std::copy(h.transform_matrix.begin(), h.transform_matrix.end(), volume.direction.begin());
  volume.voxels = std::move(image.data);
  return volume;
}

}  // namespace skinmap
