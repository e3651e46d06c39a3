#include "engine/io/video_frames.h"

#include <opencv2/videoio.hpp>

namespace skinmap {

VideoFrameReader::VideoFrameReader(std::filesystem::path path) : path_(std::move(path)) { reopen(); }
VideoFrameReader::~VideoFrameReader() = default;
VideoFrameReader::VideoFrameReader(VideoFrameReader&&) noexcept = default;
VideoFrameReader& VideoFrameReader::operator=(VideoFrameReader&&) noexcept = default;

bool VideoFrameReader::reopen() {
  capture_ = std::make_unique<cv::VideoCapture>(path_.string(), cv::CAP_FFMPEG);
  next_index_ = 0;
  return capture_->isOpened();
}

bool VideoFrameReader::is_open() const { return capture_ && capture_->isOpened(); }

cv::Mat VideoFrameReader::next() {
  cv::Mat frame;
  if (!is_open() || !capture_->read(frame)) return {};
  ++next_index_;
  return frame;
}

cv::Mat VideoFrameReader::read(std::size_t index) {
  if (index < next_index_ && !reopen()) return {};
  while (next_index_ < index) {
    if (!is_open() || !capture_->grab()) return {};
    ++next_index_;
  }
  return next();
}

}  // namespace skinmap
