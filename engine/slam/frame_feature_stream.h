// Camera frames turned into SIFT features (and scale-marker sightings) in parallel
// batches ahead of the tracker, keeping only a window of recent frames in memory: a
// 430-frame session never holds more than `window` frames' features. Frames evicted
// or released are recomputed when asked for again (same features: SIFT is per frame).
#pragma once

#include <cstddef>
#include <map>

#include "engine/features/feature_extractor.h"
#include "engine/io/camera_frame_source.h"
#include "engine/slam/frame_stream.h"

namespace skinmap {

class FrameFeatureStream : public FrameStream {
 public:
  // `marker` null: no marker search. Frames are decoded on the calling thread (the source
  // need not be thread-safe); extraction runs on `threads` threads.
  FrameFeatureStream(CameraFrameSource& frames, const FeatureExtractor& extractor, const ScaleMarkerOptions* marker,
                     int threads, std::size_t window = 64);

  std::size_t size() const override { return frames_.size(); }
  // Frame i, computed (with the batch after it) if not held. The reference stays valid
  // until a call for a frame more than `window` away evicts it.
  const StreamedFrame& at(std::size_t i) override;
  void release(std::size_t first, std::size_t last) override;

  double feature_seconds() const override { return feature_seconds_; }  // wall time extracting
  double decode_seconds() const override { return decode_seconds_; }
  std::size_t sift_frames() const override { return computed_; }  // recomputed frames count again

 private:
  void compute_batch(std::size_t first);

  CameraFrameSource& frames_;
  const FeatureExtractor& extractor_;
  const ScaleMarkerOptions* marker_;
  int threads_;
  std::size_t window_;
  std::map<std::size_t, StreamedFrame> held_;
  double feature_seconds_ = 0.0;
  double decode_seconds_ = 0.0;
  std::size_t computed_ = 0;
};

}  // namespace skinmap
