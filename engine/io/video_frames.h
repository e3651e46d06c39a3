// Frames of one video file (OpenCV's FFmpeg backend), read in order.
//
// Videos decode forwards only; asking for an earlier frame reopens the file. Not
// thread-safe: one reader per thread.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>

#include <opencv2/core/mat.hpp>

namespace cv {
class VideoCapture;
}

namespace skinmap {

class VideoFrameReader {
 public:
  explicit VideoFrameReader(std::filesystem::path path);
  ~VideoFrameReader();
  VideoFrameReader(VideoFrameReader&&) noexcept;
  VideoFrameReader& operator=(VideoFrameReader&&) noexcept;

  bool is_open() const;
  // Decodes frame `index` (8-bit BGR as the backend gives it); empty past the end.
  cv::Mat read(std::size_t index);
  // Decodes every frame once; returns how many there are. `on_frame` sees each one.
  template <typename OnFrame>
  std::size_t for_each(OnFrame&& on_frame);

 private:
  bool reopen();
  cv::Mat next();

  std::filesystem::path path_;
  std::unique_ptr<cv::VideoCapture> capture_;
  std::size_t next_index_ = 0;
};

template <typename OnFrame>
std::size_t VideoFrameReader::for_each(OnFrame&& on_frame) {
  if (next_index_ != 0 && !reopen()) return 0;
  std::size_t count = 0;
  for (cv::Mat frame = next(); !frame.empty(); frame = next()) {
    on_frame(count, frame);
    ++count;
  }
  return count;
}

}  // namespace skinmap
