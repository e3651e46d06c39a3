#include "engine/volume/plus_sequence.h"

#include <cstdlib>
#include <sstream>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "engine/core/error.h"

namespace skinmap {
namespace {

std::string frame_key(int frame, const std::string& key) {
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "Seq_Frame%04d_", frame);
  return prefix + key;
}

}  // namespace

PlusSequence::PlusSequence(const std::filesystem::path& path, const MetaImageLimits& limits)
    : path_(path), reader_(path, limits) {
  const MetaImageHeader& h = reader_.header();
  const std::string where = path.string();
  if (h.ndims != 3)
    throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where + ": NDims",
                "a sequence has 3 dimensions (columns, rows, frames), this has " + std::to_string(h.ndims));
  if (h.element_type != MetaElementType::kUChar || h.channels != 1)
    throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where + ": ElementType",
                "only single-channel MET_UCHAR B-mode frames are supported");
  width_ = static_cast<int>(h.dim_size[0]);
  height_ = static_cast<int>(h.dim_size[1]);
  frame_count_ = static_cast<int>(h.dim_size[2]);
  fields_.resize(static_cast<std::size_t>(frame_count_));
  int highest = -1;
  for (const auto& [key, value] : h.extra_fields) {
    if (key.rfind("Seq_Frame", 0) != 0) continue;
    char* end = nullptr;
    const long frame = std::strtol(key.c_str() + 9, &end, 10);
    if (end == key.c_str() + 9 || *end != '_')
      throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where + ": " + key,
                  "a per-frame field must be named Seq_FrameNNNN_<Name>");
    if (frame >= frame_count_ || frame < 0)
      throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where + ": " + key,
                  "names frame " + std::to_string(frame) + " but DimSize has " + std::to_string(frame_count_) +
                      " frames");
    highest = std::max(highest, static_cast<int>(frame));
    fields_[static_cast<std::size_t>(frame)].emplace_back(std::string(end + 1), value);
  }
  if (highest + 1 != frame_count_ && highest >= 0)
    throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where + ": DimSize",
                "DimSize has " + std::to_string(frame_count_) + " frames but per-frame fields stop at frame " +
                    std::to_string(highest));
}

const std::string* PlusSequence::field(int frame, const std::string& key) const {
  if (frame < 0 || frame >= frame_count_) return nullptr;
  for (const auto& [k, v] : fields_[static_cast<std::size_t>(frame)])
    if (k == key) return &v;
  return nullptr;
}

bool PlusSequence::has_valid_transform(int frame, const std::string& name) const {
  if (field(frame, name + "Transform") == nullptr) return false;
  const std::string* status = field(frame, name + "TransformStatus");
  return status == nullptr || *status == "OK";
}

Eigen::Matrix4d PlusSequence::transform(int frame, const std::string& name) const {
  const std::string key = name + "Transform";
  const std::string* text = field(frame, key);
  const std::string where = path_.string() + ": " + frame_key(frame, key);
  if (text == nullptr)
    throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where, "the frame has no such transform");
  std::istringstream in(*text);
  double v[16];
  int n = 0;
  while (n < 17 && in >> v[n < 16 ? n : 15]) ++n;
  if (n != 16 || !in.eof())
    throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where, "a transform is 16 numbers (row-major 4x4)");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
  if (!m.allFinite())
    throw Error(ErrorKind::kInvalidData, "read PLUS sequence", where, "the transform is not finite");
  return m;
}

std::vector<std::optional<Eigen::Matrix4d>> PlusSequence::image_to_reference(
    const Eigen::Matrix4d& image_to_probe) const {
  std::vector<std::optional<Eigen::Matrix4d>> out(static_cast<std::size_t>(frame_count_));
  for (int f = 0; f < frame_count_; ++f) {
    if (field(f, "ProbeToReferenceTransform") != nullptr) {
      if (has_valid_transform(f, "ProbeToReference"))
        out[static_cast<std::size_t>(f)] = transform(f, "ProbeToReference") * image_to_probe;
      continue;
    }
    for (const char* name : {"ProbeToTracker", "ReferenceToTracker"})
      if (field(f, std::string(name) + "Transform") == nullptr)
        throw Error(ErrorKind::kInvalidData, "read PLUS sequence",
                    path_.string() + ": " + frame_key(f, std::string(name) + "Transform"),
                    "the frame has no such transform, so it cannot be placed (need ProbeToTracker and "
                    "ReferenceToTracker, or ProbeToReference)");
    if (!has_valid_transform(f, "ProbeToTracker") || !has_valid_transform(f, "ReferenceToTracker")) continue;
    out[static_cast<std::size_t>(f)] =
        transform(f, "ReferenceToTracker").inverse() * transform(f, "ProbeToTracker") * image_to_probe;
  }
  return out;
}

bool PlusSequence::read_next(std::vector<std::uint8_t>& pixels) { return reader_.read_next(pixels); }

}  // namespace skinmap
