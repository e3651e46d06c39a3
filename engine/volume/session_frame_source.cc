#include "engine/volume/session_frame_source.h"

#include <string>

#include "engine/core/error.h"

namespace skinmap {

SessionFrameSource::SessionFrameSource(SessionBundle& bundle, const PosesFile& poses) : bundle_(bundle) {
  if (poses.frames.size() != bundle.frame_count())
    throw Error(ErrorKind::kInvalidData, "compound session", "poses.json",
                "has " + std::to_string(poses.frames.size()) + " frames but the session has " +
                    std::to_string(bundle.frame_count()));
  const auto& us = bundle.session().ultrasound;
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
  scale(0, 0) = us.spacing_mm[0];
  scale(1, 1) = us.spacing_mm[1];
  for (const FramePose& p : poses.frames) {
    if (p.tracked && p.world_from_image) poses_.push_back(p.world_from_image->to_matrix4() * scale);
    else poses_.emplace_back();
  }
}

int SessionFrameSource::width() const { return bundle_.session().ultrasound.width; }
int SessionFrameSource::height() const { return bundle_.session().ultrasound.height; }

std::optional<Eigen::Matrix4d> SessionFrameSource::reference_from_pixel(int frame) const {
  if (frame < 0 || frame >= frame_count()) return std::nullopt;
  return poses_[static_cast<std::size_t>(frame)];
}

bool SessionFrameSource::read_next(std::vector<std::uint8_t>& pixels) {
  if (next_ >= frame_count()) return false;
  const cv::Mat m = bundle_.ultrasound_frame(static_cast<std::size_t>(next_));
  if (m.type() != CV_8UC1 || m.cols != width() || m.rows != height())
    throw Error(ErrorKind::kInvalidData, "compound session", "ultrasound frame " + std::to_string(next_),
                "expected " + std::to_string(width()) + "x" + std::to_string(height()) + " 8-bit grey");
  pixels.resize(static_cast<std::size_t>(m.total()));
  for (int r = 0; r < m.rows; ++r)
    std::copy(m.ptr<std::uint8_t>(r), m.ptr<std::uint8_t>(r) + m.cols, pixels.data() + static_cast<std::size_t>(r) * m.cols);
  ++next_;
  return true;
}

}  // namespace skinmap
