// The parts of a PLUS device-set configuration (XML) that a reconstruction needs: the
// Image -> Probe calibration from CoordinateDefinitions and the VolumeReconstruction
// element's settings. Errors name the file, the line and the element or attribute.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "engine/volume/reconstruction_options.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

struct PlusReconstructionConfig {
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();
  // Spacing, interpolation, compounding, clip, fan and hole filling as configured;
  // threads and arithmetic are left at their defaults (the caller chooses them).
  ReconstructionOptions options;
  // OutputOrigin + OutputExtent when the config fixes the grid; else computed from frames.
  std::optional<VolumeGrid> grid;
};

// Throws Error(kInvalidData) for malformed XML or settings, Error(kIo) when unreadable.
PlusReconstructionConfig read_plus_config(const std::filesystem::path& path);
PlusReconstructionConfig parse_plus_config(const std::string& xml, const std::string& where);

}  // namespace skinmap
