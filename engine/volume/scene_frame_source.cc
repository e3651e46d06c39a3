#include "engine/volume/scene_frame_source.h"

namespace skinmap {

SceneFrameSource::SceneFrameSource(const sim::SimulatedScene& scene, bool inclusion_mask)
    : scene_(scene), inclusion_mask_(inclusion_mask) {}

int SceneFrameSource::frame_count() const { return static_cast<int>(scene_.frame_count()); }
int SceneFrameSource::width() const { return scene_.options().ultrasound.width; }
int SceneFrameSource::height() const { return scene_.options().ultrasound.height; }

std::optional<Eigen::Matrix4d> SceneFrameSource::reference_from_pixel(int frame) const {
  if (frame < 0 || frame >= frame_count()) return std::nullopt;
  // Pixel (c, r) lies at (c * s, r * s, 0) in the image frame (session-format.md).
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
  scale(0, 0) = scale(1, 1) = scene_.options().ultrasound.spacing_mm;
  return scene_.world_from_image(static_cast<std::size_t>(frame)).to_matrix4() * scale;
}

bool SceneFrameSource::read_next(std::vector<std::uint8_t>& pixels) {
  if (next_ >= frame_count()) return false;
  cv::Mat mask;
  const cv::Mat image = scene_.render_ultrasound(static_cast<std::size_t>(next_++), inclusion_mask_ ? &mask : nullptr);
  const cv::Mat& m = inclusion_mask_ ? mask : image;
  pixels.resize(m.total());
  for (int r = 0; r < m.rows; ++r)
    std::copy(m.ptr<std::uint8_t>(r), m.ptr<std::uint8_t>(r) + m.cols,
              pixels.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(m.cols));
  return true;
}

}  // namespace skinmap
