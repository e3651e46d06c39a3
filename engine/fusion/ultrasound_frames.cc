#include "engine/fusion/ultrasound_frames.h"

#include "engine/io/session_bundle.h"

namespace skinmap {

std::size_t BundleUltrasoundFrames::size() const { return bundle_.frame_count(); }

cv::Mat BundleUltrasoundFrames::ultrasound_frame(std::size_t index) { return bundle_.ultrasound_frame(index); }

UltrasoundGeometry ultrasound_geometry(const SessionBundle& bundle) {
  const Session& session = bundle.session();
  return {session.ultrasound.spacing_mm[0], session.ultrasound.spacing_mm[1], camera_from_image(session)};
}

}  // namespace skinmap
