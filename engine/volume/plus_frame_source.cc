#include "engine/volume/plus_frame_source.h"

namespace skinmap {

PlusFrameSource::PlusFrameSource(const std::filesystem::path& sequence, const Eigen::Matrix4d& image_to_probe)
    : sequence_(sequence), poses_(sequence_.image_to_reference(image_to_probe)) {}

std::optional<Eigen::Matrix4d> PlusFrameSource::reference_from_pixel(int frame) const {
  if (frame < 0 || frame >= static_cast<int>(poses_.size())) return std::nullopt;
  // PLUS frames have ElementSpacing 1: pixel indices are the image coordinates.
  return poses_[static_cast<std::size_t>(frame)];
}

}  // namespace skinmap
