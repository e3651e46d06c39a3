// Checks of every file a parsed session names: inside the bundle, present, decodable,
// of the declared size and pixel format; and of the optional calibration recordings.
#pragma once

#include <filesystem>
#include <string>

#include "engine/core/problems.h"
#include "engine/core/progress.h"
#include "engine/io/bundle_limits.h"
#include "engine/io/session.h"

namespace skinmap {

enum class ImageRole {
  kCamera,      // 8-bit BGR or gray, PNG or JPEG
  kUltrasound,  // 8-bit gray PNG
};

struct ExpectedImage {
  ImageRole role = ImageRole::kCamera;
  int width = 0;   // 0: any size
  int height = 0;
  std::string size_source;  // what declares the size, for messages: "camera.width/height"
};

// Checks one image file named `relative` inside `root`; records problems under `relative`.
// With `decode` false only the header is checked.
void check_image_file(const std::filesystem::path& root, const std::string& relative,
                      const ExpectedImage& expected, const BundleLimits& limits, bool decode,
                      ProblemList& problems);

// Checks every camera and ultrasound file or video of `session`. Frames are decoded in
// parallel; problems are listed in frame order.
void validate_session_files(const std::filesystem::path& root, const Session& session,
                            const BundleLimits& limits, bool decode, Progress& progress,
                            ProblemList& problems);

// Checks calibration/ when present: checkerboard.json and its images, single-wall.json
// and its paired camera/ultrasound images.
void validate_calibration_folder(const std::filesystem::path& root, const BundleLimits& limits,
                                 bool decode, ProblemList& problems);

}  // namespace skinmap
