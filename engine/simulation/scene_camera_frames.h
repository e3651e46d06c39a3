// A simulated scene's camera frames as a CameraFrameSource, rendered when read: SLAM,
// planar tracking and their benchmarks run on a scene without writing it to disk.
#pragma once

#include "engine/io/camera_frame_source.h"
#include "engine/simulation/simulator.h"

namespace skinmap::sim {

class SceneCameraFrames : public CameraFrameSource {
 public:
  explicit SceneCameraFrames(const SimulatedScene& scene) : scene_(scene) {}
  std::size_t size() const override { return scene_.frame_count(); }
  cv::Mat camera_frame(std::size_t index) override { return scene_.render_camera(index); }

 private:
  const SimulatedScene& scene_;
};

}  // namespace skinmap::sim
