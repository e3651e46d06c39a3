// Writing a session directory per shared/spec/session-format.md.
//
// Frames are written as they come (a simulator or a recorder streams them);
// session.json is written last and atomically, so a folder without it is visibly
// incomplete and never mistaken for a session.
#pragma once

#include <filesystem>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "engine/io/session.h"

namespace skinmap {

class SessionWriter {
 public:
  // `header` holds everything but frames (they are appended by add_frame). The folder is
  // created; an existing session.json in it is an error unless `overwrite`.
  SessionWriter(std::filesystem::path dir, Session header, bool overwrite = false);

  // Writes camera/NNNNNN.png (8-bit BGR or grey) and ultrasound/NNNNNN.png (8-bit grey)
  // after checking them against the header's sizes.
  void add_frame(double t, const cv::Mat& camera, const cv::Mat& ultrasound);

  void set_ground_truth(GroundTruth truth);

  // Writes ground_truth.json (if set) and then session.json. Returns the session.
  const Session& finish();

  std::size_t frame_count() const { return session_.frames.size(); }

 private:
  std::filesystem::path dir_;
  Session session_;
  std::optional<GroundTruth> truth_;
  bool finished_ = false;
};

// Encodes `image` as PNG and writes it atomically; throws Error(kIo) on failure.
void write_png(const std::filesystem::path& path, const cv::Mat& image);

// Pretty-printed JSON, written atomically.
void write_json_file(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace skinmap
