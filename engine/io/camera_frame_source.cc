#include "engine/io/camera_frame_source.h"

#include "engine/io/session_bundle.h"

namespace skinmap {

std::size_t BundleCameraFrames::size() const { return bundle_.frame_count(); }

cv::Mat BundleCameraFrames::camera_frame(std::size_t index) { return bundle_.camera_frame(index); }

}  // namespace skinmap
