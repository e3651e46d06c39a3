// A session bundle's ultrasound frames placed by a poses.json (T_world_image per frame)
// as a FrameSource. Pixel (c, r) lies at (c*sx, r*sy, 0) in the image frame
// (shared/spec/session-format.md), so reference_from_pixel = world_from_image * diag(sx, sy, 1).
#pragma once

#include "engine/io/poses_file.h"
#include "engine/io/session_bundle.h"
#include "engine/volume/reconstruct.h"

namespace skinmap {

class SessionFrameSource : public FrameSource {
 public:
  // Throws Error(kInvalidData) when poses.json has a different frame count.
  SessionFrameSource(SessionBundle& bundle, const PosesFile& poses);

  int frame_count() const override { return static_cast<int>(poses_.size()); }
  int width() const override;
  int height() const override;
  std::optional<Eigen::Matrix4d> reference_from_pixel(int frame) const override;
  bool read_next(std::vector<std::uint8_t>& pixels) override;

 private:
  SessionBundle& bundle_;
  std::vector<std::optional<Eigen::Matrix4d>> poses_;
  int next_ = 0;
};

}  // namespace skinmap
