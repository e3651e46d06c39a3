// What skin SLAM reads its frames through: one frame's features (and scale-marker
// sighting) at a time, computed ahead of the tracker, with the frames the tracker is
// done with freed. Two kinds (slam_options.h, FrameStreamKind): SIFT on every frame
// (frame_feature_stream.h) and SIFT on keyframes with Lucas-Kanade tracks between
// (tracked_frame_stream.h).
#pragma once

#include <cstddef>
#include <optional>

#include "engine/features/frame_features.h"
#include "engine/features/scale_marker_detector.h"

namespace skinmap {

struct StreamedFrame {
  FrameFeatures features;
  std::optional<ScaleMarkerDetection> marker;  // distorted pixels, when looked for and found
};

class FrameStream {
 public:
  virtual ~FrameStream() = default;

  virtual std::size_t size() const = 0;
  // Frame i, waiting for it if it is not ready. The reference stays valid until the
  // frame is released (or, for a stream that recomputes, evicted by reading far ahead).
  virtual const StreamedFrame& at(std::size_t i) = 0;
  // Frees the frames with first <= index < last (the tracker is done with them).
  virtual void release(std::size_t first, std::size_t last) = 0;
  void release_before(std::size_t i) { release(0, i); }

  virtual double feature_seconds() const = 0;  // time spent computing features and markers
  virtual double decode_seconds() const = 0;
  // Frames whose features came from a SIFT over the whole image or parts of it.
  virtual std::size_t sift_frames() const = 0;
};

}  // namespace skinmap
