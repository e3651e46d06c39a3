// Ultrasound frames pulled one at a time (fusion needs only the current and previous
// one), with the image geometry: pixel (c, r) is at (c*sx, r*sy, 0) mm in the image
// frame, and T_camera_image places the image on the probe's camera.
#pragma once

#include <cstddef>

#include <opencv2/core/mat.hpp>

#include "engine/geometry/rigid3.h"

namespace skinmap {

class SessionBundle;

struct UltrasoundGeometry {
  double spacing_x_mm = 0.0;
  double spacing_y_mm = 0.0;
  Rigid3 camera_from_image;
};

class UltrasoundFrameSource {
 public:
  virtual ~UltrasoundFrameSource() = default;
  virtual std::size_t size() const = 0;
  // 8-bit grey frame `index`.
  virtual cv::Mat ultrasound_frame(std::size_t index) = 0;
};

class BundleUltrasoundFrames : public UltrasoundFrameSource {
 public:
  explicit BundleUltrasoundFrames(SessionBundle& bundle) : bundle_(bundle) {}
  std::size_t size() const override;
  cv::Mat ultrasound_frame(std::size_t index) override;

 private:
  SessionBundle& bundle_;
};

UltrasoundGeometry ultrasound_geometry(const SessionBundle& bundle);

}  // namespace skinmap
