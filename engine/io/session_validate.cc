#include "engine/io/session_validate.h"

#include <algorithm>
#include <fstream>
#include <set>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engine/core/file_util.h"
#include "engine/core/json_fields.h"
#include "engine/io/image_header.h"
#include "engine/io/session_parse.h"
#include "engine/io/video_frames.h"

namespace skinmap {
namespace fs = std::filesystem;
namespace {

std::string size_text(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

// A JPEG cut short still "decodes" (libjpeg fills the rest with grey), so its end
// marker is checked explicitly.
bool jpeg_has_end_marker(const fs::path& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const std::streamoff size = in.tellg();
  const std::streamoff tail_size = std::min<std::streamoff>(size, 4096);
  if (tail_size < 2) return false;
  std::string tail(static_cast<std::size_t>(tail_size), '\0');
  in.seekg(size - tail_size);
  in.read(tail.data(), tail_size);
  std::size_t end = tail.size();
  while (end > 0 && tail[end - 1] == '\0') --end;  // some encoders pad with zeros
  return end >= 2 && static_cast<unsigned char>(tail[end - 2]) == 0xFF &&
         static_cast<unsigned char>(tail[end - 1]) == 0xD9;
}

bool is_regular_file_inside(const fs::path& root, const std::string& relative, ProblemList& problems) {
  const fs::path path = root / relative;
  std::error_code ec;
  const auto status = fs::symlink_status(path, ec);
  if (ec || !fs::exists(status)) {
    problems.add(relative, "missing: no such file in the bundle");
    return false;
  }
  if (!resolves_inside(root, path)) {
    problems.add(relative, "refused: it is a link that resolves outside the bundle");
    return false;
  }
  if (!fs::is_regular_file(path, ec)) {
    problems.add(relative, "expected a regular file");
    return false;
  }
  return true;
}

void check_video(const fs::path& root, const std::string& relative, const Session& session,
                 const ExpectedImage& expected, const BundleLimits& limits, Progress& progress,
                 ProblemList& problems) {
  if (!is_regular_file_inside(root, relative, problems)) return;
  VideoFrameReader reader(root / relative);
  if (!reader.is_open()) {
    problems.add(relative, "cannot be opened as a video (OpenCV FFmpeg backend)");
    return;
  }
  bool size_reported = false;
  const std::size_t count = reader.for_each([&](std::size_t index, const cv::Mat& frame) {
    progress.check_cancelled();
    if (!size_reported && (frame.cols > limits.max_image_side || frame.rows > limits.max_image_side)) {
      problems.add(relative, "frames are " + size_text(frame.cols, frame.rows) + ", larger than max_image_side " +
                                 std::to_string(limits.max_image_side));
      size_reported = true;
    }
    if (!size_reported && (frame.cols != expected.width || frame.rows != expected.height)) {
      problems.add(relative, "frame " + std::to_string(index) + " is " + size_text(frame.cols, frame.rows) +
                                 ", but " + expected.size_source + " declares " +
                                 size_text(expected.width, expected.height));
      size_reported = true;
    }
  });
  if (count != session.frames.size()) {
    problems.add(relative, "has " + std::to_string(count) + " decodable frames, but session.json:/frames lists " +
                               std::to_string(session.frames.size()));
  }
}

ExpectedImage camera_expectation(const Session& s) {
  return {ImageRole::kCamera, s.camera.width, s.camera.height, "session.json:/camera width/height"};
}
ExpectedImage ultrasound_expectation(const Session& s) {
  return {ImageRole::kUltrasound, s.ultrasound.width, s.ultrasound.height,
          "session.json:/ultrasound width/height"};
}

std::vector<std::string> images_in(const fs::path& root, const std::string& folder) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(root / folder, ec)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".PNG" || ext == ".JPG") {
      names.push_back(folder + "/" + entry.path().filename().string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::optional<nlohmann::json> read_json_file(const fs::path& root, const std::string& relative,
                                             const BundleLimits& limits, ProblemList& problems) {
  if (!is_regular_file_inside(root, relative, problems)) return std::nullopt;
  try {
    return parse_json_text(read_file_limited(root / relative, limits.max_json_bytes), relative, problems);
  } catch (const std::exception& e) {
    problems.add(relative, e.what());
    return std::nullopt;
  }
}

void check_checkerboard_spec(const nlohmann::json& spec, const std::string& pointer, ProblemList& problems) {
  JsonFieldReader board(spec, pointer, problems);
  if (auto corners = board.numbers("inner_corners", Presence::kRequired, 2)) {
    for (std::size_t i = 0; i < 2; ++i) {
      const double n = (*corners)[i];
      if (n < 2 || n > 100 || n != static_cast<int>(n)) {
        problems.add(json_pointer_append(board.pointer_of("inner_corners"), i),
                     "expected an integer count of inner corners in [2, 100]");
      }
    }
  }
  board.number_in("square_mm", Presence::kRequired, 1e-3, 1000.0);
}

}  // namespace

void check_image_file(const fs::path& root, const std::string& relative, const ExpectedImage& expected,
                      const BundleLimits& limits, bool decode, ProblemList& problems) {
  if (!is_regular_file_inside(root, relative, problems)) return;
  const fs::path path = root / relative;
  std::string why;
  const auto header = read_image_header(path, &why);
  if (!header) {
    problems.add(relative, "not a readable image: " + why);
    return;
  }
  if (header->width > limits.max_image_side || header->height > limits.max_image_side ||
      static_cast<std::uint64_t>(header->width) * static_cast<std::uint64_t>(header->height) >
          limits.max_image_pixels) {
    problems.add(relative, "refused: its header declares " + size_text(header->width, header->height) +
                               " pixels, over the image limits (max_image_side " +
                               std::to_string(limits.max_image_side) + ", max_image_pixels " +
                               std::to_string(limits.max_image_pixels) + ")");
    return;
  }
  bool ok = true;
  if (expected.width > 0 && (header->width != expected.width || header->height != expected.height)) {
    problems.add(relative, "is " + size_text(header->width, header->height) + ", but " + expected.size_source +
                               " declares " + size_text(expected.width, expected.height));
    ok = false;
  }
  if (header->bit_depth != 8) {
    problems.add(relative, "expected 8 bits per sample, found " + std::to_string(header->bit_depth));
    ok = false;
  }
  if (expected.role == ImageRole::kUltrasound) {
    if (header->format != ImageHeader::Format::kPng || header->channels != 1) {
      problems.add(relative, "expected an 8-bit grey PNG for an ultrasound frame, found a " +
                                 std::string(header->format == ImageHeader::Format::kPng ? "PNG" : "JPEG") +
                                 " with " + std::to_string(header->channels) + " channels");
      ok = false;
    }
  } else if (header->channels != 1 && header->channels != 3) {
    problems.add(relative, "expected a grey or colour (BGR) camera image, found " +
                               std::to_string(header->channels) + " channels");
    ok = false;
  }
  if (!ok || !decode) return;
  if (header->format == ImageHeader::Format::kJpeg && !jpeg_has_end_marker(path)) {
    problems.add(relative, "the JPEG is truncated (no end-of-image marker)");
    return;
  }
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) {
    problems.add(relative, "cannot be decoded: the image data is corrupt or truncated");
  } else if (image.cols != header->width || image.rows != header->height) {
    problems.add(relative, "decodes to " + size_text(image.cols, image.rows) + ", not the " +
                               size_text(header->width, header->height) + " its header declares");
  }
}

void validate_session_files(const fs::path& root, const Session& session, const BundleLimits& limits,
                            bool decode, Progress& progress, ProblemList& problems) {
  const ExpectedImage camera = camera_expectation(session);
  const ExpectedImage ultrasound = ultrasound_expectation(session);
  const bool per_frame_files = session.camera_video.empty() || session.ultrasound_video.empty();
  if (per_frame_files) {
    const int count = static_cast<int>(session.frames.size());
    std::vector<ProblemList> per_frame(session.frames.size());
    progress.begin("check frames", count);
    // Chunks keep progress and cancellation responsive while frames decode in parallel.
    const int chunk = 64;
    for (int start = 0; start < count; start += chunk) {
      progress.check_cancelled();
      const int end = std::min(count, start + chunk);
      cv::parallel_for_(cv::Range(start, end), [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) {
          const FrameEntry& frame = session.frames[static_cast<std::size_t>(i)];
          ProblemList& out = per_frame[static_cast<std::size_t>(i)];
          if (!frame.camera_file.empty()) check_image_file(root, frame.camera_file, camera, limits, decode, out);
          if (!frame.ultrasound_file.empty())
            check_image_file(root, frame.ultrasound_file, ultrasound, limits, decode, out);
        }
      });
      progress.advance(end - start);
    }
    progress.end();
    for (const ProblemList& list : per_frame) problems.append(list);
  }
  if (!session.camera_video.empty()) {
    progress.begin("check camera video", 0);
    check_video(root, session.camera_video, session, camera, limits, progress, problems);
    progress.end();
  }
  if (!session.ultrasound_video.empty()) {
    progress.begin("check ultrasound video", 0);
    check_video(root, session.ultrasound_video, session, ultrasound, limits, progress, problems);
    progress.end();
  }
}

void validate_calibration_folder(const fs::path& root, const BundleLimits& limits, bool decode,
                                 ProblemList& problems) {
  std::error_code ec;
  if (!fs::is_directory(root / "calibration", ec)) return;
  const ExpectedImage any_camera{ImageRole::kCamera, 0, 0, ""};
  const ExpectedImage any_ultrasound{ImageRole::kUltrasound, 0, 0, ""};

  const bool has_board_folder = fs::is_directory(root / "calibration/checkerboard", ec);
  const bool has_board_spec = fs::exists(root / "calibration/checkerboard.json", ec);
  if (has_board_folder != has_board_spec) {
    problems.add(has_board_spec ? "calibration/checkerboard" : "calibration/checkerboard.json",
                 "missing: a checkerboard recording needs both checkerboard/ and checkerboard.json");
  }
  if (has_board_spec) {
    if (auto spec = read_json_file(root, "calibration/checkerboard.json", limits, problems)) {
      check_checkerboard_spec(*spec, "calibration/checkerboard.json:", problems);
    }
  }
  if (has_board_folder) {
    const auto images = images_in(root, "calibration/checkerboard");
    if (images.empty()) problems.add("calibration/checkerboard", "holds no PNG or JPEG images");
    for (const auto& image : images) check_image_file(root, image, any_camera, limits, decode, problems);
  }

  if (!fs::is_directory(root / "calibration/single-wall", ec)) return;
  // The spec places single-wall.json "with" the recording; accept it beside or inside the folder.
  std::string spec_file = "calibration/single-wall/single-wall.json";
  if (!fs::exists(root / spec_file, ec)) spec_file = "calibration/single-wall.json";
  if (!fs::exists(root / spec_file, ec)) {
    problems.add("calibration/single-wall", "missing: single-wall.json (checkerboard and wall_depth_mm)");
  } else if (auto spec = read_json_file(root, spec_file, limits, problems)) {
    JsonFieldReader wall(*spec, spec_file + ":", problems);
    if (const nlohmann::json* board = wall.object("checkerboard", Presence::kRequired)) {
      check_checkerboard_spec(*board, wall.pointer_of("checkerboard"), problems);
    }
    wall.number_in("wall_depth_mm", Presence::kRequired, 0.1, 500.0);
  }
  const auto cameras = images_in(root, "calibration/single-wall/camera");
  const auto ultrasounds = images_in(root, "calibration/single-wall/ultrasound");
  const auto stem_set = [](const std::vector<std::string>& files) {
    std::set<std::string> stems;
    for (const auto& f : files) stems.insert(fs::path(f).stem().string());
    return stems;
  };
  const auto camera_stems = stem_set(cameras);
  const auto ultrasound_stems = stem_set(ultrasounds);
  if (cameras.empty()) problems.add("calibration/single-wall/camera", "holds no camera images");
  for (const auto& stem : camera_stems) {
    if (ultrasound_stems.count(stem) == 0)
      problems.add("calibration/single-wall/camera/" + stem, "has no ultrasound image of the same number");
  }
  for (const auto& stem : ultrasound_stems) {
    if (camera_stems.count(stem) == 0)
      problems.add("calibration/single-wall/ultrasound/" + stem, "has no camera image of the same number");
  }
  for (const auto& image : cameras) check_image_file(root, image, any_camera, limits, decode, problems);
  for (const auto& image : ultrasounds) check_image_file(root, image, any_ultrasound, limits, decode, problems);
}

}  // namespace skinmap
