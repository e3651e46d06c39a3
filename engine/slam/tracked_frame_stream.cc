#include "engine/slam/tracked_frame_stream.h"

#include <chrono>
#include <string>


#include "engine/core/error.h"
#include "engine/features/thread_cpu_clock.h"

namespace skinmap {

namespace {
double seconds_since(ThreadCpuClock::time_point start) {
  return std::chrono::duration<double>(ThreadCpuClock::now() - start).count();
}
}  // namespace

TrackedFrameStream::TrackedFrameStream(CameraFrameSource& frames, const FeatureOptions& features,
                                       const FeatureTrackOptions& tracking, const CameraModel& camera,
                                       const ScaleMarkerOptions* marker, std::size_t lookahead)
    : frames_(frames),
      front_end_(features, tracking, camera),
      marker_(marker),
      size_(frames.size()),
      lookahead_(std::max<std::size_t>(1, lookahead)),
      markers_done_(marker == nullptr ? frames.size() : 0),
      thread_([this] { produce(); }) {
  if (marker_ != nullptr) marker_thread_ = std::thread([this] { detect_markers(); });
}

TrackedFrameStream::~TrackedFrameStream() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wanted_.notify_all();
  ready_.notify_all();
  thread_.join();
  if (marker_thread_.joinable()) marker_thread_.join();
}

void TrackedFrameStream::fail(std::exception_ptr failure) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!failure_) failure_ = failure;
  stop_ = true;
  ready_.notify_all();
  wanted_.notify_all();
}

void TrackedFrameStream::produce() {
  for (std::size_t i = 0; i < size_; ++i) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wanted_.wait(lock, [&] { return stop_ || i <= furthest_asked_ + lookahead_; });
      if (stop_) return;
    }
    StreamedFrame frame;
    bool keyframe = false;
    double decode = 0.0, features = 0.0;
    cv::Mat image;
    try {
      auto start = ThreadCpuClock::now();
      image = frames_.camera_frame(i);
      decode = seconds_since(start);
      if (marker_ != nullptr) {
        std::lock_guard<std::mutex> lock(mutex_);
        images_.emplace(i, image);
        ready_.notify_all();
      }
      start = ThreadCpuClock::now();
      TrackedFeatures tracked = front_end_.next(image);
      keyframe = tracked.keyframe;
      frame.features = std::move(tracked.features);
      features = seconds_since(start);
    } catch (...) {
      fail(std::current_exception());
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    StreamedFrame& held = held_[i];  // the marker thread may have filled in the marker already
    held.features = std::move(frame.features);
    produced_ = i + 1;
    keyframes_ += keyframe ? 1 : 0;
    decode_seconds_ += decode;
    feature_seconds_ += features;
    ready_.notify_all();
  }
}

void TrackedFrameStream::detect_markers() {
  for (std::size_t i = 0; i < size_; ++i) {
    cv::Mat image;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ready_.wait(lock, [&] { return stop_ || images_.count(i) > 0; });
      if (stop_) return;
      image = images_[i];
      images_.erase(i);
    }
    std::optional<ScaleMarkerDetection> found;
    double seconds = 0.0;
    try {
      const auto start = ThreadCpuClock::now();
      found = detect_scale_marker(marker_grey(image), *marker_);
      seconds = seconds_since(start);
    } catch (...) {
      fail(std::current_exception());
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    held_[i].marker = std::move(found);
    markers_done_ = i + 1;
    feature_seconds_ += seconds;
    ready_.notify_all();
  }
}

const StreamedFrame& TrackedFrameStream::at(std::size_t i) {
  if (i >= size_) {
    throw Error(ErrorKind::kInvalidArgument, "tracked frame stream", "frame " + std::to_string(i),
                "the session has " + std::to_string(size_) + " frames");
  }
  std::unique_lock<std::mutex> lock(mutex_);
  if (i > furthest_asked_) {
    furthest_asked_ = i;
    wanted_.notify_all();
  }
  ready_.wait(lock, [&] { return (produced_ > i && markers_done_ > i) || failure_ != nullptr || stop_; });
  if (failure_) std::rethrow_exception(failure_);
  const auto it = held_.find(i);
  if (it == held_.end()) {
    throw Error(ErrorKind::kInternal, "tracked frame stream", "frame " + std::to_string(i),
                "it was released, and Lucas-Kanade tracks cannot be recomputed out of order");
  }
  return it->second;
}

void TrackedFrameStream::release(std::size_t first, std::size_t last) {
  std::lock_guard<std::mutex> lock(mutex_);
  // Only frames both threads are done with: the marker thread may still write to later ones.
  last = std::min(last, std::min(produced_, markers_done_));
  if (first < last) held_.erase(held_.lower_bound(first), held_.lower_bound(last));
}

double TrackedFrameStream::feature_seconds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return feature_seconds_;
}

double TrackedFrameStream::decode_seconds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return decode_seconds_;
}

std::size_t TrackedFrameStream::sift_frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return keyframes_;
}

}  // namespace skinmap
