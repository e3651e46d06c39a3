// Leave-out validation (thesis 6.3.4): compound a session without every k-th frame,
// reslice the volume at each left-out frame's pose, and compare the reslice with the
// real frame by normalized cross-correlation. Frames are streamed as in reconstruct();
// only the left-out frames' pixels are kept (1/k of the session).
#pragma once

#include <optional>
#include <vector>

#include "engine/core/progress.h"
#include "engine/volume/reconstruct.h"

namespace skinmap {

struct LeftOutFrame {
  int frame = 0;
  // NCC between the reslice and the frame over the compared pixels; NaN when fewer
  // than min_pixels could be compared (the plane left the volume's data).
  double ncc = 0.0;
  std::int64_t compared_pixels = 0;  // inside the clip/fan mask and on data voxels
};

struct LeaveOutResult {
  ReconstructionResult reconstruction;  // the volume without the left-out frames
  std::vector<LeftOutFrame> frames;
  double mean_ncc = 0.0;  // over frames with an NCC; NaN if none
  double min_ncc = 0.0;
  int frames_compared = 0;
};

struct LeaveOutOptions {
  int every = 5;  // frames k-1, 2k-1, ... are left out (k >= 2)
  std::int64_t min_pixels = 100;
  std::string check() const;
};

// Throws Error(kInvalidArgument) for bad options, and what reconstruct() throws.
LeaveOutResult validate_leave_out(FrameSource& source, const ReconstructionOptions& options,
                                  const LeaveOutOptions& leave_out, const std::optional<VolumeGrid>& grid,
                                  Progress& progress);

// Normalized cross-correlation of a and b over the pixels where mask != 0; NaN when
// fewer than two such pixels or either side is constant there.
double normalized_cross_correlation(const std::vector<float>& a, const std::vector<std::uint8_t>& b,
                                    const std::vector<std::uint8_t>& mask);

}  // namespace skinmap
