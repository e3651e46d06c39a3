#include "engine/io/session_bundle.h"

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/core/log.h"
#include "engine/io/archive_extract.h"
#include "engine/io/session_parse.h"
#include "engine/io/session_validate.h"
#include "engine/io/video_frames.h"

namespace skinmap {
namespace fs = std::filesystem;

class ExtractedTree {
 public:
  explicit ExtractedTree(const fs::path& scratch) {
    const fs::path base = scratch.empty() ? fs::temp_directory_path() : scratch;
    std::string pattern = (base / "skinmap-bundle-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw Error(ErrorKind::kIo, "create extraction folder", pattern, "mkdtemp failed");
    }
    path_ = pattern;
  }
  ~ExtractedTree() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ExtractedTree(const ExtractedTree&) = delete;
  ExtractedTree& operator=(const ExtractedTree&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

namespace {

// Archives often wrap the session in one top-level folder; accept that.
fs::path find_session_root(const fs::path& tree) {
  std::error_code ec;
  if (fs::exists(tree / "session.json", ec)) return tree;
  fs::path only_dir;
  int entries = 0;
  for (const auto& entry : fs::directory_iterator(tree, ec)) {
    ++entries;
    if (entry.is_directory()) only_dir = entry.path();
  }
  if (entries == 1 && !only_dir.empty() && fs::exists(only_dir / "session.json", ec)) return only_dir;
  return tree;
}

}  // namespace

BundleCheck validate_bundle(const fs::path& bundle, const BundleOptions& options, Progress& progress) {
  const std::string bad_limits = options.limits.check();
  if (!bad_limits.empty()) throw Error(ErrorKind::kInvalidArgument, "validate bundle", "limits", bad_limits);
  BundleCheck check;
  const std::string name = bundle.filename().string();
  std::error_code ec;
  if (!fs::exists(bundle, ec)) {
    check.problems.add(bundle.string(), "no such file or folder");
    return check;
  }
  if (fs::is_directory(bundle, ec)) {
    check.root = bundle;
  } else if (looks_like_archive(bundle)) {
    check.extracted = std::make_shared<ExtractedTree>(options.scratch_dir);
    ExtractionSummary summary = extract_archive(bundle, check.extracted->path(), options.limits, progress);
    check.problems.append(summary.problems);
    if (summary.stopped_at_limit) return check;
    check.root = find_session_root(check.extracted->path());
    log(LogLevel::kDebug, "bundle.extracted",
        {{"bundle", bundle.string()}, {"entries", summary.entries}, {"bytes", summary.bytes_written}});
  } else {
    check.problems.add(name, "not a session folder nor a .tar, .tar.gz or .zip archive");
    return check;
  }

  if (!fs::exists(check.root / "session.json", ec)) {
    check.problems.add("session.json", "missing: a bundle must hold session.json at its top level");
    return check;
  }
  if (!resolves_inside(check.root, check.root / "session.json")) {
    check.problems.add("session.json", "refused: it is a link that resolves outside the bundle");
    return check;
  }
  std::optional<nlohmann::json> document;
  try {
    document = parse_json_text(read_file_limited(check.root / "session.json", options.limits.max_json_bytes),
                               "session.json", check.problems);
  } catch (const Error& e) {
    check.problems.add("session.json", e.reason());
  }
  if (!document) return check;
  check.session = parse_session(*document, options.limits, check.problems);
  if (!check.session) return check;

  validate_session_files(check.root, *check.session, options.limits, options.decode_images, progress,
                         check.problems);
  validate_calibration_folder(check.root, options.limits, options.decode_images, check.problems);

  if (fs::exists(check.root / "ground_truth.json", ec)) {
    try {
      if (!resolves_inside(check.root, check.root / "ground_truth.json")) {
        check.problems.add("ground_truth.json", "refused: it is a link that resolves outside the bundle");
      } else if (auto truth_json = parse_json_text(
                     read_file_limited(check.root / "ground_truth.json", options.limits.max_json_bytes),
                     "ground_truth.json", check.problems)) {
        check.ground_truth = parse_ground_truth(*truth_json, check.session->frames.size(), check.problems);
      }
    } catch (const Error& e) {
      check.problems.add("ground_truth.json", e.reason());
    }
  }
  return check;
}

struct SessionBundle::Videos {
  std::optional<VideoFrameReader> camera;
  std::optional<VideoFrameReader> ultrasound;
};

SessionBundle::~SessionBundle() = default;
SessionBundle::SessionBundle(SessionBundle&&) noexcept = default;
SessionBundle& SessionBundle::operator=(SessionBundle&&) noexcept = default;

SessionBundle SessionBundle::open(const fs::path& bundle, const BundleOptions& options, Progress& progress) {
  BundleCheck check = validate_bundle(bundle, options, progress);
  if (!check.ok()) {
    const std::size_t n = check.problems.size();
    throw Error(ErrorKind::kInvalidData, "open session bundle", bundle.string(),
                std::to_string(n) + (n == 1 ? " problem" : " problems") + ":\n" + check.problems.to_text());
  }
  SessionBundle opened;
  opened.session_ = std::move(*check.session);
  opened.ground_truth_ = std::move(check.ground_truth);
  opened.root_ = check.root;
  opened.extracted_ = std::move(check.extracted);
  opened.videos_ = std::make_unique<Videos>();
  if (!opened.session_.camera_video.empty()) opened.videos_->camera.emplace(opened.root_ / opened.session_.camera_video);
  if (!opened.session_.ultrasound_video.empty())
    opened.videos_->ultrasound.emplace(opened.root_ / opened.session_.ultrasound_video);
  return opened;
}

namespace {

cv::Mat require_frame(cv::Mat frame, const std::string& what, std::size_t index) {
  if (frame.empty()) {
    throw Error(ErrorKind::kInvalidData, "read " + what + " frame " + std::to_string(index), what,
                "it no longer decodes (the bundle changed after validation?)");
  }
  return frame;
}

}  // namespace

cv::Mat SessionBundle::camera_frame(std::size_t index) {
  if (index >= frame_count()) {
    throw Error(ErrorKind::kInvalidArgument, "read camera frame", std::to_string(index), "index out of range");
  }
  cv::Mat frame = videos_->camera ? videos_->camera->read(index)
                                  : cv::imread((root_ / session_.frames[index].camera_file).string(), cv::IMREAD_COLOR);
  return require_frame(std::move(frame), "camera", index);
}

cv::Mat SessionBundle::ultrasound_frame(std::size_t index) {
  if (index >= frame_count()) {
    throw Error(ErrorKind::kInvalidArgument, "read ultrasound frame", std::to_string(index), "index out of range");
  }
  cv::Mat frame;
  if (videos_->ultrasound) {
    cv::Mat colour = videos_->ultrasound->read(index);
    if (!colour.empty()) {
      if (colour.channels() == 1) frame = colour;
      else cv::cvtColor(colour, frame, cv::COLOR_BGR2GRAY);
    }
  } else {
    frame = cv::imread((root_ / session_.frames[index].ultrasound_file).string(), cv::IMREAD_GRAYSCALE);
  }
  return require_frame(std::move(frame), "ultrasound", index);
}

}  // namespace skinmap
