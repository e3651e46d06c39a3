// A whole reconstruction: a validated session in, the spec's outputs out: poses.json,
// report.json and volume.mha (the skin map joins with skin SLAM).
#pragma once

#include <filesystem>
#include <string>

#include "engine/core/progress.h"
#include "engine/io/report_file.h"
#include "engine/io/session_bundle.h"
#include "engine/planar/planar_tracker.h"
#include "engine/volume/reconstruction_options.h"

namespace skinmap {

enum class ReconstructionMethod { kAuto, kPlanar, kSlam };

struct SessionReconstructionOptions {
  ReconstructionMethod method = ReconstructionMethod::kAuto;
  PlanarTrackerOptions planar;
  // Compounding of the ultrasound frames at the estimated poses into volume.mha.
  ReconstructionOptions volume;

  std::string check() const;
};

struct ReconstructionSummary {
  std::string method;        // the method actually used
  std::size_t frames = 0;
  std::size_t tracked = 0;
  bool metric = false;
  Report report;
};

// Writes DIR/poses.json, DIR/report.json and DIR/volume.mha (DIR is created). Throws
// Error(kInvalidArgument) for a method this build cannot run yet.
ReconstructionSummary reconstruct_session(SessionBundle& bundle, const SessionReconstructionOptions& options,
                                  const std::filesystem::path& out_dir, Progress& progress);

}  // namespace skinmap
