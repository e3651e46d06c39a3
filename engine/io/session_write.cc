#include "engine/io/session_write.h"

#include <cstdio>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap {
namespace fs = std::filesystem;
namespace {

std::string frame_name(const char* folder, std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "%s/%06zu.png", folder, index);
  return name;
}

void check_frame(const cv::Mat& image, int width, int height, bool grey_only, const char* what) {
  const bool channels_ok = image.channels() == 1 || (!grey_only && image.channels() == 3);
  if (image.depth() != CV_8U || !channels_ok || image.cols != width || image.rows != height) {
    throw Error(ErrorKind::kInvalidArgument, std::string("write ") + what + " frame", what,
                "expected an 8-bit " + std::string(grey_only ? "grey" : "BGR or grey") + " image of " +
                    std::to_string(width) + "x" + std::to_string(height) + ", got " + std::to_string(image.cols) +
                    "x" + std::to_string(image.rows) + " with " + std::to_string(image.channels()) + " channels");
  }
}

}  // namespace

void write_png(const fs::path& path, const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  // OpenCV's defaults are its speed-tuned setting (level 1, SUB filter, RLE strategy):
  // noisy camera frames barely compress further, and on simulated sessions it encodes
  // twice as fast as an explicit level 1 (adaptive filters) with 6% smaller files.
  if (!cv::imencode(".png", image, bytes)) {
    throw Error(ErrorKind::kIo, "encode PNG", path.string(), "OpenCV could not encode the image");
  }
  write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

void write_json_file(const fs::path& path, const nlohmann::json& value) {
  write_file_atomically(path, value.dump(1) + "\n");
}

SessionWriter::SessionWriter(fs::path dir, Session header, bool overwrite)
    : dir_(std::move(dir)), session_(std::move(header)) {
  session_.frames.clear();
  std::error_code ec;
  if (!overwrite && fs::exists(dir_ / "session.json", ec)) {
    throw Error(ErrorKind::kInvalidArgument, "write session", dir_.string(),
                "it already holds a session.json (choose another folder or overwrite)");
  }
  // session.json goes first: a re-run into the same folder must not look complete early.
  if (overwrite) fs::remove(dir_ / "session.json", ec);
  for (const char* sub : {"camera", "ultrasound"}) {
    fs::create_directories(dir_ / sub, ec);
    if (ec) throw Error(ErrorKind::kIo, "create folder", (dir_ / sub).string(), ec.message());
  }
}

void SessionWriter::add_frame(double t, const cv::Mat& camera, const cv::Mat& ultrasound) {
  if (finished_) throw Error(ErrorKind::kInvalidArgument, "add frame", dir_.string(), "the session is finished");
  if (!session_.frames.empty() && t < session_.frames.back().t) {
    throw Error(ErrorKind::kInvalidArgument, "add frame", dir_.string(),
                "timestamps must not decrease (" + std::to_string(t) + " after " +
                    std::to_string(session_.frames.back().t) + ")");
  }
  check_frame(camera, session_.camera.width, session_.camera.height, false, "camera");
  check_frame(ultrasound, session_.ultrasound.width, session_.ultrasound.height, true, "ultrasound");
  const std::size_t index = session_.frames.size();
  FrameEntry entry{t, frame_name("camera", index), frame_name("ultrasound", index)};
  write_png(dir_ / entry.camera_file, camera);
  write_png(dir_ / entry.ultrasound_file, ultrasound);
  session_.frames.push_back(std::move(entry));
}

void SessionWriter::set_ground_truth(GroundTruth truth) { truth_ = std::move(truth); }

const Session& SessionWriter::finish() {
  if (session_.frames.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "finish session", dir_.string(), "no frame was added");
  }
  if (truth_) {
    if (truth_->world_from_camera.size() != session_.frames.size()) {
      throw Error(ErrorKind::kInvalidArgument, "write ground truth", dir_.string(),
                  "it has " + std::to_string(truth_->world_from_camera.size()) + " camera poses for " +
                      std::to_string(session_.frames.size()) + " frames");
    }
    write_json_file(dir_ / "ground_truth.json", ground_truth_to_json(*truth_));
  }
  write_json_file(dir_ / "session.json", session_to_json(session_));
  finished_ = true;
  return session_;
}

}  // namespace skinmap
