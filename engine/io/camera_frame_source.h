// Camera frames pulled one at a time, so a long session is never held decoded.
#pragma once

#include <cstddef>

#include <opencv2/core/mat.hpp>

namespace skinmap {

class SessionBundle;

class CameraFrameSource {
 public:
  virtual ~CameraFrameSource() = default;
  virtual std::size_t size() const = 0;
  // 8-bit BGR frame `index`.
  virtual cv::Mat camera_frame(std::size_t index) = 0;
};

// The camera frames of an opened bundle.
class BundleCameraFrames : public CameraFrameSource {
 public:
  explicit BundleCameraFrames(SessionBundle& bundle) : bundle_(bundle) {}
  std::size_t size() const override;
  cv::Mat camera_frame(std::size_t index) override;

 private:
  SessionBundle& bundle_;
};

}  // namespace skinmap
