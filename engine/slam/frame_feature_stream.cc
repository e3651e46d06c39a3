#include "engine/slam/frame_feature_stream.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <thread>
#include <vector>


namespace skinmap {

namespace {
double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

FrameFeatureStream::FrameFeatureStream(CameraFrameSource& frames, const FeatureExtractor& extractor,
                                       const ScaleMarkerOptions* marker, int threads, std::size_t window)
    : frames_(frames), extractor_(extractor), marker_(marker), threads_(std::max(1, threads)),
      window_(std::max<std::size_t>(window, 2 * static_cast<std::size_t>(std::max(1, threads)))) {}

const StreamedFrame& FrameFeatureStream::at(std::size_t i) {
  auto it = held_.find(i);
  if (it == held_.end()) {
    compute_batch(i);
    it = held_.find(i);
  }
  return it->second;
}

void FrameFeatureStream::release(std::size_t first, std::size_t last) {
  if (first < last) held_.erase(held_.lower_bound(first), held_.lower_bound(last));
}

void FrameFeatureStream::compute_batch(std::size_t first) {
  const std::size_t batch = 2 * static_cast<std::size_t>(threads_);
  std::vector<std::size_t> wanted;
  for (std::size_t i = first; i < frames_.size() && wanted.size() < batch; ++i) {
    if (held_.count(i) == 0) wanted.push_back(i);
  }
  auto start = std::chrono::steady_clock::now();
  std::vector<cv::Mat> images;
  for (std::size_t i : wanted) images.push_back(frames_.camera_frame(i));
  decode_seconds_ += seconds_since(start);

  start = std::chrono::steady_clock::now();
  std::vector<StreamedFrame> computed(wanted.size());
  std::vector<std::exception_ptr> failures(static_cast<std::size_t>(threads_));
  auto work = [&](std::size_t worker) {
    try {
    for (std::size_t j = worker; j < wanted.size(); j += static_cast<std::size_t>(threads_)) {
      computed[j].features = extractor_.extract(images[j]);
      if (marker_ != nullptr) {
        computed[j].marker = detect_scale_marker(marker_grey(images[j]), *marker_);
      }
    }
    } catch (...) {
      failures[worker] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads_; ++t) pool.emplace_back(work, static_cast<std::size_t>(t));
  work(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& failure : failures) {
    if (failure) std::rethrow_exception(failure);
  }
  feature_seconds_ += seconds_since(start);
  computed_ += wanted.size();
  for (std::size_t j = 0; j < wanted.size(); ++j) held_[wanted[j]] = std::move(computed[j]);
  // Keep the window: drop the frames furthest behind the batch.
  while (held_.size() > window_ && held_.begin()->first + window_ < first) held_.erase(held_.begin());
}

}  // namespace skinmap
