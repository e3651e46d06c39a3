// A PlusSequence as a FrameSource, placed with ImageToReference
// (see PlusSequence::image_to_reference).
#pragma once

#include <filesystem>

#include "engine/volume/plus_sequence.h"
#include "engine/volume/reconstruct.h"

namespace skinmap {

class PlusFrameSource : public FrameSource {
 public:
  PlusFrameSource(const std::filesystem::path& sequence, const Eigen::Matrix4d& image_to_probe);

  int frame_count() const override { return sequence_.frame_count(); }
  int width() const override { return sequence_.width(); }
  int height() const override { return sequence_.height(); }
  std::optional<Eigen::Matrix4d> reference_from_pixel(int frame) const override;
  bool read_next(std::vector<std::uint8_t>& pixels) override { return sequence_.read_next(pixels); }

 private:
  PlusSequence sequence_;
  std::vector<std::optional<Eigen::Matrix4d>> poses_;
};

}  // namespace skinmap
