// A whole reconstruction: frames from a source, the automatic (or given) grid,
// compounding with progress and cancel, then hole filling.
//
// Frames are pulled one at a time; poses are needed up front (for the grid) but pixels
// are not. Thread-safety: a FrameSource belongs to one reconstruction at a time.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/core/progress.h"
#include "engine/volume/compounder.h"
#include "engine/volume/hole_filling.h"
#include "engine/volume/reconstruction_options.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int frame_count() const = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  // Maps pixel (column, row, 0, 1) to the reference/world frame in mm; empty for frames
  // that cannot be placed (untracked, invalid transform).
  virtual std::optional<Eigen::Matrix4d> reference_from_pixel(int frame) const = 0;
  // Pixels of the next frame in order (width*height uint8); false after the last.
  virtual bool read_next(std::vector<std::uint8_t>& pixels) = 0;
};

struct ReconstructionResult {
  CompoundedVolume compounded;       // voxels after hole filling; weight before
  HoleFillResult holes;
  int frames_used = 0;
  int frames_skipped = 0;            // no pose
  std::uint64_t accumulator_bytes = 0;
};

// `grid`: use this grid instead of the automatic one. `skip`: frames to leave out
// (frame index -> true), e.g. for leave-out validation.
ReconstructionResult reconstruct(FrameSource& source, const ReconstructionOptions& options,
                                 const std::optional<VolumeGrid>& grid, Progress& progress,
                                 const std::vector<bool>& skip = {});

// The automatic grid for a source: IGSIO's rule at options.spacing_mm (or the mean
// pixel size of the first placed frame when 0).
VolumeGrid automatic_grid(const FrameSource& source, const ReconstructionOptions& options);

}  // namespace skinmap
