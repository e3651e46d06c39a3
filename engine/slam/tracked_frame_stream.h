// Camera frames turned into features by the Lucas-Kanade front end
// (engine/features/feature_track_front_end.h: SIFT on its keyframes, flow between, each
// track carrying its keyframe's descriptor), on a thread of its own running ahead of
// the tracker. Every frame still gets a FrameFeatures the guided descriptor search can
// use, at a fraction of SIFT's cost on every frame (the issue-5 target: a 430-frame
// session in 15 s on 2 cores, where SIFT on every frame alone takes ~60 s).
//
// Scale-marker detection, when asked for, runs on a second thread of its own, so that the
// tracker, the flow and the marker search share the cores between them.
//
// The front end follows the frames in order, so a released frame cannot be recomputed:
// the consumer releases only frames it will not ask for again (at() of a released frame
// throws). Results repeat to the bit: the thread changes when a frame is ready, never
// what it holds.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <map>
#include <mutex>
#include <thread>

#include "engine/camera/camera_model.h"
#include "engine/features/feature_track_front_end.h"
#include "engine/io/camera_frame_source.h"
#include "engine/slam/frame_stream.h"

namespace skinmap {

class TrackedFrameStream : public FrameStream {
 public:
  // `marker` null: no marker search (else it must outlive the stream). The source is
  // read on the stream's thread only, from construction until destruction, and must not
  // be used elsewhere meanwhile. `lookahead`: frames computed beyond the furthest asked
  // for (bounds memory: ~0.4 MB per frame at 800 tracks). Throws Error(kInvalidArgument)
  // naming a bad option.
  TrackedFrameStream(CameraFrameSource& frames, const FeatureOptions& features, const FeatureTrackOptions& tracking,
                     const CameraModel& camera, const ScaleMarkerOptions* marker, std::size_t lookahead = 32);
  ~TrackedFrameStream() override;
  TrackedFrameStream(const TrackedFrameStream&) = delete;
  TrackedFrameStream& operator=(const TrackedFrameStream&) = delete;

  std::size_t size() const override { return size_; }
  // Rethrows, on the caller's thread, anything the front end threw.
  const StreamedFrame& at(std::size_t i) override;
  void release(std::size_t first, std::size_t last) override;

  // The stream threads' CPU time on features and markers (not their waits for a core).
  double feature_seconds() const override;
  double decode_seconds() const override;
  std::size_t sift_frames() const override;  // the front end's keyframes

 private:
  void produce();         // decoding and the front end, in frame order
  void detect_markers();  // on the decoded images the producer leaves
  void fail(std::exception_ptr failure);

  CameraFrameSource& frames_;
  FeatureTrackFrontEnd front_end_;
  const ScaleMarkerOptions* marker_;
  const std::size_t size_;
  const std::size_t lookahead_;

  mutable std::mutex mutex_;
  std::condition_variable ready_;     // a frame was added, or the thread stopped
  std::condition_variable wanted_;    // the consumer asked further ahead, or wants the thread to stop
  std::map<std::size_t, StreamedFrame> held_;
  std::map<std::size_t, cv::Mat> images_;  // decoded, awaiting the marker search
  std::size_t produced_ = 0;          // frames [0, produced_) have their features
  std::size_t markers_done_ = 0;      // ... and [0, markers_done_) their marker search
  std::size_t furthest_asked_ = 0;
  bool stop_ = false;
  std::exception_ptr failure_;
  std::size_t keyframes_ = 0;
  double feature_seconds_ = 0.0, decode_seconds_ = 0.0;
  // Last: started once everything above is ready.
  std::thread thread_;
  std::thread marker_thread_;
};

}  // namespace skinmap
