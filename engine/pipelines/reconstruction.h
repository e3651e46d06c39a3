// A whole reconstruction: a validated session in, the spec's outputs out: poses.json,
// report.json, volume.mha and, for skin SLAM, the skin map (skin_map.bin).
#pragma once

#include <filesystem>
#include <string>

#include "engine/core/progress.h"
#include "engine/fusion/fusion_options.h"
#include "engine/io/report_file.h"
#include "engine/io/session_bundle.h"
#include "engine/planar/planar_tracker.h"
#include "engine/slam/slam_options.h"
#include "engine/volume/reconstruction_options.h"

namespace skinmap {

// kAuto is skin SLAM: it makes no assumption about the skin's shape. Planar tracking
// is for near-planar skin when asked for.
enum class ReconstructionMethod { kAuto, kPlanar, kSlam };

struct SessionReconstructionOptions {
  ReconstructionMethod method = ReconstructionMethod::kAuto;
  PlanarTrackerOptions planar;
  SlamOptions slam;  // marker_size_mm is taken from the session
  // Bayesian pose fusion of the SLAM poses with the ultrasound frames (thesis 2.3);
  // skin SLAM only.
  bool fusion = false;
  FusionOptions fusion_options;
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

// Writes DIR/poses.json, DIR/report.json, DIR/volume.mha (when a frame is tracked)
// and, for SLAM, DIR/skin_map.bin (DIR is created).
ReconstructionSummary reconstruct_session(SessionBundle& bundle, const SessionReconstructionOptions& options,
                                  const std::filesystem::path& out_dir, Progress& progress);

}  // namespace skinmap
