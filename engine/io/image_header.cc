#include "engine/io/image_header.h"

#include <array>
#include <cstdint>
#include <fstream>
#include <vector>

namespace skinmap {
namespace {

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
std::uint16_t be16(const unsigned char* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

std::optional<ImageHeader> parse_png(std::ifstream& in, std::string* why) {
  std::array<unsigned char, 29> head{};  // 8 signature + 4 length + 4 type + 13 IHDR data
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(head.data()), head.size())) {
    *why = "the PNG header is truncated";
    return std::nullopt;
  }
  if (be32(&head[8]) != 13 || head[12] != 'I' || head[13] != 'H' || head[14] != 'D' || head[15] != 'R') {
    *why = "the PNG does not start with an IHDR chunk";
    return std::nullopt;
  }
  ImageHeader header;
  header.format = ImageHeader::Format::kPng;
  const std::uint32_t width = be32(&head[16]);
  const std::uint32_t height = be32(&head[20]);
  if (width == 0 || height == 0 || width > 0x7fffffffU || height > 0x7fffffffU) {
    *why = "the PNG header gives an invalid size " + std::to_string(width) + "x" + std::to_string(height);
    return std::nullopt;
  }
  header.width = static_cast<int>(width);
  header.height = static_cast<int>(height);
  header.bit_depth = head[24];
  const int color_type = head[25];
  switch (color_type) {
    case 0: header.channels = 1; break;
    case 2: header.channels = 3; break;
    case 3: header.channels = 3; break;
    case 4: header.channels = 2; break;
    case 6: header.channels = 4; break;
    default:
      *why = "the PNG header has an unknown colour type " + std::to_string(color_type);
      return std::nullopt;
  }
  return header;
}

std::optional<ImageHeader> parse_jpeg(std::ifstream& in, std::string* why) {
  in.seekg(2);
  unsigned char marker[4];
  while (in.read(reinterpret_cast<char*>(marker), 2)) {
    if (marker[0] != 0xFF) {
      *why = "the JPEG marker sequence is corrupt";
      return std::nullopt;
    }
    const unsigned char type = marker[1];
    if (type == 0xFF) {  // fill byte
      in.seekg(-1, std::ios::cur);
      continue;
    }
    if (type == 0xD8 || (type >= 0xD0 && type <= 0xD7) || type == 0x01) continue;
    if (type == 0xD9 || type == 0xDA) break;  // end of image / start of scan before any SOF
    if (!in.read(reinterpret_cast<char*>(marker + 2), 2)) break;
    const std::uint16_t length = be16(marker + 2);
    if (length < 2) break;
    const bool is_sof = type >= 0xC0 && type <= 0xCF && type != 0xC4 && type != 0xC8 && type != 0xCC;
    if (is_sof) {
      unsigned char sof[6];
      if (!in.read(reinterpret_cast<char*>(sof), 6)) break;
      ImageHeader header;
      header.format = ImageHeader::Format::kJpeg;
      header.bit_depth = sof[0];
      header.height = be16(sof + 1);
      header.width = be16(sof + 3);
      header.channels = sof[5] == 1 ? 1 : 3;
      if (header.width == 0 || header.height == 0) {
        *why = "the JPEG header gives a zero size";
        return std::nullopt;
      }
      return header;
    }
    in.seekg(length - 2, std::ios::cur);
  }
  *why = "the JPEG has no frame header before its image data";
  return std::nullopt;
}

}  // namespace

std::optional<ImageHeader> read_image_header(const std::filesystem::path& path, std::string* why) {
  std::string ignored;
  if (why == nullptr) why = &ignored;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *why = "cannot open the file";
    return std::nullopt;
  }
  unsigned char magic[8] = {};
  in.read(reinterpret_cast<char*>(magic), 8);
  const auto got = in.gcount();
  in.clear();
  static constexpr unsigned char kPngMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (got == 8 && std::equal(magic, magic + 8, kPngMagic)) return parse_png(in, why);
  if (got >= 3 && magic[0] == 0xFF && magic[1] == 0xD8 && magic[2] == 0xFF) return parse_jpeg(in, why);
  *why = got == 0 ? "the file is empty" : "the file is neither a PNG nor a JPEG image";
  return std::nullopt;
}

}  // namespace skinmap
