// A simulated scene's ultrasound frames at their true poses, as a FrameSource: frames
// are rendered when read, so nothing is written to disk. For measuring compounding
// against the phantom's ground truth (the 1.62 ml inclusion) and for leave-out checks.
// Thread-safety: like any FrameSource, one reconstruction at a time.
#pragma once

#include "engine/simulation/simulator.h"
#include "engine/volume/reconstruct.h"

namespace skinmap {

class SceneFrameSource : public FrameSource {
 public:
  // `inclusion_mask`: frames are the renderer's inclusion mask (255 inside the
  // 1.62 ml cylinder, 0 elsewhere) instead of B-mode, to measure the geometry of
  // compounding and surface extraction without segmenting speckle.
  explicit SceneFrameSource(const sim::SimulatedScene& scene, bool inclusion_mask = false);

  int frame_count() const override;
  int width() const override;
  int height() const override;
  std::optional<Eigen::Matrix4d> reference_from_pixel(int frame) const override;
  bool read_next(std::vector<std::uint8_t>& pixels) override;

 private:
  const sim::SimulatedScene& scene_;
  bool inclusion_mask_ = false;
  int next_ = 0;
};

}  // namespace skinmap
