// PLUS sequence metafiles (.igs.mha / .seq.mha): uint8 frames stacked as the third
// dimension, with per-frame tracker transforms in Seq_FrameNNNN_<Name>Transform fields.
// Frames are streamed (MetaImageSliceReader), so only one is held decoded.
//
// Thread-safety: one thread at a time.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/io/metaimage.h"

namespace skinmap {

class PlusSequence {
 public:
  // Throws Error(kInvalidData) naming the file and the field for a sequence that is not
  // 3-D uint8 single-channel, or whose per-frame fields do not match its frame count.
  explicit PlusSequence(const std::filesystem::path& path, const MetaImageLimits& limits = {});

  const std::filesystem::path& path() const { return path_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int frame_count() const { return frame_count_; }
  const MetaImageHeader& header() const { return reader_.header(); }

  // True when frame `frame` has `<name>Transform` (e.g. "ProbeToTracker") with status
  // OK (or no status field).
  bool has_valid_transform(int frame, const std::string& name) const;
  // Throws Error(kInvalidData) naming the field when absent or not 16 numbers.
  Eigen::Matrix4d transform(int frame, const std::string& name) const;

  // Per frame, ImageToReference = inverse(ReferenceToTracker) * ProbeToTracker * ImageToProbe
  // (or ProbeToReference * ImageToProbe when the sequence stores that directly); empty
  // for frames whose transforms are INVALID. Throws Error(kInvalidData) naming the first
  // missing field when a frame has no such transforms at all.
  std::vector<std::optional<Eigen::Matrix4d>> image_to_reference(const Eigen::Matrix4d& image_to_probe) const;

  // The next frame's pixels (width*height, row-major); false after the last frame.
  bool read_next(std::vector<std::uint8_t>& pixels);
  int next_frame() const { return static_cast<int>(reader_.next_slice()); }

 private:
  const std::string* field(int frame, const std::string& key) const;

  std::filesystem::path path_;
  MetaImageSliceReader reader_;
  int width_ = 0;
  int height_ = 0;
  int frame_count_ = 0;
  // fields_[frame]: (key without the Seq_FrameNNNN_ prefix, value)
  std::vector<std::vector<std::pair<std::string, std::string>>> fields_;
};

}  // namespace skinmap
