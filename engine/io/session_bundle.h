// Opening a session bundle (a directory, .tar, .tar.gz or .zip) and reading its frames.
//
// validate_bundle() runs every check of shared/spec/session-format.md and returns all
// problems; SessionBundle::open() does the same and throws when there is any, so no
// work ever starts on a bundle that has not been checked in full.
//
// Thread-safety: a SessionBundle may be read from one thread at a time (video readers
// keep a position).
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "engine/core/problems.h"
#include "engine/core/progress.h"
#include "engine/io/bundle_limits.h"
#include "engine/io/session.h"

namespace skinmap {

struct BundleOptions {
  BundleLimits limits;
  // Where archives are extracted; empty means the system's temporary folder.
  std::filesystem::path scratch_dir;
  // Decode every image and video frame (slower, catches corrupt data). Off checks
  // headers only.
  bool decode_images = true;
};

class ExtractedTree;  // owns an archive's extraction folder and removes it

struct BundleCheck {
  ProblemList problems;
  std::optional<Session> session;           // set when session.json parsed
  std::optional<GroundTruth> ground_truth;  // set when ground_truth.json is present and valid
  std::filesystem::path root;               // the folder holding session.json
  std::shared_ptr<ExtractedTree> extracted;  // keeps an archive's files alive

  bool ok() const { return problems.empty() && session.has_value(); }
};

// Runs every check; never throws for problems in the bundle (only for bad options).
BundleCheck validate_bundle(const std::filesystem::path& bundle, const BundleOptions& options,
                            Progress& progress);

class SessionBundle {
 public:
  // Validates in full and throws Error(kInvalidData) listing every problem.
  static SessionBundle open(const std::filesystem::path& bundle, const BundleOptions& options,
                            Progress& progress);
  ~SessionBundle();
  SessionBundle(SessionBundle&&) noexcept;
  SessionBundle& operator=(SessionBundle&&) noexcept;

  const Session& session() const { return session_; }
  const std::optional<GroundTruth>& ground_truth() const { return ground_truth_; }
  const std::filesystem::path& root() const { return root_; }
  std::size_t frame_count() const { return session_.frames.size(); }

  // 8-bit BGR camera frame `index`. Throws Error(kInvalidData) if it no longer decodes.
  cv::Mat camera_frame(std::size_t index);
  // 8-bit grey ultrasound frame `index`.
  cv::Mat ultrasound_frame(std::size_t index);

 private:
  SessionBundle() = default;
  struct Videos;

  Session session_;
  std::optional<GroundTruth> ground_truth_;
  std::filesystem::path root_;
  std::shared_ptr<ExtractedTree> extracted_;
  std::unique_ptr<Videos> videos_;
};

}  // namespace skinmap
